//! The run summary serialises in the shape of docs/contracts/run-summary.schema.json.

use std::path::{Path, PathBuf};

use shoal_scenario::Scenario;
use shoal_scenario::runner::Run;
use shoal_scenario::summary::Transport;

#[test]
fn a_real_summary_validates_against_the_contract() {
    let schema_path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/contracts/run-summary.schema.json"
    );
    assert!(
        Path::new(schema_path).is_file(),
        "the contract {schema_path} is missing (it ships with the repository)"
    );
    let text = std::fs::read_to_string(schema_path)
        .unwrap_or_else(|e| panic!("cannot read the contract {schema_path}: {e}"));
    let schema: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("the contract {schema_path} is not JSON: {e}"));
    let validator = jsonschema::validator_for(&schema).unwrap();
    for name in ["paper/yaw-sine", "checks/head-on-collision"] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(format!("{name}.toml"));
        let s = Scenario::load(&path).unwrap();
        let mut run = Run::new(&s, None).unwrap().with_trace(false);
        run.run_to_end(|_, _| {}).unwrap();
        let summary = run.summary(Transport::Direct, 0.5);
        let value = serde_json::to_value(&summary).unwrap();
        let errors: Vec<String> = validator
            .iter_errors(&value)
            .map(|e| e.to_string())
            .collect();
        assert!(errors.is_empty(), "{name}: {errors:?}\n{value:#}");
    }
}

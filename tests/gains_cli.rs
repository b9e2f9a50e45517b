//! Runs the real `shoal` binary and checks `shoal gains … --json` against the contract
//! `docs/contracts/gains.schema.json`.

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn schema_path() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/contracts/gains.schema.json"
    ))
}

fn validator() -> jsonschema::Validator {
    let path = schema_path();
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read the contract {}: {e}", path.display()));
    let schema: Value = serde_json::from_str(&text).expect("the contract is JSON");
    jsonschema::validator_for(&schema).expect("the contract is a valid JSON Schema")
}

fn shoal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .output()
        .expect("the shoal binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// stdout must be exactly one JSON object (one line), valid against the contract.
fn contract_json(output: &Output) -> Value {
    let stdout = text(&output.stdout);
    assert_eq!(
        stdout.trim_end().lines().count(),
        1,
        "expected one line of JSON, got: {stdout}"
    );
    let value: Value = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("stdout is not one JSON value ({e}): {stdout}"));
    assert!(value.is_object(), "not an object: {value}");
    let validator = validator();
    let errors: Vec<String> = validator
        .iter_errors(&value)
        .map(|e| e.to_string())
        .collect();
    assert!(
        errors.is_empty(),
        "{value} violates the contract: {errors:?}"
    );
    value
}

fn number(value: &Value, key: &str) -> f64 {
    value[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {value}"))
}

#[test]
fn the_contract_rejects_what_it_should() {
    // Guards the guard: a validator that accepts anything would make the tests below vacuous.
    let validator = validator();
    assert!(!validator.is_valid(&serde_json::json!({"mu": -1.0, "eigenvalues": []})));
    assert!(!validator.is_valid(&serde_json::json!({"feasible": true, "k1": 1.0})));
    assert!(!validator.is_valid(&serde_json::json!({
        "feasible": true, "k1": 1.0, "k2": 2.0, "P": [[1.0, 0.0]], "max_eig_w": -1.0
    })));
}

#[test]
fn gsta_json_is_verified_gains_in_the_contract_shape() {
    let output = shoal(&[
        "gains",
        "gsta",
        "--lipschitz",
        "10",
        "--alpha",
        "1",
        "--json",
    ]);
    assert!(output.status.success(), "stderr: {}", text(&output.stderr));
    let value = contract_json(&output);
    assert_eq!(value["feasible"], Value::Bool(true));
    let (k1, k2) = (number(&value, "k1"), number(&value, "k2"));
    assert!(k1 > 1.0 && k2 > 10.0, "k1 = {k1}, k2 = {k2}");
    // Modest gains, not the thousands that minimising tr P gives.
    assert!(k1 < 10.0 && k2 < 20.0, "k1 = {k1}, k2 = {k2}");
    assert!(number(&value, "max_eig_w") <= 0.0);
    let p = &value["P"];
    let entry = |i: usize, j: usize| p[i][j].as_f64().expect("P entries are numbers");
    assert_eq!(entry(0, 1), entry(1, 0), "P is symmetric");
    assert!(entry(0, 0) > 0.0 && entry(0, 0) * entry(1, 1) - entry(0, 1) * entry(1, 0) > 0.0);
    assert!(output.stderr.is_empty(), "stderr: {}", text(&output.stderr));
}

#[test]
fn gsta_at_the_numerical_limit_still_speaks_the_contract() {
    // L = 1e5 is where clarabel stops resolving the LMI (see shoal-gains' docs). Whatever it
    // says, the JSON must validate and the exit status must agree with `feasible`.
    let output = shoal(&[
        "gains",
        "gsta",
        "--lipschitz",
        "1e5",
        "--alpha",
        "5",
        "--json",
    ]);
    let value = contract_json(&output);
    let feasible = value["feasible"].as_bool().expect("feasible is a boolean");
    if feasible {
        assert!(output.status.success());
    } else {
        assert_eq!(
            output.status.code(),
            Some(3),
            "stderr: {}",
            text(&output.stderr)
        );
        assert!(value["k1"].is_null() && value["P"].is_null());
        assert!(text(&output.stderr).contains("no verified solution"));
    }
}

#[test]
fn bbsc_json_matches_the_hand_computed_bound() {
    let output = shoal(&[
        "gains",
        "bbsc",
        "--gamma",
        "5",
        "--upsilon",
        "4",
        "--delta",
        "0.3",
        "--json",
    ]);
    assert!(output.status.success(), "stderr: {}", text(&output.stderr));
    let value = contract_json(&output);
    // μ = 2‖PB‖δ with ‖PB‖ = √2210/378 for γ = 5, υ = 4 (see shoal-gains' bbsc tests).
    let expected = 2.0 * 2210f64.sqrt() / 378.0 * 0.3;
    assert!((number(&value, "mu") - expected).abs() < 1e-12, "{value}");
    let eigenvalues = value["eigenvalues"].as_array().expect("array");
    assert_eq!(eigenvalues.len(), 2);
    for pair in eigenvalues {
        assert_eq!(pair[0].as_f64(), Some(-4.5), "{pair}");
    }
}

#[test]
fn human_output_is_a_table() {
    let output = shoal(&["gains", "gsta", "--lipschitz", "10", "--alpha", "1"]);
    assert!(output.status.success());
    let stdout = text(&output.stdout);
    for needle in ["k1", "k2", "max eig W", "verified"] {
        assert!(stdout.contains(needle), "missing {needle}: {stdout}");
    }
    let output = shoal(&[
        "gains",
        "bbsc",
        "--gamma",
        "5",
        "--upsilon",
        "4",
        "--delta",
        "1",
    ]);
    assert!(output.status.success());
    assert!(
        text(&output.stdout).contains("0.248734"),
        "{}",
        text(&output.stdout)
    );
}

#[test]
fn bad_input_fails_with_a_message_naming_the_argument() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["gains", "gsta", "--lipschitz", "10", "--alpha", "-1"],
            "--alpha",
        ),
        (
            &["gains", "gsta", "--lipschitz", "10", "--alpha", "0"],
            "--alpha",
        ),
        (
            &["gains", "gsta", "--lipschitz", "nan", "--alpha", "1"],
            "--lipschitz",
        ),
        (
            &["gains", "gsta", "--lipschitz", "-3", "--alpha", "1"],
            "--lipschitz",
        ),
        (
            &["gains", "gsta", "--lipschitz", "1e200", "--alpha", "1"],
            "--lipschitz",
        ),
        (
            &[
                "gains",
                "gsta",
                "--lipschitz",
                "ten",
                "--alpha",
                "1",
                "--json",
            ],
            "--lipschitz",
        ),
        (
            &[
                "gains",
                "bbsc",
                "--gamma",
                "5",
                "--upsilon",
                "4",
                "--delta",
                "-1",
            ],
            "--delta",
        ),
        (
            &[
                "gains",
                "bbsc",
                "--gamma",
                "inf",
                "--upsilon",
                "4",
                "--delta",
                "1",
            ],
            "--gamma",
        ),
    ];
    for (args, named) in cases {
        let output = shoal(args);
        assert!(!output.status.success(), "{args:?} succeeded");
        let stderr = text(&output.stderr);
        assert!(
            stderr.contains(named),
            "{args:?}: stderr does not name {named}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
        assert!(
            output.stdout.is_empty(),
            "{args:?} printed: {}",
            text(&output.stdout)
        );
    }
}

#[test]
fn non_hurwitz_backstepping_gains_are_an_error_not_a_bound() {
    let output = shoal(&[
        "gains",
        "bbsc",
        "--gamma",
        "-1",
        "--upsilon",
        "0.5",
        "--delta",
        "1",
        "--json",
    ]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = text(&output.stderr);
    assert!(
        stderr.contains("not Hurwitz") && stderr.contains("eq. (46)"),
        "{stderr}"
    );
    assert!(
        output.stdout.is_empty(),
        "printed: {}",
        text(&output.stdout)
    );
}

#[test]
fn help_explains_the_arguments_in_the_papers_terms() {
    // Help is wrapped to the terminal width: compare with whitespace collapsed.
    let help = |args: &[&str]| {
        text(&shoal(args).stdout)
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    };
    let gsta = help(&["gains", "gsta", "--help"]);
    for needle in [
        "eq. 32",
        "sector condition",
        "--lipschitz",
        "--alpha",
        "1/s",
    ] {
        assert!(gsta.contains(needle), "gsta --help lacks {needle}: {gsta}");
    }
    let bbsc = help(&["gains", "bbsc", "--help"]);
    for needle in [
        "eq. 54",
        "eq. 46",
        "--gamma",
        "--upsilon",
        "--delta",
        "m/s^2",
    ] {
        assert!(bbsc.contains(needle), "bbsc --help lacks {needle}: {bbsc}");
    }
}

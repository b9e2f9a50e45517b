//! `shoal run` as a person or a script uses it: the real binary, its JSON against the contract,
//! its output directory, and its errors.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn shoal(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run shoal")
}

#[test]
fn json_is_one_object_valid_against_the_contract() {
    let out = shoal(&["run", "scenarios/paper/yaw-sine.toml", "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        stdout.trim_end().lines().count(),
        1,
        "one line of JSON: {stdout}"
    );
    let value: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let schema_path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/contracts/run-summary.schema.json"
    );
    let schema: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(schema_path)
            .unwrap_or_else(|e| panic!("cannot read the contract {schema_path}: {e}")),
    )
    .unwrap();
    let validator = jsonschema::validator_for(&schema).unwrap();
    let errors: Vec<String> = validator
        .iter_errors(&value)
        .map(|e| e.to_string())
        .collect();
    assert!(errors.is_empty(), "{errors:?}\n{value:#}");
    assert_eq!(value["scenario"], "yaw-sine");
    assert_eq!(value["transport"], "direct");
    let controllers: Vec<&str> = value["vehicles"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v.get("variant").is_none())
        .map(|v| v["controller"].as_str().unwrap())
        .collect();
    assert_eq!(controllers, ["gsta", "bbsc", "pid"]);
    assert_eq!(value["vehicles"][0]["axes"]["yaw"]["unit"], "deg");
    // No progress bar on a non-terminal stderr.
    assert!(!stderr.contains("ticks"), "{stderr}");
}

#[test]
fn seed_flag_is_deterministic_and_matters() {
    let metrics = |seed: &str| {
        let out = shoal(&[
            "run",
            "scenarios/paper/depth-sine.toml",
            "--json",
            "--seed",
            seed,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["seed"], seed.parse::<u64>().unwrap());
        let o = v.as_object_mut().unwrap();
        o.remove("wall_time_s");
        o.remove("realtime_factor");
        v
    };
    assert_eq!(metrics("3"), metrics("3"));
    assert_ne!(metrics("3")["vehicles"], metrics("4")["vehicles"]);
}

#[test]
fn out_dir_gets_summary_csv_plots_and_report() {
    let dir = std::env::temp_dir().join(format!("shoal-run-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let out = shoal(&["run", "scenarios/paper/damping-plate.toml", "--out", d]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "summary.json",
        "lirmia-gsta.csv",
        "lirmia-bbsc.csv",
        "lirmia-pid.csv",
        "lirmia-yaw.png",
        "lirmia-z.png",
        "report.md",
    ] {
        let p = dir.join(f);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 100, "{} missing or empty", p.display());
    }
    let png = std::fs::read(dir.join("lirmia-yaw.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let csv = std::fs::read_to_string(dir.join("lirmia-gsta.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "t_s",
        "ref_yaw_deg",
        "est_yaw_deg",
        "true_yaw_deg",
        "cmd_n_n_m",
        "thrust_heave-front_n",
    ] {
        assert!(
            header.split(',').any(|h| h == col),
            "no `{col}` in {header}"
        );
    }
    assert!(csv.lines().count() > 800, "150 s at 0.18 s");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("Table 4"), "{report}");
    assert!(
        report.contains("9.70°") && report.contains("0.144 m"),
        "{report}"
    );
    assert!(
        report.contains("shoal run scenarios/paper/damping-plate.toml"),
        "{report}"
    );
    assert!(
        report.contains("![lirmia-yaw.png](lirmia-yaw.png)"),
        "{report}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_collision_is_in_the_json() {
    let out = shoal(&["run", "scenarios/checks/head-on-collision.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = v["collisions"].as_array().unwrap();
    assert!(
        c.iter()
            .any(|c| c["a"] != "wall" && c["b"] != "wall" && c["b"] != "floor"),
        "{c:?}"
    );
    assert_eq!(v["vehicles"][0]["controller"], "open-loop");
}

#[test]
fn a_malformed_scenario_fails_with_file_line_and_field() {
    let dir = std::env::temp_dir().join(format!("shoal-run-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(root().join("scenarios/paper/yaw-sine.toml"))
        .unwrap()
        .replace("seed = 1", "seed = 1\nsead = 2");
    let line = text.lines().position(|l| l.starts_with("sead")).unwrap() + 1;
    std::fs::write(&bad, text).unwrap();
    let out = shoal(&["run", bad.to_str().unwrap(), "--json"]);
    assert!(!out.status.success());
    assert!(out.stdout.is_empty(), "nothing on stdout for a failed run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let want = format!("bad.toml:{line}:1: sead: unknown field `sead`, expected one of");
    assert!(stderr.contains(&want), "want `{want}` in: {stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_chain_cpu_the_process_may_not_use_is_refused_by_name() {
    let out = shoal(&[
        "run",
        "scenarios/paper/yaw-sine.toml",
        "--transport",
        "zenoh",
        "--chain-cpu",
        "4096",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("--chain-cpu 4096: CPU 4096 is not one this process may use (CPUs "),
        "{stderr}"
    );
    let out = shoal(&[
        "run",
        "scenarios/paper/yaw-sine.toml",
        "--chain-cpu",
        "fast",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("`fast` is not `auto`, `none` or a CPU number"),
        "{stderr}"
    );
}

//! `shoal sweep` as a user runs it: a tiny grid on the paper's yaw sine, its files, its
//! determinism across thread counts, and its errors.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::support::scratch;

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

/// A 2 × 2 grid, 2 seeds, 36 s of the yaw sine (the first push is at 30 s).
fn tiny(dir: &Path) -> PathBuf {
    let base = root().join("scenarios/paper/yaw-sine.toml");
    let text = format!(
        r#"name = "tiny"
scenarios = [{base:?}]
lanes = ["gsta", "bbsc", "gsta-lmi"]
seeds = 2
duration_s = 36.0

[grid]
model_error = [0.0, 1.0]
disturbance = [0.0, 1.0]
"#,
        base = base.canonicalize().unwrap().display().to_string()
    );
    let file = dir.join("tiny.toml");
    std::fs::write(&file, text).unwrap();
    file
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_tiny_sweep_writes_its_files_the_same_on_any_number_of_threads() {
    let dir = scratch("sweep-tiny");
    let file = tiny(&dir);
    let run = |jobs: &str| {
        let out_dir = dir.join(format!("out-{jobs}"));
        let out = shoal(&[
            "sweep",
            file.to_str().unwrap(),
            "--jobs",
            jobs,
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            out.status.success(),
            "{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        (out_dir, stdout)
    };
    let (one, stdout) = run("1");
    let (two, _) = run("2");
    assert!(
        stdout.contains("8 runs (4 grid points × 2 seeds"),
        "{stdout}"
    );
    for pair in ["gsta below bbsc at", "gsta-lmi below bbsc at"] {
        for axis in ["yaw-sine, z:", "yaw-sine, yaw:"] {
            let line = stdout
                .lines()
                .find(|l| l.starts_with(axis) && l.contains(pair))
                .unwrap_or_else(|| panic!("no `{axis} {pair}` in {stdout}"));
            assert!(line.contains("of 4 points"), "{line}");
        }
    }
    for f in [
        "sweep.md",
        "yaw-sine-yaw-model-error.png",
        "yaw-sine-yaw-disturbance.png",
        "yaw-sine-z-model-error.png",
        "yaw-sine-z-disturbance.png",
    ] {
        let bytes = std::fs::read(one.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        if f.ends_with(".png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{f}");
        }
    }
    // The same seeds give the same files, whichever thread ran which job.
    for f in ["sweep.csv", "sweep.json"] {
        assert_eq!(read(&one.join(f)), read(&two.join(f)), "{f}");
    }

    // One row per point, seed, lane and tracked axis: 4 × 2 × 3 × 2.
    let csv = read(&one.join("sweep.csv"));
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 48);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (lane, me, dist, seed, axis, rmse) = (
        col("lane"),
        col("model_error"),
        col("disturbance"),
        col("seed"),
        col("axis"),
        col("rmse"),
    );
    let rmse_of = |l: &str, m: &str, d: &str, s: &str| -> f64 {
        let r = rows
            .iter()
            .find(|r| {
                r[lane] == l && r[me] == m && r[dist] == d && r[seed] == s && r[axis] == "yaw"
            })
            .unwrap_or_else(|| panic!("no row {l} {m} {d} {s}"));
        r[rmse].parse().unwrap()
    };
    for l in ["gsta", "bbsc", "gsta-lmi"] {
        for m in ["0", "1"] {
            for d in ["0", "1"] {
                for s in ["1", "2"] {
                    assert!(rmse_of(l, m, d, s).is_finite() && rmse_of(l, m, d, s) > 0.0);
                }
            }
        }
        // Each parameter and the seed change what the run measures.
        assert_ne!(
            rmse_of(l, "1", "0", "1"),
            rmse_of(l, "1", "1", "1"),
            "{l}: push"
        );
        assert_ne!(
            rmse_of(l, "1", "1", "1"),
            rmse_of(l, "1", "1", "2"),
            "{l}: seed"
        );
    }
    assert_ne!(
        rmse_of("bbsc", "0", "1", "1"),
        rmse_of("bbsc", "1", "1", "1")
    );

    // The JSON's statistics are those of the CSV's rows.
    let json: serde_json::Value = serde_json::from_str(&read(&one.join("sweep.json"))).unwrap();
    assert_eq!(json["runs"], 8);
    let stats = json["stats"].as_array().unwrap();
    assert_eq!(stats.len(), 4 * 3 * 2);
    let st = stats
        .iter()
        .find(|s| s["lane_name"] == "gsta" && s["axis"] == "yaw" && s["point"] == 3)
        .unwrap();
    let mean = (rmse_of("gsta", "1", "1", "1") + rmse_of("gsta", "1", "1", "2")) / 2.0;
    assert!((st["mean"].as_f64().unwrap() - mean).abs() < 1e-12 * mean);
    assert_eq!(st["n"], 2);
    assert_eq!(json["comparisons"].as_array().unwrap().len(), 4 * 2 * 2);
}

#[test]
fn a_bad_sweep_file_names_its_line_and_field() {
    let dir = scratch("sweep-bad");
    let text = read(&tiny(&dir)).replace("disturbance = [0.0, 1.0]", "disturbance = [0.0, -1.0]");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, text).unwrap();
    let out = shoal(&["sweep", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(
        out.stdout.is_empty(),
        "nothing on stdout for a refused sweep"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    let want = "bad.toml:9: grid.disturbance[1]: a magnitude: must be ≥ 0, got -1";
    assert!(stderr.contains(want), "want `{want}` in: {stderr}");

    let text = read(&tiny(&dir)).replace("seeds = 2", "seeds = 2\nseed = 3");
    std::fs::write(&bad, text).unwrap();
    let out = shoal(&["sweep", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.toml:5:1: seed: unknown field `seed`"),
        "{stderr}"
    );
}

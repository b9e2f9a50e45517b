//! A Python client follows a fleet and commands it with nothing but `eclipse-zenoh` and the
//! standard `json` module, as `docs/protocol.md` describes (tests/python/follow_and_command.py).
//! Every sample it receives (state, telemetry, clock, failsafe, the ack) must carry the Zenoh
//! encoding `application/json`.
//!
//! The test installs what it needs itself: a virtual environment under `target/python-venv`
//! with `eclipse-zenoh==1.10.2` from PyPI (kept for later runs), so `cargo xtask test` on a
//! fresh machine needs only `python3` with its `venv` module. The fleet: a router session owned
//! by the test, `shoal tank` at real-time pace (so a Python client has time to look) handing the
//! scenario paths to two `shoal agent` processes.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use crate::support::*;
use shoal_link::wait_alive;

const ZENOH_PY: &str = "1.10.2";

fn run(cmd: &mut Command, what: &str) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{text}",
        out.status
    );
    text
}

/// `target/python-venv` with eclipse-zenoh at the pinned version; created or fixed if needed.
fn venv() -> PathBuf {
    let target = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("target dir")
        .to_path_buf();
    let venv = target.join("python-venv");
    let python = venv.join("bin/python");
    let version = |p: &Path| {
        Command::new(p)
            .args([
                "-c",
                "import importlib.metadata as m; print(m.version('eclipse-zenoh'))",
            ])
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    };
    if version(&python).as_deref() == Some(ZENOH_PY) {
        return python;
    }
    let system = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    run(
        Command::new(&system)
            .args(["-m", "venv", "--clear"])
            .arg(&venv),
        "creating the Python venv",
    );
    run(
        Command::new(venv.join("bin/pip")).args([
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "--timeout",
            "60",
            "--retries",
            "3",
            &format!("eclipse-zenoh=={ZENOH_PY}"),
        ]),
        "pip install eclipse-zenoh",
    );
    assert_eq!(
        version(&python).as_deref(),
        Some(ZENOH_PY),
        "eclipse-zenoh not importable after install"
    );
    python
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_python_client_follows_the_fleet_and_commands_it() {
    let python = venv();
    let dir = scratch("python-interop");
    let router = Router::open().await;
    let client = client_config(&dir, "client", router.port);
    let cfg = client.to_str().unwrap();
    let mut tank = Proc::spawn(
        "tank",
        &dir,
        &[
            "tank",
            "--scenario",
            "scenarios/missions/fleet/two-lirmia-tank.toml",
            "--zenoh-config",
            cfg,
            "--fleet",
            "lab",
            "--realtime",
        ],
    );
    let agents: Vec<Proc> = ["auv1", "auv2"]
        .iter()
        .map(|v| {
            Proc::spawn(
                v,
                &dir,
                &[
                    "agent",
                    "--vehicle",
                    v,
                    "--config",
                    "scenarios/missions/fleet/two-lirmia-agent.toml",
                    "--zenoh-config",
                    cfg,
                ],
            )
        })
        .collect();
    let tokens: Vec<String> = ["auv1", "auv2"]
        .iter()
        .map(|v| format!("shoal/lab/{v}/alive"))
        .collect();
    wait_alive(
        &router.session,
        "shoal/lab/*/alive",
        &tokens,
        Duration::from_secs(60),
    )
    .await
    .unwrap_or_else(|e| panic!("{e}\n{}\n{}", tank.tail(), agents[0].tail()));

    let script = repo().join("tests/python/follow_and_command.py");
    let endpoint = format!("tcp/127.0.0.1:{}", router.port);
    let mut py = Proc::spawn_program(
        "python",
        &dir,
        &python,
        &[script.to_str().unwrap(), &endpoint, "lab", "auv1,auv2"],
    );
    let out = py.wait_json(
        "the Python client's report",
        Duration::from_secs(120),
        |v| v.get("ack").is_some(),
    );
    let status = py.wait_exit(Duration::from_secs(30));
    assert!(status.success(), "python exit {status}\n{}", py.tail());
    eprintln!("python saw: {out}");
    assert!(
        out["states"]["auv1"].as_u64().unwrap() >= 10
            && out["states"]["auv2"].as_u64().unwrap() >= 10,
        "{out}"
    );
    assert_eq!(out["ack"]["body"]["accepted"], true, "{out}");
    // The script exits non-zero on any sample not encoded `application/json`; here every
    // stream it checked must have had some (docs/protocol.md §3).
    for stream in ["state", "telemetry", "clock", "failsafe", "ack"] {
        assert!(
            out["encodings"][stream].as_u64().unwrap_or(0) >= 1,
            "no `{stream}` sample checked for application/json: {out}"
        );
    }
    let causes: Vec<&str> = out["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|t| t["cause"].as_str())
        .collect();
    assert!(
        causes.contains(&"operator_hold") && causes.contains(&"operator_resume"),
        "{out}"
    );
    drop(agents);
    tank.kill();
    router.close().await;
}

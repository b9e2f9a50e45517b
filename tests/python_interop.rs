//! A Python client follows a fleet and commands it with nothing but `eclipse-zenoh` and the
//! standard `json` module, as `docs/protocol.md` describes (tests/python/follow_and_command.py).
//! Every sample it receives (state, telemetry, clock, failsafe, the ack) must carry the Zenoh
//! encoding `application/json`.
//!
//! The test installs what it needs itself ([`python_venv`]: a virtual environment under
//! `target/python-venv` with pinned `eclipse-zenoh` and `pymavlink` from PyPI, kept for later
//! runs), so `cargo xtask test` on a fresh machine needs only `python3` with its `venv` module. The fleet: a router session owned
//! by the test, `shoal tank` at real-time pace (so a Python client has time to look) handing the
//! scenario paths to two `shoal agent` processes.

use std::time::Duration;

use crate::support::*;
use shoal_link::wait_alive;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_python_client_follows_the_fleet_and_commands_it() {
    let python = python_venv();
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

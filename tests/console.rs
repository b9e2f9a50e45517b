//! The shore's console in a real browser: a four-vehicle fleet (router, tank in real time, four
//! agents, the shore with `--console`), and headless Chromium driven by Selenium
//! (tests/python/console_browser.py; Debian's `chromium` and `chromium-driver`, installed by
//! `cargo xtask setup`) as an operator: every vehicle's row appears and its numbers change, a
//! request without the token is refused, "hold" on one vehicle puts its agent's failsafe in
//! `hold` (seen on the page, and in the shore's reports), "resume" brings it back; then the
//! recording plays in the same page (`shoal replay`). Screenshots of both are kept beside the
//! test's files and named in its output.
//!
//! The tank runs in real time so that the mission (35 s) outlasts the browser's start and the
//! clicks; every wait is bounded and waits for something shown or said, never for a time.

use std::path::Path;
use std::time::Duration;

use crate::support::lab::{AGENT, MISSION, STARTUP, TANK, VEHICLES, agent};
use crate::support::*;
use serde_json::Value;
use shoal_link::wait_alive;

const TOKEN: &str = "console-test-token-0123456789";
const HOLD: &str = "auv2";
/// Bound of one browser session (start, every wait of the script).
const BROWSER_WALL: Duration = Duration::from_secs(240);

fn browser_installed() {
    for program in ["/usr/bin/chromium", "/usr/bin/chromedriver"] {
        assert!(
            Path::new(program).exists(),
            "{program} is missing: `cargo xtask setup` installs Debian's chromium and chromium-driver"
        );
    }
}

/// Runs the browser script to its end; its JSON steps.
fn browse(python: &Path, dir: &Path, name: &str, args: &[&str]) -> Vec<Value> {
    let script = repo().join("tests/python/console_browser.py");
    let mut all = vec![script.to_str().unwrap()];
    all.extend_from_slice(args);
    let mut py = Proc::spawn_program(name, dir, python, &all);
    let mut steps = Vec::new();
    py.wait_json_logged(&mut steps, "the browser script's end", BROWSER_WALL, |v| {
        v["step"] == "done"
    });
    let status = py.wait_exit(Duration::from_secs(30));
    assert!(status.success(), "{name}: exit {status}\n{}", py.tail());
    steps
}

fn step<'a>(steps: &'a [Value], name: &str) -> &'a Value {
    steps
        .iter()
        .find(|s| s["step"] == name)
        .unwrap_or_else(|| panic!("no `{name}` step in {steps:?}"))
}

fn console_url(p: &Proc) -> String {
    let v = p.wait_json("the console's address", STARTUP, |v| {
        v["event"] == "console_listening"
    });
    format!("{}?token={TOKEN}", v["url"].as_str().expect("url"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_operator_holds_a_vehicle_from_the_console_and_replays_the_recording() {
    browser_installed();
    let python = python_venv();
    let dir = scratch("console");
    let token_file = dir.join("console.token");
    std::fs::write(&token_file, format!("{TOKEN}\n")).unwrap();
    let router = Router::open().await;
    let client = client_config(&dir, "client", router.port);
    let record = dir.join("shore.mcap");
    let mut shore = Proc::spawn(
        "shore",
        &dir,
        &[
            "shore",
            "--mission",
            MISSION,
            "--zenoh-config",
            client.to_str().unwrap(),
            "--record",
            record.to_str().unwrap(),
            "--json",
            "--table-every",
            "0",
            "--console",
            "127.0.0.1:0",
            "--console-token-file",
            token_file.to_str().unwrap(),
            "--console-agent",
            AGENT,
        ],
    );
    let url = console_url(&shore);
    router.wait_shore(&shore, STARTUP).await;
    let mut tank = Proc::spawn(
        "tank",
        &dir,
        &[
            "tank",
            "--scenario",
            TANK,
            "--zenoh-config",
            client.to_str().unwrap(),
            "--fleet",
            "lab",
            "--no-assign-paths",
            "--realtime",
            "--startup-timeout-s",
            "60",
        ],
    );
    let agents: Vec<Proc> = VEHICLES
        .iter()
        .map(|v| agent(&dir, &client, v, 1))
        .collect();
    let tokens: Vec<String> = VEHICLES
        .iter()
        .map(|v| format!("shoal/lab/{v}/alive"))
        .collect();
    if let Err(e) = wait_alive(&router.session, "shoal/lab/*/alive", &tokens, STARTUP).await {
        panic!("{e}\n{}\n{}", tank.tail(), agents[0].tail());
    }

    // The operator's session.
    let live_png = dir.join("console-live.png");
    let steps = browse(
        &python,
        &dir,
        "browser-live",
        &[
            "live",
            &url,
            &VEHICLES.join(","),
            HOLD,
            live_png.to_str().unwrap(),
        ],
    );
    eprintln!("console screenshot (live): {}", live_png.display());
    for s in &steps {
        eprintln!("browser: {s}");
    }
    let refused = &step(&steps, "refused_without_token")["status"];
    assert_eq!(refused["/api/info"], 401, "{refused}");
    assert_eq!(refused["/api/command"], 401, "{refused}");
    let rows = step(&steps, "rows");
    let changed = step(&steps, "numbers_change");
    for v in VEHICLES {
        assert_ne!(
            rows["depth"][v], changed["depth"][v],
            "{v}: {rows} {changed}"
        );
    }
    let held = step(&steps, "held");
    assert_eq!(held["failsafe"], "hold", "{held}");
    for v in VEHICLES.iter().filter(|v| **v != HOLD) {
        assert_eq!(held["others"][*v], "nominal", "{v} was held too: {held}");
    }
    assert_eq!(step(&steps, "resumed")["failsafe"], "nominal");
    assert!(live_png.metadata().is_ok_and(|m| m.len() > 10_000));

    // What the shore said: the operator's hold, the agent's failsafe entering hold for the
    // operator, then the resume carried out.
    let mut log = Vec::new();
    let wait = Duration::from_secs(30);
    shore.wait_json_logged(&mut log, "the console's hold", wait, |v| {
        v["event"] == "operator_command" && v["command"] == "hold" && v["target"]["vehicle"] == HOLD
    });
    shore.wait_json_logged(&mut log, "the agent's failsafe entering hold", wait, |v| {
        v["event"] == "failsafe_entered"
            && v["vehicle"] == HOLD
            && v["mode"] == "hold"
            && v["cause"] == "operator_hold"
    });
    shore.wait_json_logged(&mut log, "the resume carried out", wait, |v| {
        v["event"] == "command_accepted" && v["vehicle"] == HOLD && v["command"] == "resume"
    });
    assert!(
        !log.iter().any(|v| v["event"] == "failsafe_entered"
            && v["vehicle"] != HOLD
            && v["cause"] == "operator_hold"),
        "another vehicle was held: {log:?}"
    );

    // Stop the shore (it finishes its recording); the commands are in it.
    shore.terminate();
    let status = shore.wait_exit(Duration::from_secs(30));
    assert!(status.code().is_some(), "shore: {status}\n{}", shore.tail());
    drop(agents);
    tank.kill();
    router.close().await;
    let messages = shoal_shore::record::read_file(&record).expect("recording");
    let commands: Vec<String> = messages
        .iter()
        .filter(|m| m.topic == format!("shoal/lab/{HOLD}/cmd"))
        .filter_map(|m| serde_json::from_slice::<Value>(&m.payload).ok())
        .filter(|v| v["kind"] == "command")
        .map(|v| v["body"]["command"].as_str().unwrap_or_default().to_owned())
        .collect();
    assert!(
        commands.first().map(String::as_str) == Some("hold")
            && commands.iter().any(|c| c == "resume"),
        "commands recorded for {HOLD}: {commands:?}"
    );

    // The recording in the same page.
    let replay = Proc::spawn(
        "replay",
        &dir,
        &[
            "replay",
            record.to_str().unwrap(),
            "--console",
            "127.0.0.1:0",
            "--speed",
            "4",
            "--mission",
            MISSION,
            "--console-token-file",
            token_file.to_str().unwrap(),
            "--json",
        ],
    );
    let url = console_url(&replay);
    let replay_png = dir.join("console-replay.png");
    let steps = browse(
        &python,
        &dir,
        "browser-replay",
        &[
            "replay",
            &url,
            &VEHICLES.join(","),
            replay_png.to_str().unwrap(),
        ],
    );
    eprintln!("console screenshot (replay): {}", replay_png.display());
    let r = step(&steps, "replay");
    for v in VEHICLES {
        assert!(
            r["error_points"][v].as_u64().unwrap_or(0) > 0,
            "{v}: no tracking-error series in the replay: {r}"
        );
    }
    assert_eq!(
        r["command_buttons"], 0,
        "a replay shows command buttons: {r}"
    );
    drop(replay);
}

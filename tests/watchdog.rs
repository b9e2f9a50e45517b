//! The tank's command watchdog: the vehicle of an agent killed mid-run stops thrusting within
//! the watchdog time (`[tank] command_timeout_s`, 1 s by default) — separate processes on
//! loopback, the tank in lockstep with a short deadline, so that sim time, not the machine's
//! speed, says when each command was applied.

use std::time::Duration;

use crate::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_agents_vehicle_gets_zero_thrust_within_the_watchdog_time() {
    let dir = scratch("watchdog");
    let base =
        std::fs::read_to_string(repo().join("scenarios/missions/fleet/two-lirmia-tank.toml"))
            .expect("two-lirmia tank scenario");
    let short = base.replace("duration_s = 600.0", "duration_s = 8.0");
    assert_ne!(short, base);
    let scenario = dir.join("tank.toml");
    std::fs::write(&scenario, short).unwrap();
    let router = Router::open().await;
    let client = client_config(&dir, "client", router.port);
    let cfg = client.to_str().unwrap();
    let (_sub, states) = observe(&router.session, "shoal/lab/*/state").await;
    let tank = Proc::spawn(
        "tank",
        &dir,
        &[
            "tank",
            "--scenario",
            scenario.to_str().unwrap(),
            "--zenoh-config",
            cfg,
            "--fleet",
            "lab",
            "--deadline-ms",
            "250",
            "--json",
        ],
    );
    let agent_file = repo().join("scenarios/missions/fleet/two-lirmia-agent.toml");
    let mut agents: Vec<Proc> = ["auv1", "auv2"]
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
                    agent_file.to_str().unwrap(),
                    "--zenoh-config",
                    cfg,
                ],
            )
        })
        .collect();
    let mut log = Vec::new();
    wait_seen(
        &states,
        &mut log,
        "auv2 running 2 s into the run",
        Duration::from_secs(60),
        |s| vehicle_of(&s.key) == "auv2" && s.msg["t_s"].as_f64().unwrap_or(0.0) >= 2.0,
    );
    agents[1].kill();
    drain(&states, &mut log);
    let last_state_t = log
        .iter()
        .filter(|s| vehicle_of(&s.key) == "auv2")
        .filter_map(|s| s.msg["t_s"].as_f64())
        .fold(f64::NEG_INFINITY, f64::max);

    let summary = tank.wait_json("the tank's summary", Duration::from_secs(60), |v| {
        v.get("vehicles").is_some()
    });
    let vehicle = |id: &str| {
        summary["vehicles"]
            .as_array()
            .unwrap()
            .iter()
            .find(|v| v["id"] == id)
            .unwrap_or_else(|| panic!("no {id} in {summary}"))
            .clone()
    };
    let auv2 = vehicle("auv2");
    let reason = auv2["failsafe"]["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("command watchdog"), "{auv2}");
    let zeroed_t = auv2["failsafe"]["t_s"].as_f64().unwrap();
    // In lockstep the tank applies the command of tick k at t_k. The agent publishes its state
    // before its thrust, at most every other tick (its state period equals the control
    // period, so rounding can skip one), and may die between the two: its last command is for
    // the tick of the last state seen, give or take one period (two after it). The watchdog
    // zeroes the thrust once that command is older than 1 s, at the next substep (0.01 s).
    let delay = zeroed_t - last_state_t;
    eprintln!("watchdog: last auv2 state at t = {last_state_t} s, thrust zeroed at {zeroed_t} s");
    assert!(
        (1.01 - 0.18 - 1e-6..=1.01 + 2.0 * 0.18 + 1e-6).contains(&delay),
        "thrust zeroed {delay} s after the last state (watchdog 1 s, period 0.18 s): {auv2}"
    );
    let auv1 = vehicle("auv1");
    assert!(auv1["failsafe"].is_null(), "auv1 kept its commands: {auv1}");
    drop(agents);
    drop(tank);
    router.close().await;
}

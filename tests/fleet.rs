//! Whole-system tests: separate OS processes on loopback — `shoal tank` (lockstep), four
//! `shoal agent`, `shoal shore` — around a router session owned by the test, which also
//! observes the fleet's traffic.
//!
//! The fleet is `scenarios/missions/four-lirmia.toml` in `scenarios/missions/fleet/`. Every
//! step waits for an event (a liveliness token, a shore report on stdout, an observed message)
//! with a bound; none sleeps.

use std::collections::BTreeMap;
use std::time::Duration;

use crate::support::lab::recorded_states;
use crate::support::*;
use serde_json::Value;
use shoal_link::wait_alive;

const VEHICLES: [&str; 4] = ["auv1", "auv2", "auv3", "auv4"];
const MISSION: &str = "scenarios/missions/four-lirmia.toml";
const TANK: &str = "scenarios/missions/fleet/four-lirmia-tank.toml";
const AGENT: &str = "scenarios/missions/fleet/four-lirmia-agent.toml";
/// Bound of a whole mission, wall clock (lockstep runs faster than real time).
const MISSION_WALL: Duration = Duration::from_secs(240);
const STARTUP: Duration = Duration::from_secs(60);

struct Fleet {
    dir: std::path::PathBuf,
    router: Router,
    shore: Proc,
    tank: Proc,
    agents: BTreeMap<&'static str, Proc>,
    client: std::path::PathBuf,
    record: std::path::PathBuf,
}

fn agent(dir: &std::path::Path, client: &std::path::Path, v: &str, n: u32) -> Proc {
    let cfg = client.to_str().unwrap();
    Proc::spawn(
        &format!("{v}-{n}"),
        dir,
        &[
            "agent",
            "--vehicle",
            v,
            "--config",
            AGENT,
            "--zenoh-config",
            cfg,
        ],
    )
}

/// Router, shore (through a forwarder the test can cut, if `forward`), tank, four agents;
/// returns once the shore's token is up and every agent's token is seen by the router.
async fn start(name: &str, forward: bool) -> (Fleet, Option<Forwarder>) {
    let dir = scratch(name);
    let router = Router::open().await;
    let forwarder = forward.then(|| Forwarder::start(router.port));
    let client = client_config(&dir, "client", router.port);
    let shore_cfg = client_config(
        &dir,
        "shore",
        forwarder.as_ref().map_or(router.port, |f| f.port),
    );
    let record = dir.join("shore.mcap");
    let shore = Proc::spawn(
        "shore",
        &dir,
        &[
            "shore",
            "--mission",
            MISSION,
            "--zenoh-config",
            shore_cfg.to_str().unwrap(),
            "--record",
            record.to_str().unwrap(),
            "--json",
        ],
    );
    router.wait_shore(&shore, STARTUP).await;
    let tank = Proc::spawn(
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
            "--deadline-ms",
            "250",
            "--startup-timeout-s",
            "60",
            "--json",
        ],
    );
    let agents: BTreeMap<&str, Proc> = VEHICLES
        .iter()
        .map(|v| (*v, agent(&dir, &client, v, 1)))
        .collect();
    let tokens: Vec<String> = VEHICLES
        .iter()
        .map(|v| format!("shoal/lab/{v}/alive"))
        .collect();
    if let Err(e) = wait_alive(&router.session, "shoal/lab/*/alive", &tokens, STARTUP).await {
        let tails: Vec<String> = agents.values().map(Proc::tail).collect();
        panic!("{e}\n{}\n{}", tank.tail(), tails.join("\n"));
    }
    let fleet = Fleet {
        dir,
        router,
        shore,
        tank,
        agents,
        client,
        record,
    };
    (fleet, forwarder)
}

fn event<'a>(v: &'a Value, name: &str) -> Option<&'a Value> {
    (v["event"] == name).then_some(v)
}

fn is_event(v: &Value, name: &str, vehicle: &str) -> bool {
    event(v, name).is_some() && v["vehicle"] == vehicle
}

/// Waits for the shore's `acked` report of every vehicle.
fn wait_all_acked(shore: &Proc) {
    let mut acked = std::collections::BTreeSet::new();
    while acked.len() < VEHICLES.len() {
        let v = shore.wait_json("an `acked` report of every vehicle", MISSION_WALL, |v| {
            v["event"] == "acked"
        });
        acked.insert(v["vehicle"].as_str().unwrap_or_default().to_owned());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn four_vehicles_complete_a_mission_and_every_state_is_recorded() {
    let (mut f, _) = start("fleet-complete", false).await;
    let (_sub, states) = observe(&f.router.session, "shoal/lab/*/state").await;

    let planned = f.shore.wait_json("the mission plan", MISSION_WALL, |v| {
        v["event"] == "mission_planned"
    });
    let epoch = planned["start_epoch_s"].as_f64().unwrap();
    wait_all_acked(&f.shore);
    let summary = f
        .shore
        .wait_json("the summary", MISSION_WALL, |v| v["event"] == "summary");
    let status = f.shore.wait_exit(Duration::from_secs(30));
    assert!(
        status.success(),
        "shore exit {status}: {summary}\n{}",
        f.shore.tail()
    );
    assert_eq!(summary["success"], true, "{summary}");
    assert_eq!(summary["ended"], true);
    for v in summary["vehicles"].as_array().unwrap() {
        assert_eq!(v["outcome"], "completed", "{v}");
        assert_eq!(v["times_lost"], 0, "{v}");
        // The paths were tracked: RMS depth error after settling well inside the alert limit.
        let z = v["errors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["axis"] == "z")
            .expect("z errors");
        assert!(z["rms"].as_f64().unwrap() < 0.3, "{v}");
    }

    // The recording holds every state message of every vehicle, in sequence: 1, 2, 3, … with
    // no gap, through the end of the path.
    let rec = recorded_states(&f.record);
    assert_eq!(rec.len(), 4, "{:?}", rec.keys());
    for (vehicle, list) in &rec {
        for (i, (seq, _, _)) in list.iter().enumerate() {
            assert_eq!(*seq, i as u64 + 1, "{vehicle}: state #{i} has seq {seq}");
        }
        assert!(
            list.windows(2).all(|w| w[1].1 > w[0].1),
            "{vehicle}: t_s not increasing"
        );
        let last = list.last().unwrap();
        assert!(
            last.1 >= epoch + 30.0 && last.2 == "done",
            "{vehicle}: last recorded state {last:?}"
        );
        let counted = summary["vehicles"]
            .as_array()
            .unwrap()
            .iter()
            .find(|v| v["vehicle"] == vehicle.as_str())
            .unwrap()["state_messages"]
            .as_u64()
            .unwrap();
        assert!(
            list.len() as u64 >= counted,
            "{vehicle}: {} recorded, {counted} handled",
            list.len()
        );
    }
    // And it is the same stream the test's own subscriber saw, message for message.
    let mut seen = Vec::new();
    drain(&states, &mut seen);
    for (vehicle, list) in &rec {
        let max = list.last().unwrap().0;
        let observed: Vec<u64> = seen
            .iter()
            .filter(|s| vehicle_of(&s.key) == vehicle && s.msg["seq"].as_u64().unwrap_or(0) <= max)
            .map(|s| s.msg["seq"].as_u64().unwrap())
            .collect();
        let recorded: Vec<u64> = list.iter().map(|s| s.0).collect();
        assert_eq!(observed, recorded, "{vehicle}");
    }
    eprintln!(
        "complete: epoch {epoch} s, recorded {} messages, states per vehicle {:?}, summary t = {}",
        summary["recorded"],
        rec.iter()
            .map(|(k, v)| (k.clone(), v.len()))
            .collect::<Vec<_>>(),
        summary["t_s"]
    );
    drop(f.agents);
    f.tank.kill();
    f.router.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_agent_is_lost_within_a_second_and_a_restarted_one_rejoins() {
    let (mut f, _) = start("fleet-kill", false).await;
    let (_sub, states) = observe(&f.router.session, "shoal/lab/*/state").await;
    let mut log = Vec::new();
    let planned = f.shore.wait_json("the mission plan", MISSION_WALL, |v| {
        v["event"] == "mission_planned"
    });
    let epoch = planned["start_epoch_s"].as_f64().unwrap();
    wait_all_acked(&f.shore);

    // Mid-mission: auv2 is tracking, 5 s into its path.
    wait_seen(
        &states,
        &mut log,
        "auv2 tracking 5 s into the path",
        MISSION_WALL,
        |s| {
            vehicle_of(&s.key) == "auv2"
                && s.msg["t_s"].as_f64().unwrap_or(0.0) >= epoch + 5.0
                && s.msg["body"]["mode"] == "tracking"
        },
    );
    let mut dead = f.agents.remove("auv2").unwrap();
    dead.kill();
    let lost = f.shore.wait_json("auv2 reported lost", MISSION_WALL, |v| {
        is_event(v, "lost", "auv2")
    });
    drain(&states, &mut log);
    let last_state_t = log
        .iter()
        .filter(|s| vehicle_of(&s.key) == "auv2")
        .filter_map(|s| s.msg["t_s"].as_f64())
        .fold(f64::NEG_INFINITY, f64::max);
    let lost_t = lost["t_s"].as_f64().unwrap();
    let delay = lost_t - last_state_t;
    eprintln!(
        "kill: last auv2 state at t = {last_state_t} s, reported lost at t = {lost_t} s ({delay:.3} s of sim time; {lost})"
    );
    assert!(
        (0.0..=1.0).contains(&delay),
        "lost {delay} s of sim time after its last state: {lost}"
    );

    // The others carry on: each keeps tracking 2 s past the loss, with no alert of its own.
    for v in ["auv1", "auv3", "auv4"] {
        wait_seen(
            &states,
            &mut log,
            &format!("{v} tracking 2 s after the loss"),
            MISSION_WALL,
            |s| {
                vehicle_of(&s.key) == v
                    && s.msg["t_s"].as_f64().unwrap_or(0.0) >= lost_t + 2.0
                    && s.msg["body"]["mode"] == "tracking"
            },
        );
    }

    // The restarted agent rejoins and gets the rest of its path.
    let client = f.client.clone();
    f.agents.insert("auv2", agent(&f.dir, &client, "auv2", 2));
    let rejoined = f.shore.wait_json("auv2 rejoining", MISSION_WALL, |v| {
        is_event(v, "rejoined", "auv2")
    });
    let reacked = f
        .shore
        .wait_json("auv2's new path acknowledged", MISSION_WALL, |v| {
            is_event(v, "acked", "auv2")
        });
    eprintln!("restart: {rejoined}\n         {reacked}");
    assert!(
        reacked["start_epoch_s"].as_f64().unwrap() > rejoined["t_s"].as_f64().unwrap(),
        "a new epoch ahead: {reacked}"
    );

    // Its new process tracks the rest of the path.
    let resumed = wait_seen(
        &states,
        &mut log,
        "auv2 tracking again",
        MISSION_WALL,
        |s| {
            vehicle_of(&s.key) == "auv2"
                && s.msg["seq"].as_u64().unwrap_or(0) >= 1
                && s.msg["body"]["mode"] == "tracking"
                && s.msg["t_s"].as_f64().unwrap_or(0.0)
                    >= reacked["start_epoch_s"].as_f64().unwrap()
        },
    );
    eprintln!(
        "restart: auv2 tracking again at t = {} s (seq {})",
        resumed.msg["t_s"], resumed.msg["seq"]
    );

    let summary = f
        .shore
        .wait_json("the summary", MISSION_WALL, |v| v["event"] == "summary");
    f.shore.wait_exit(Duration::from_secs(30));
    let by_id = |id: &str| {
        summary["vehicles"]
            .as_array()
            .unwrap()
            .iter()
            .find(|v| v["vehicle"] == id)
            .cloned()
            .unwrap()
    };
    for v in ["auv1", "auv3", "auv4"] {
        let s = by_id(v);
        assert_eq!(s["outcome"], "completed", "{s}");
        assert_eq!(s["times_lost"], 0, "{s}");
    }
    // auv2's outcome depends on the tank too (how its vehicle fared while no agent drove it);
    // what the shore owes is the bookkeeping: lost once, rejoined once, assigned again.
    let s2 = by_id("auv2");
    assert_eq!(
        (s2["times_lost"].as_u64(), s2["rejoins"].as_u64()),
        (Some(1), Some(1)),
        "{s2}"
    );
    assert!(s2["attempts"].as_u64().unwrap() >= 1, "{s2}");
    eprintln!("kill: auv2 outcome {}", s2["outcome"]);
    drop(f.agents);
    f.tank.kill();
    f.router.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_vehicle_cut_off_from_shore_holds_then_surfaces() {
    // The shore reaches the router only through a forwarder the test can cut: a shore link
    // that goes down mid-mission and stays down.
    let (mut f, forwarder) = start("fleet-cut", true).await;
    let forwarder = forwarder.expect("forwarder");
    let (_fs, failsafe) = observe(&f.router.session, "shoal/lab/*/failsafe").await;
    let (_st, states) = observe(&f.router.session, "shoal/lab/*/state").await;
    let shore = &mut f.shore;
    let planned = shore.wait_json("the mission plan", MISSION_WALL, |v| {
        v["event"] == "mission_planned"
    });
    let epoch = planned["start_epoch_s"].as_f64().unwrap();
    wait_all_acked(shore);
    let mut log = Vec::new();
    let mut tracking = std::collections::BTreeSet::new();
    while tracking.len() < VEHICLES.len() {
        let s = wait_seen(
            &states,
            &mut log,
            "every vehicle tracking 2 s into its path",
            MISSION_WALL,
            |s| {
                s.msg["body"]["mode"] == "tracking"
                    && s.msg["t_s"].as_f64().unwrap_or(0.0) >= epoch + 2.0
            },
        );
        tracking.insert(vehicle_of(&s.key).to_owned());
    }

    forwarder.cut();
    // Every vehicle: nominal → hold (shore link lost) → surfacing (hold timeout) → surfaced.
    let mut fs_log = Vec::new();
    let mut want: std::collections::BTreeSet<(String, &str)> = VEHICLES
        .iter()
        .flat_map(|v| ["hold", "surfacing", "surfaced"].map(|to| (v.to_string(), to)))
        .collect();
    while !want.is_empty() {
        let what = format!("the failsafe transitions {want:?}");
        let s = wait_seen(&failsafe, &mut fs_log, &what, MISSION_WALL, |_| true);
        let to = s.msg["body"]["to"].as_str().unwrap_or_default().to_owned();
        want.retain(|(v, t)| !(v == vehicle_of(&s.key) && *t == to));
    }
    for s in &fs_log {
        let b = &s.msg["body"];
        let cause = match b["to"].as_str() {
            Some("hold") => "shore_link_lost",
            Some("surfacing") => "hold_timeout",
            Some("surfaced") => "reached_surface",
            _ => panic!("unexpected transition {}", s.msg),
        };
        assert_eq!(b["cause"], cause, "{}", s.msg);
    }
    // The states say so too: every vehicle at (or above) the surface depth, in failsafe mode.
    let mut up = std::collections::BTreeSet::new();
    while up.len() < VEHICLES.len() {
        let s = wait_seen(
            &states,
            &mut log,
            "every vehicle's state at the surface",
            MISSION_WALL,
            |s| {
                s.msg["body"]["mode"] == "failsafe"
                    && s.msg["body"]["pose"]["depth_m"].as_f64().unwrap_or(9.0) <= 0.3
            },
        );
        if up.insert(vehicle_of(&s.key).to_owned()) {
            eprintln!(
                "cut: {} surfaced, state at t = {} s, depth {} m",
                vehicle_of(&s.key),
                s.msg["t_s"],
                s.msg["body"]["pose"]["depth_m"]
            );
        }
    }
    // The cut-off shore saw every vehicle lost; stopped, it still finishes its recording.
    let mut lost = std::collections::BTreeSet::new();
    while lost.len() < VEHICLES.len() {
        let j = shore.wait_json("the shore losing every vehicle", MISSION_WALL, |j| {
            j["event"] == "lost"
        });
        lost.insert(j["vehicle"].as_str().unwrap_or_default().to_owned());
    }
    shore.terminate();
    let summary = shore.wait_json("the summary after SIGTERM", Duration::from_secs(30), |v| {
        v["event"] == "summary"
    });
    assert_eq!(summary["ended"], false, "{summary}");
    let status = shore.wait_exit(Duration::from_secs(30));
    assert_eq!(status.code(), Some(3), "{summary}");
    let rec = recorded_states(&f.record);
    assert_eq!(rec.len(), 4);
    for (vehicle, list) in &rec {
        assert!(
            list.iter().enumerate().all(|(i, s)| s.0 == i as u64 + 1),
            "{vehicle}: gap in the recording"
        );
    }
    drop(f.agents);
    f.tank.kill();
    f.router.close().await;
}

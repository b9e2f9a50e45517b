//! The fleet scenarios of `scenarios/fleet/` (its README lists them), each run as a user runs
//! it: `shoal shore --mission`, `shoal tank --realtime --no-assign-paths` and one `shoal agent`
//! per vehicle, separate processes on loopback around a router the test owns. The outcome is
//! read from the shore's reports and summary (`--json`) and the collisions from the tank's run
//! summary (`--json`, its `collisions`).
//!
//! Real time, not lockstep: the scenarios' agents run on their own timers (their files say
//! why). Every wait is on an event with a bound; nothing sleeps; no duration is asserted. Each
//! test prints its wall time and the numbers it read.

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::support::rehearsal::Rehearsal;
use crate::support::{repo, vehicle_summary};
use serde_json::Value;

/// What a run ended with.
struct Outcome {
    /// The shore's `summary` line.
    summary: Value,
    /// The tank's run summary.
    tank: Value,
}

/// Starts `scenarios/fleet/<name>/` on `mission`, no link cut.
async fn start(name: &str, mission: &str, vehicles: &[(&str, &str)]) -> Rehearsal {
    crate::support::rehearsal::start(name, mission, vehicles, None).await
}

fn finish(f: &mut Rehearsal) -> Outcome {
    let (summary, tank) = f.finish();
    Outcome { summary, tank }
}

/// Per axis of `v`: (RMS, max |e|), m or rad, as the shore measured them after settling.
fn errors(summary: &Value, v: &str) -> BTreeMap<String, (f64, f64)> {
    vehicle_summary(summary, v)["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e["axis"].as_str().unwrap().to_owned(),
                (e["rms"].as_f64().unwrap(), e["max_abs"].as_f64().unwrap()),
            )
        })
        .collect()
}

fn collisions(tank: &Value) -> Vec<(String, String, f64)> {
    tank["collisions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["a"].as_str().unwrap().to_owned(),
                c["b"].as_str().unwrap().to_owned(),
                c["t_s"].as_f64().unwrap(),
            )
        })
        .collect()
}

fn assert_completed(summary: &Value, vehicles: &[&str]) {
    for v in vehicles {
        let s = vehicle_summary(summary, v);
        assert_eq!(s["outcome"], "completed", "{s}");
        assert_eq!(s["times_lost"], 0, "{s}");
    }
}

/// The failsafe transitions the shore reported for `v`: (mode, cause).
fn failsafes(f: &Rehearsal, v: &str) -> Vec<(String, String)> {
    f.reports("failsafe_entered", Some(v))
        .iter()
        .map(|r| {
            (
                r["mode"].as_str().unwrap_or("").to_owned(),
                r["cause"].as_str().unwrap_or("").to_owned(),
            )
        })
        .collect()
}

fn print_errors(name: &str, summary: &Value, vehicles: &[&str]) {
    for v in vehicles {
        let e: Vec<String> = errors(summary, v)
            .iter()
            .map(|(axis, (rms, max))| format!("{axis} {rms:.3}/{max:.3}"))
            .collect();
        eprintln!("{name}: {v} RMS/max {}", e.join(", "));
    }
}

const ROVS4: [&str; 4] = ["rov1", "rov2", "rov3", "rov4"];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn survey_four_all_complete_without_a_collision() {
    let vehicles = ROVS4.map(|v| (v, "agent.toml"));
    let mut f = start("survey-four", "mission.toml", &vehicles).await;
    let out = finish(&mut f);
    assert_eq!(out.summary["success"], true, "{}", out.summary);
    assert_completed(&out.summary, &ROVS4);
    assert_eq!(collisions(&out.tank), [], "{}", out.tank);
    print_errors("survey-four", &out.summary, &ROVS4);
    f.close("survey-four").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn crossing_paths_are_re_timed_and_do_not_collide() {
    let vehicles = [("rov1", "agent.toml"), ("rov2", "agent.toml")];
    let mut f = start("crossing", "mission.toml", &vehicles).await;
    let out = finish(&mut f);
    let planned = f.reports("mission_planned", None)[0].clone();
    let shifts = &planned["shifts_s"];
    // rov1 goes first (mission order); rov2 is delayed until the pair clears.
    assert_eq!(shifts["rov1"], 0.0, "{planned}");
    assert!(shifts["rov2"].as_f64().unwrap() > 0.0, "{planned}");
    assert_eq!(
        vehicle_summary(&out.summary, "rov2")["shift_s"],
        shifts["rov2"]
    );
    assert_completed(&out.summary, &["rov1", "rov2"]);
    assert_eq!(collisions(&out.tank), [], "{}", out.tank);
    eprintln!("crossing: rov2 re-timed by {} s", shifts["rov2"]);
    print_errors("crossing", &out.summary, &["rov1", "rov2"]);
    f.close("crossing").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn crossing_paths_with_deconfliction_off_collide_and_the_tank_reports_it() {
    // The two missions are the same but for the strategy (and the names).
    let read = |f: &str| -> toml::Table {
        let p: PathBuf = repo().join("scenarios/fleet/crossing").join(f);
        toml::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
    };
    let (mut on, off) = (read("mission.toml"), read("mission-no-deconfliction.toml"));
    assert_eq!(off["deconfliction"]["strategy"].as_str(), Some("off"));
    for k in ["mission", "description"] {
        on.insert(k.into(), off[k].clone());
    }
    on["deconfliction"]
        .as_table_mut()
        .unwrap()
        .insert("strategy".into(), "off".into());
    assert_eq!(
        on, off,
        "mission-no-deconfliction.toml is mission.toml with strategy off"
    );

    let vehicles = [("rov1", "agent.toml"), ("rov2", "agent.toml")];
    let mut f = start("crossing", "mission-no-deconfliction.toml", &vehicles).await;
    let out = finish(&mut f);
    let planned = f.reports("mission_planned", None)[0].clone();
    assert_eq!(planned["shifts_s"]["rov2"], 0.0, "{planned}");
    let hits = collisions(&out.tank);
    assert!(
        hits.iter().any(|(a, b, _)| a == "rov1" && b == "rov2"),
        "no rov1-rov2 collision: {}",
        out.tank
    );
    eprintln!(
        "crossing, deconfliction off: the tank's collisions {hits:?}; outcomes {} {}",
        vehicle_summary(&out.summary, "rov1")["outcome"],
        vehicle_summary(&out.summary, "rov2")["outcome"]
    );
    print_errors("crossing-off", &out.summary, &["rov1", "rov2"]);
    f.close("crossing-off").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_dead_thruster_is_flagged_and_the_vehicle_surfaces() {
    let vehicles = [("rov1", "agent.toml"), ("rov2", "agent.toml")];
    let mut f = start("dead-thruster", "mission.toml", &vehicles).await;
    let out = finish(&mut f);
    let flagged: Vec<String> = f
        .reports("actuator_fault", None)
        .iter()
        .map(|r| format!("{} at t = {}: {}", r["vehicle"], r["t_s"], r["detail"]))
        .collect();
    eprintln!(
        "dead-thruster: actuator faults {flagged:?}; rov1 {:?}, rov2 {:?}",
        failsafes(&f, "rov1"),
        failsafes(&f, "rov2")
    );
    print_errors("dead-thruster", &out.summary, &["rov1", "rov2"]);
    // rov1, whose thruster 4 died, is flagged for that thruster (the model rule of
    // shoal_agent::actuator) and surfaces (on_actuator_fault = "surface"); rov2, on the same
    // path with every thruster, is neither.
    let rov1 = f.reports("actuator_fault", Some("rov1"));
    assert_eq!(rov1.len(), 1, "{flagged:?}");
    assert_eq!(rov1[0]["thruster"], 4, "{flagged:?}");
    assert_eq!(
        failsafes(&f, "rov1"),
        [
            ("surfacing".to_owned(), "actuator_fault".to_owned()),
            ("surfaced".to_owned(), "reached_surface".to_owned())
        ]
    );
    assert_eq!(vehicle_summary(&out.summary, "rov1")["outcome"], "failsafe");
    assert!(
        f.reports("actuator_fault", Some("rov2")).is_empty(),
        "{flagged:?}"
    );
    assert_completed(&out.summary, &["rov2"]);
    assert_eq!(collisions(&out.tank), [], "{}", out.tank);
    f.close("dead-thruster").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_depth_sensor_dropout_stops_the_vehicle_and_the_other_completes() {
    let vehicles = [("rov1", "agent.toml"), ("rov2", "agent.toml")];
    let mut f = start("depth-dropout", "mission.toml", &vehicles).await;
    let out = finish(&mut f);
    eprintln!(
        "depth-dropout: rov1 {:?}, rov2 {:?}",
        failsafes(&f, "rov1"),
        failsafes(&f, "rov2")
    );
    // No depth for longer than sensor_timeout_s: on_sensor_timeout = "stop", latched after
    // the sensor is back.
    assert_eq!(
        failsafes(&f, "rov1"),
        [("stopped".to_owned(), "sensor_timeout".to_owned())]
    );
    let entered = f.reports("failsafe_entered", Some("rov1"))[0];
    assert_eq!(entered["alarm"], true, "{entered}");
    assert_eq!(vehicle_summary(&out.summary, "rov1")["outcome"], "failsafe");
    assert!(failsafes(&f, "rov2").is_empty());
    assert_completed(&out.summary, &["rov2"]);
    assert_eq!(collisions(&out.tank), [], "{}", out.tank);
    f.close("depth-dropout").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cross_current_gives_both_controllers_bounded_tracking_errors() {
    let vehicles = [("rov1", "agent-gsta.toml"), ("rov2", "agent-bbsc.toml")];
    let mut f = start("cross-current", "mission.toml", &vehicles).await;
    let out = finish(&mut f);
    print_errors(
        "cross-current (rov1 GSTA, rov2 BBSC)",
        &out.summary,
        &["rov1", "rov2"],
    );
    for (v, law) in [("rov1", "GSTA"), ("rov2", "BBSC")] {
        let e = errors(&out.summary, v);
        // Every tracked axis the shore judges is reported, finite and bounded: the largest
        // error stays inside the tank's 20 m x 14 m (no vehicle swept away).
        assert_eq!(
            e.keys().map(String::as_str).collect::<Vec<_>>(),
            ["x", "y", "yaw", "z"],
            "{v} ({law})"
        );
        for (axis, (rms, max)) in &e {
            assert!(
                rms.is_finite() && max.is_finite() && *rms <= *max,
                "{v} ({law}) {axis}: {rms} / {max}"
            );
        }
        assert!(e["y"].1 < 7.0, "{v} ({law}) swept across the tank: {e:?}");
        eprintln!(
            "cross-current: {v} ({law}) outcome {}, failsafes {:?}",
            vehicle_summary(&out.summary, v)["outcome"],
            failsafes(&f, v)
        );
    }
    assert_eq!(collisions(&out.tank), [], "{}", out.tank);
    f.close("cross-current").await;
}

//! The fleet scenarios of `scenarios/fleet/` in which one vehicle loses its shore link alone:
//! `shore-link-lost` (it holds, then surfaces; the others go on) and `spare` (a spare takes
//! over its lanes). As `fleet_scenarios`, separate processes on loopback around a router the
//! test owns, the tank in real time; the cut vehicle's agent has two Zenoh sessions — its tank
//! link straight to the router (`--tank-zenoh-config`: the vehicle's own bus), its shore link
//! through a TCP forwarder the test closes, as a real vehicle loses its tether or acoustic link
//! but not its autopilot.
//!
//! Every wait is on an event with a bound; nothing sleeps; no duration is asserted. Each test
//! prints its wall time and what it read.

use std::time::Instant;

use crate::support::rehearsal::{self, Rehearsal, WALL};
use crate::support::*;
use serde_json::Value;

/// Starts `scenarios/fleet/<name>/`, every vehicle on `agent.toml`, `cut`'s shore link
/// through the forwarder.
async fn start(name: &str, vehicles: &[&str], cut: &str) -> Rehearsal {
    let agents: Vec<(&str, &str)> = vehicles.iter().map(|v| (*v, "agent.toml")).collect();
    rehearsal::start(name, "mission.toml", &agents, Some(cut)).await
}

/// Waits until `v`'s state says it is tracking at least `tau_s` into its path.
fn wait_tracking(
    states: &std::sync::mpsc::Receiver<Seen>,
    v: &str,
    epoch: f64,
    tau_s: f64,
) -> Value {
    let mut log = Vec::new();
    let s = wait_seen(
        states,
        &mut log,
        &format!("{v} tracking {tau_s} s into its path"),
        WALL,
        |s| {
            vehicle_of(&s.key) == v
                && s.msg["body"]["mode"] == "tracking"
                && s.msg["t_s"].as_f64().unwrap_or(0.0) >= epoch + tau_s
        },
    );
    s.msg
}

/// The hold, the surfacing and the stop at the surface of agent.toml's [failsafe], in order.
const HOLD_THEN_SURFACE: [&str; 3] = [
    "Nominal -> Hold (ShoreLinkLost)",
    "Hold -> Surfacing (HoldTimeout)",
    "Surfacing -> Surfaced (ReachedSurface)",
];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shore_link_lost() {
    const VEHICLES: [&str; 3] = ["rov1", "rov2", "rov3"];
    let mut f = start("shore-link-lost", &VEHICLES, "rov2").await;
    let (_st, states) = observe(&f.router.session, "shoal/lab/*/state").await;
    let (_se, sensors) = observe(&f.router.session, "shoal/lab/tank/rov2/sensors").await;
    let epoch = f.wait_acked(&VEHICLES);
    // On its first lane, 8 s into its path.
    let at_cut = wait_tracking(&states, "rov2", epoch, 8.0);
    let cut_at = Instant::now();
    f.forwarder().cut();
    let lost = f.wait_report("lost", "rov2");
    assert_eq!(lost["cause"], "liveliness", "{lost}");

    // The tank still hears rov2 (its own bus): it comes up to the surface where it was. (The
    // tank's clock is its own, the agents' is the wall clock: samples are told apart by when
    // the test saw them.)
    let mut log = Vec::new();
    let up = wait_seen(&sensors, &mut log, "rov2 at the surface", WALL, |s| {
        s.at > cut_at && s.msg["body"]["depth_m"].as_f64().is_some_and(|d| d <= 0.35)
    });
    let ne = |m: &Value| {
        let p = &m["body"]["position_ned_m"];
        (p[0].as_f64(), p[1].as_f64())
    };
    let pose = &at_cut["body"]["pose"];
    let cut_ne = (
        pose["north_m"].as_f64().unwrap(),
        pose["east_m"].as_f64().unwrap(),
    );
    // The last position fix before it surfaced: it held where it was instead of going on along
    // its lane (0.25 m/s: its path would have carried it (t_up - t_cut) x 0.25 m further north).
    let fix = log
        .iter()
        .rev()
        .filter(|s| s.at > cut_at)
        .find_map(|s| match ne(&s.msg) {
            (Some(n), Some(e)) => Some((n, e)),
            _ => None,
        })
        .expect("position fixes after the cut");
    let up_s = (up.at - cut_at).as_secs_f64();
    let moved = (fix.0 - cut_ne.0).hypot(fix.1 - cut_ne.1);
    eprintln!(
        "shore-link-lost: cut at {cut_ne:?}; at the surface {up_s:.1} s later at {fix:?} ({moved:.2} m away; its path would have gone {:.2} m)",
        0.25 * up_s
    );
    assert!(
        moved < 1.0,
        "rov2 moved {moved:.2} m after its link was cut"
    );

    // The others go on to the end.
    f.wait_report("vehicle_done", "rov1");
    f.wait_report("vehicle_done", "rov3");
    let (summary, tank) = f.finish();
    assert_eq!(
        vehicle_summary(&summary, "rov1")["outcome"],
        "completed",
        "{summary}"
    );
    assert_eq!(
        vehicle_summary(&summary, "rov3")["outcome"],
        "completed",
        "{summary}"
    );
    assert_eq!(
        vehicle_summary(&summary, "rov2")["outcome"],
        "lost",
        "{summary}"
    );
    assert_eq!(summary["success"], false, "{summary}");
    assert_eq!(tank["collisions"], serde_json::json!([]), "{tank}");
    // rov2's own log: it held, then surfaced and stopped there.
    assert_eq!(
        f.transitions("rov2"),
        HOLD_THEN_SURFACE,
        "{}",
        f.agent("rov2").stderr()
    );
    // (rov1 and rov3 hold and surface too, once the shore has stopped at the mission's end.)
    f.close("shore-link-lost").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn spare_takes_over() {
    const VEHICLES: [&str; 3] = ["rov1", "rov2", "rov3"];
    let mut f = start("spare", &VEHICLES, "rov2").await;
    let (_st, states) = observe(&f.router.session, "shoal/lab/*/state").await;
    let epoch = f.wait_acked(&["rov1", "rov2"]);
    // On its approach to its first lane, 2 s into its path.
    wait_tracking(&states, "rov2", epoch, 2.0);
    f.forwarder().cut();
    f.wait_report("lost", "rov2");
    let taken = f.wait_report("taken_over", "rov2");
    eprintln!("spare: {}", taken["detail"]);
    assert_eq!(taken["by"], "rov3", "{taken}");
    assert_eq!(
        (
            &taken["first_lane"],
            &taken["lanes"],
            &taken["skipped_lanes"]
        ),
        (&Value::from(0), &Value::from(2), &Value::from(0)),
        "both of rov2's lanes, none left out: {taken}"
    );
    f.wait_report("acked", "rov3");
    f.wait_report("vehicle_done", "rov1");
    f.wait_report("vehicle_done", "rov3");
    let (summary, tank) = f.finish();
    assert_eq!(summary["success"], true, "{summary}");
    let rov2 = vehicle_summary(&summary, "rov2");
    assert_eq!(rov2["outcome"], "taken_over", "{summary}");
    assert_eq!(rov2["taken_over_by"], "rov3", "{summary}");
    assert_eq!(
        vehicle_summary(&summary, "rov3")["outcome"],
        "completed",
        "{summary}"
    );
    assert_eq!(tank["collisions"], serde_json::json!([]), "{tank}");
    assert_eq!(
        f.transitions("rov2"),
        HOLD_THEN_SURFACE,
        "{}",
        f.agent("rov2").stderr()
    );
    f.close("spare").await;
}

//! Two vehicles driven at each other collide and the collision is reported; the open-loop
//! scenario type runs thrust programmes without a controller.

use std::path::PathBuf;

use shoal_scenario::runner::Run;
use shoal_scenario::summary::Transport;
use shoal_scenario::{Controller, Scenario};

fn checks(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/checks")
        .join(format!("{name}.toml"))
}

#[test]
fn vehicles_driven_at_each_other_collide_and_it_is_reported() {
    let s = Scenario::load(checks("head-on-collision")).unwrap_or_else(|e| panic!("{e}"));
    let mut run = Run::new(&s, None).unwrap();
    run.run_to_end(|_, _| {}).unwrap();
    let summary = run.summary(Transport::Direct, 0.0);
    let hits: Vec<_> = summary
        .collisions
        .iter()
        .filter(|c| (c.a == "north" && c.b == "south") || (c.a == "south" && c.b == "north"))
        .collect();
    assert!(
        !hits.is_empty(),
        "no vehicle–vehicle collision: {:?}",
        summary.collisions
    );
    let c = hits[0];
    assert!(c.impulse > 0.0 && c.t_s > 0.0 && c.t_s < 12.0, "{c:?}");
    // They were 4 m apart nose to nose (hull 0.6 m): they cannot meet in the first second.
    assert!(c.t_s > 1.0, "{c:?}");
    // After the impact they are no longer moving towards each other at full speed: the
    // trace shows them separated by at least a hull length's contact distance.
    let lanes: Vec<_> = run.lanes().collect();
    let last_n = lanes[0].trace.last().unwrap().truth.eta[0];
    let last_s = lanes[1].trace.last().unwrap().truth.eta[0];
    assert!(
        last_n - last_s > 0.5,
        "hulls interpenetrate: x = {last_n} and {last_s}"
    );
    for v in &summary.vehicles {
        assert_eq!(v.controller, Controller::OpenLoop);
        assert!(v.axes.is_empty());
    }
}

#[test]
fn open_loop_thrust_steps_move_the_vehicle_as_commanded() {
    let s = Scenario::load(checks("open-loop-lirmia")).unwrap_or_else(|e| panic!("{e}"));
    let mut run = Run::new(&s, None).unwrap();
    run.run_to_end(|_, _| {}).unwrap();
    let lane = run.lanes().next().unwrap();
    let at = |t: f64| {
        lane.trace
            .iter()
            .min_by(|a, b| (a.t_s - t).abs().total_cmp(&(b.t_s - t).abs()))
            .unwrap()
    };
    // 0–10 s: 20 N down against +3.9 N buoyancy: it dives.
    assert!(at(10.0).truth.eta[2] > at(0.0).truth.eta[2] + 0.5);
    assert_eq!(at(5.0).thrust_n, vec![10.0, 10.0, 0.0, 0.0]);
    // 10–20 s: thrusters off: positive buoyancy brings it up.
    assert!(at(20.0).truth.eta[2] < at(12.0).truth.eta[2]);
    // 20–30 s: the yaw couple (−5 N starboard, +5 N port at ±0.25 m) turns it to starboard… or
    // port: N = Σ y·F_x with F_x along +x: starboard (y = +0.25) pushes back → positive N.
    let yaw_rate = at(29.0).truth.nu[5];
    assert!(yaw_rate > 0.05, "yaw rate {yaw_rate}");
    assert!(
        at(25.0).achieved_body[5] > 2.4,
        "{:?}",
        at(25.0).achieved_body
    );
}

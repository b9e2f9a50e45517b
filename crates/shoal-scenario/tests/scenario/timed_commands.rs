//! A real-time tank's commands act from when they arrive ([`Run::actuate_timed`]): a command
//! that comes 20 ms into a 50 ms period acts for the last 30 ms; before it, the previous one
//! holds; one at 0 s is what the lockstep [`Run::actuate`] does.

use std::path::PathBuf;

use nalgebra::Vector6;
use shoal_msgs::{Actuation, ThrustCommand};
use shoal_scenario::Scenario;
use shoal_scenario::runner::{Run, TimedCommand};

/// Two BlueROV2 Heavy (eight thrusters each), 50 ms ticks of 10 ms substeps.
fn world() -> Run {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/fleet/dead-thruster/tank.toml");
    let s = Scenario::load(file).unwrap_or_else(|e| panic!("{e}"));
    Run::world(&s, None).unwrap().with_trace(true)
}

/// All four horizontal thrusters at `n` newtons: pure surge.
fn surge(tick: u64, n: f64) -> (ThrustCommand, Option<shoal_msgs::ControlReport>) {
    let mut f = vec![0.0; 8];
    f[..4].fill(n);
    let command = ThrustCommand {
        tick,
        t_s: 0.0,
        actuation: Actuation::ThrustN(f),
    };
    (command, None)
}

/// Runs one tick at rest with `first` (from t = 0), then one tick with `timed` for both
/// vehicles, and returns vehicle 0's true state at the start of the third tick.
fn after(timed: Vec<TimedCommand>) -> (Vector6<f64>, Vector6<f64>) {
    let mut run = world();
    let _ = run.sense();
    run.actuate(vec![Some(surge(0, 0.0)), Some(surge(0, 0.0))])
        .unwrap();
    let _ = run.sense();
    run.actuate_timed(vec![timed.clone(), timed]).unwrap();
    let _ = run.sense();
    run.actuate(vec![None, None]).unwrap();
    let row = run.lanes().next().unwrap().trace.last().unwrap().truth;
    (row.eta, row.nu)
}

#[test]
fn a_command_acts_from_when_it_came_and_the_previous_one_holds_until_then() {
    let v = |t: Vec<TimedCommand>| after(t).1[0];
    let all_zero = v(vec![(0.0, surge(1, 0.0))]);
    let all_push = v(vec![(0.0, surge(1, 10.0))]);
    let at_20ms = v(vec![(0.0, surge(1, 0.0)), (0.02, surge(1, 10.0))]);
    let at_40ms = v(vec![(0.04, surge(1, 10.0))]);
    // The later the push comes, the less it moves the vehicle within the tick.
    assert!(
        all_zero < at_40ms && at_40ms < at_20ms && at_20ms < all_push,
        "surge speed: {all_zero} < {at_40ms} < {at_20ms} < {all_push}"
    );
    // Before the first command of the period the previous one (zero thrust) holds: a zero
    // command at 0 s changes nothing.
    assert_eq!(
        after(vec![(0.02, surge(1, 10.0))]),
        after(vec![(0.0, surge(1, 0.0)), (0.02, surge(1, 10.0))])
    );
    // Times past the period act on its last substep; a command at 0 s is lockstep's.
    assert_eq!(
        after(vec![(0.5, surge(1, 10.0))]),
        after(vec![(0.04, surge(1, 10.0))])
    );
    let mut lockstep = world();
    let _ = lockstep.sense();
    lockstep
        .actuate(vec![Some(surge(0, 0.0)), Some(surge(0, 0.0))])
        .unwrap();
    let _ = lockstep.sense();
    lockstep
        .actuate(vec![Some(surge(1, 10.0)), Some(surge(1, 10.0))])
        .unwrap();
    let _ = lockstep.sense();
    lockstep.actuate(vec![None, None]).unwrap();
    let row = lockstep.lanes().next().unwrap().trace.last().unwrap().truth;
    assert_eq!((row.eta, row.nu), after(vec![(0.0, surge(1, 10.0))]));
}

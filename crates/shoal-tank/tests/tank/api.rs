//! Boundary checks and the small parts of the API.

use nalgebra::Vector6;
use shoal_dynamics::{State, Vehicle, VehicleParams};
use shoal_tank::{Actuator, ChannelConfig, SensorConfig, Tank, TankConfig, TankError, VehicleSpec};

fn lirmia() -> Vehicle {
    Vehicle::builtin("lirmia3").unwrap()
}

fn tank() -> Tank {
    Tank::new(TankConfig::new([10.0, 6.0], 3.0).without_watchdog()).unwrap()
}

fn at(x: f64, y: f64, z: f64) -> Vector6<f64> {
    Vector6::new(x, y, z, 0.0, 0.0, 0.0)
}

#[test]
fn starts_outside_the_tank_or_overlapping_are_refused() {
    let mut t = tank();
    let err = |t: &mut Tank, spec| t.add_vehicle(spec).unwrap_err();
    // Through a wall (hull 0.6 × 0.7 m, wall at x = 5 m).
    let e = err(&mut t, VehicleSpec::new("a", lirmia(), at(4.8, 0.0, 1.0)));
    assert!(matches!(e, TankError::OutsideTank { .. }), "{e}");
    // Yawed 90°, its 0.7 m width lies along x: 4.6 + 0.35 fits, 4.7 + 0.35 does not.
    let mut eta = at(4.6, 0.0, 1.0);
    eta[5] = std::f64::consts::FRAC_PI_2;
    t.add_vehicle(VehicleSpec::new("ok", lirmia(), eta))
        .unwrap();
    eta[0] = 4.7;
    assert!(matches!(
        err(&mut t, VehicleSpec::new("b", lirmia(), eta)),
        TankError::OutsideTank { .. }
    ));
    // Into the floor, above the surface.
    let e = err(&mut t, VehicleSpec::new("c", lirmia(), at(0.0, 0.0, 2.9)));
    assert!(e.to_string().contains("floor"), "{e}");
    let e = err(&mut t, VehicleSpec::new("d", lirmia(), at(0.0, 0.0, -0.1)));
    assert!(e.to_string().contains("surface"), "{e}");
    // Overlapping "ok", and just clear of it.
    let e = err(&mut t, VehicleSpec::new("e", lirmia(), at(4.0, 0.0, 1.2)));
    assert!(
        matches!(&e, TankError::Overlap { other, .. } if other == "ok"),
        "{e}"
    );
    t.add_vehicle(VehicleSpec::new("f", lirmia(), at(3.9, 0.0, 1.0)))
        .unwrap();
}

#[test]
fn bad_ids_and_specs_are_refused() {
    let mut t = tank();
    t.add_vehicle(VehicleSpec::new("a", lirmia(), at(0.0, 0.0, 1.0)))
        .unwrap();
    for id in ["a", "", "wall", "floor", "a b", "ü"] {
        let e = t
            .add_vehicle(VehicleSpec::new(id, lirmia(), at(2.0, 0.0, 1.0)))
            .unwrap_err();
        assert!(matches!(e, TankError::Vehicle { .. }), "{id}: {e}");
    }
    let mut nan = VehicleSpec::new("n", lirmia(), at(2.0, 0.0, 1.0));
    nan.initial = State {
        nu: Vector6::repeat(f64::NAN),
        ..nan.initial
    };
    assert!(
        t.add_vehicle(nan)
            .unwrap_err()
            .to_string()
            .contains("finite")
    );
    let mut p = VehicleParams::builtin("lirmia3").unwrap();
    p.thrusters.clear();
    let e = t
        .add_vehicle(VehicleSpec::new("bare", Vehicle::new(p), at(2.0, 0.0, 1.0)))
        .unwrap_err();
    assert!(e.to_string().contains("IdealWrench"), "{e}");
    let mut s = VehicleSpec::new("s", lirmia(), at(2.0, 0.0, 1.0));
    s.sensors.depth = ChannelConfig {
        noise_std: -1.0,
        ..s.sensors.depth
    };
    let e = t.add_vehicle(s).unwrap_err();
    assert!(e.to_string().contains("sensors.depth.noise_std"), "{e}");
    assert_eq!(t.vehicle_count(), 1);
}

#[test]
fn commands_are_checked() {
    let mut t = tank();
    let a = t
        .add_vehicle(VehicleSpec::new("a", lirmia(), at(0.0, 0.0, 1.0)))
        .unwrap();
    let w = t
        .add_vehicle(VehicleSpec {
            actuator: Actuator::IdealWrench,
            ..VehicleSpec::new("w", lirmia(), at(2.0, 0.0, 1.0))
        })
        .unwrap();
    assert!(
        t.set_thrust(a, &[1.0, 2.0])
            .unwrap_err()
            .to_string()
            .contains("2 thrust")
    );
    assert!(t.set_thrust(a, &[1.0, f64::NAN, 0.0, 0.0]).is_err());
    assert!(
        t.set_wrench(a, Vector6::zeros())
            .unwrap_err()
            .to_string()
            .contains("set_thrust")
    );
    assert!(
        t.set_thrust(w, &[0.0; 4])
            .unwrap_err()
            .to_string()
            .contains("set_wrench")
    );
    assert!(t.set_wrench(w, Vector6::repeat(f64::INFINITY)).is_err());
    // Saturation: 100 N asked, 25 N given (after the lag has settled).
    t.set_thrust(a, &[0.0, 0.0, 100.0, -100.0]).unwrap();
    t.step(2.0).unwrap();
    let f = t.applied_thrust(a);
    assert!(
        (f[2] - 25.0).abs() < 1e-6 && (f[3] + 20.0).abs() < 1e-6,
        "{f:?}"
    );
    assert!(t.applied_thrust(w).is_empty());
}

#[test]
fn time_is_counted_in_substeps() {
    let mut t = tank();
    assert_eq!(t.step(0.18).unwrap(), 18);
    assert_eq!(t.ticks(), 18);
    assert!((t.time_s() - 0.18).abs() < 1e-15);
    assert_eq!(t.step(0.0).unwrap(), 0);
    for dt in [0.005, -0.01, f64::NAN, f64::INFINITY] {
        assert!(matches!(t.step(dt), Err(TankError::Step { .. })), "{dt}");
    }
    assert_eq!(t.ticks(), 18);
    assert!(
        Tank::new(TankConfig {
            substep_s: 0.0,
            ..TankConfig::default().without_watchdog()
        })
        .is_err()
    );
}

#[test]
fn lookups() {
    let mut t = tank();
    let a = t
        .add_vehicle(VehicleSpec::new("a", lirmia(), at(0.0, 0.0, 1.0)))
        .unwrap();
    let b = t
        .add_vehicle(VehicleSpec::new("b", lirmia(), at(2.0, 0.0, 1.0)))
        .unwrap();
    assert_eq!(t.index_of("b"), Some(b));
    assert_eq!(t.index_of("z"), None);
    assert_eq!(t.vehicle_id(a), "a");
    assert_eq!(t.indices().collect::<Vec<_>>(), vec![a, b]);
    assert_eq!((a.get(), b.get()), (0, 1));
}

#[test]
fn sensors_see_a_noisy_version_of_the_truth() {
    let mut t = tank();
    let a = t
        .add_vehicle(VehicleSpec {
            seed: 3,
            ..VehicleSpec::new("a", lirmia(), at(0.0, 0.0, 1.5))
        })
        .unwrap();
    // Polled every 180 ms: every default channel is due at every poll.
    let mut depth_err = Vec::new();
    for k in 0..200 {
        let s = t.sense(a, k, t.time_s()).expect("due");
        let truth = t.true_state(a);
        assert!((s.yaw_rad.unwrap() - truth.eta[5]).abs() < 0.05);
        assert!(
            s.position_ned_m.is_none() && s.velocity_body_m_s.is_none(),
            "off by default"
        );
        assert_eq!((s.tick, s.t_s), (k, t.time_s()));
        depth_err.push(s.depth_m.unwrap() - truth.eta[2]);
        t.step(0.18).unwrap();
    }
    let sd = (depth_err.iter().map(|e| e * e).sum::<f64>() / depth_err.len() as f64).sqrt();
    assert!(sd > 0.005 && sd < 0.02, "depth noise σ ≈ 1 cm, got {sd}");
    // Polled twice on the same tick: nothing new the second time.
    assert!(t.sense(a, 200, 36.0).is_some());
    assert!(t.sense(a, 200, 36.0).is_none());
    // Ideal sensors read the truth exactly.
    let b = t
        .add_vehicle(VehicleSpec {
            sensors: SensorConfig::ideal(),
            ..VehicleSpec::new("b", lirmia(), at(2.0, 0.0, 1.0))
        })
        .unwrap();
    let s = t.sense(b, 200, 36.0).unwrap();
    assert_eq!(s.depth_m, Some(t.true_state(b).eta[2]));
}

#[test]
fn the_command_watchdog_zeroes_thrust_once_commands_stop_and_a_new_command_resumes() {
    let mut t = Tank::new(TankConfig::new([10.0, 6.0], 3.0)).unwrap();
    assert_eq!(t.config().command_timeout_s, 1.0, "on by default");
    let a = t
        .add_vehicle(VehicleSpec::new("a", lirmia(), at(0.0, 0.0, 1.5)))
        .unwrap();
    let cmd = [0.0, 0.0, 10.0, 10.0];
    t.set_thrust(a, &cmd).unwrap();
    t.step(1.0).unwrap();
    assert_eq!(t.watchdog_since_s(a), None, "a command 1 s old still holds");
    assert!(t.applied_thrust(a)[2] > 5.0);
    // The next substep starts at 1.01 s, when the command is older than 1 s.
    t.step(0.02).unwrap();
    let since = t
        .watchdog_since_s(a)
        .expect("tripped after 1 s without a command");
    assert!((since - 1.01).abs() < 1e-9, "{since}");
    // The thrusters spin down with their motor lag.
    t.step(2.0).unwrap();
    assert!(
        t.applied_thrust(a).iter().all(|f| f.abs() < 1e-3),
        "{:?}",
        t.applied_thrust(a)
    );
    t.set_thrust(a, &cmd).unwrap();
    assert_eq!(t.watchdog_since_s(a), None);
    t.step(0.5).unwrap();
    assert!(
        t.applied_thrust(a)[2] > 5.0,
        "a fresh command is obeyed again"
    );
    // Off: a held command holds.
    let mut off = Tank::new(TankConfig::new([10.0, 6.0], 3.0).without_watchdog()).unwrap();
    let b = off
        .add_vehicle(VehicleSpec::new("b", lirmia(), at(0.0, 0.0, 1.5)))
        .unwrap();
    off.set_thrust(b, &cmd).unwrap();
    off.step(5.0).unwrap();
    assert_eq!(off.watchdog_since_s(b), None);
    assert!(off.applied_thrust(b)[2] > 5.0);
}

//! Validation: in free motion (no contacts) a vehicle in the tank follows the RK4 reference
//! integrator `shoal_dynamics::rk4_step` for the same inputs.
//!
//! Each case runs 60 s with thrust commands changing every 180 ms (the paper's control period)
//! through the thrusters' motor lag, and a water current. The reference integrates the same
//! lagged thrust (`ThrusterSet::lag`, `ThrusterSet::wrench`) with `rk4_step` at the tank's 10 ms
//! substep.
//!
//! Measured on x86-64, max over the run of the largest component error (m, rad, m/s, rad/s):
//!
//! | coupling | vehicle | current | run | η error | ν error |
//! |---|---|---|---|---|---|
//! | `Rk4` (default), rapier skipped or stepped | lirmia3 | constant | 60 s | 0 (bit-identical) | 0 |
//! | `Rk4`, rapier skipped or stepped | bluerov2-heavy | constant | 60 s | 0 (bit-identical) | 0 |
//! | `Rk4` | bluerov2-heavy | sinusoidal | 60 s | 0 (bit-identical) | 0 |
//! | `RapierForces`, h = 10 ms | lirmia3 | constant | 60 s | 5.7e-3 | 3.5e-3 |
//! | `RapierForces`, h = 10 ms | bluerov2-heavy | constant | 60 s | 1.4e-1 | 5.3e-2 |
//! | `RapierForces`, h = 10 / 5 ms | bluerov2-heavy | constant | 20 s | 3.3e-2 / 1.7e-2 | 7.1e-3 / 3.5e-3 |
//!
//! Asserted bounds: `Rk4` 1e-9 (it lands on `rk4_step`'s result exactly: same lagged thrust, same
//! environment, and a body no contact touched keeps the RK4 state). `RapierForces` 0.3 in η and
//! 0.1 in ν over 60 s, and an error ratio of 2 ± 0.3 between h = 10 ms and 5 ms: rapier's
//! semi-implicit Euler with the Fossen acceleration held over the substep is a consistent
//! first-order scheme, and on the BlueROV2 (light, weak righting moment, here rolling at
//! 0.5 rad/s) 60 s of it drift by 0.14 rad. That is why `Rk4` is the default.

use nalgebra::{DVector, Vector6};
use shoal_dynamics::{Environment, State, ThrusterSet, Vehicle, rk4_step};
use shoal_tank::{
    Coupling, Disturbance, Effect, SensorConfig, Tank, TankConfig, VehicleSpec,
    disturbance::environment_at,
};

const T_END_S: f64 = 60.0;
const CONTROL_PERIOD_S: f64 = 0.18; // the paper's

type Commands = fn(&str, f64) -> Vec<f64>;

fn commands(id: &str, t: f64) -> Vec<f64> {
    let s = |w: f64, p: f64| (w * t + p).sin();
    match id {
        // heave-front, heave-rear (down is +), yaw-starboard, yaw-port.
        "lirmia3" => vec![
            1.0 + 0.3 * s(0.7, 0.0),
            1.2 + 0.3 * s(0.5, 1.0),
            8.0 + 4.0 * s(0.42, 0.0),
            6.0,
        ],
        // Four horizontal, four vertical thrusters, every DOF excited.
        _ => vec![
            6.0 + 3.0 * s(0.3, 0.0),
            5.0 + 2.0 * s(0.45, 0.5),
            4.0,
            5.0 + 2.0 * s(0.6, 1.5),
            -1.0 + 0.4 * s(0.8, 0.0),
            -1.0 + 0.3 * s(0.9, 2.0),
            -1.2,
            -0.8 + 0.3 * s(0.35, 1.0),
        ],
    }
}

struct Errors {
    eta: f64,
    nu: f64,
}

fn run(
    id: &str,
    config: TankConfig,
    t_end_s: f64,
    disturbances: Vec<Disturbance>,
    cmds: Commands,
) -> Errors {
    let coupling = config.coupling;
    let vehicle = Vehicle::builtin(id).unwrap();
    let initial = State {
        eta: Vector6::new(0.0, 0.0, 20.0, 0.02, -0.03, 0.5),
        nu: Vector6::new(0.1, 0.0, 0.0, 0.0, 0.0, 0.05),
    };
    let mut tank = Tank::new(config).unwrap();
    let idx = tank
        .add_vehicle(VehicleSpec {
            initial,
            sensors: SensorConfig::default(),
            disturbances: disturbances.clone(),
            ..VehicleSpec::new(id, vehicle.clone(), initial.eta)
        })
        .unwrap();

    let set = ThrusterSet::from_params(&vehicle.params.thrusters);
    let mut actual = DVector::zeros(set.len());
    let mut cmd = DVector::zeros(set.len());
    let mut reference = initial;
    let h = tank.config().substep_s;
    let n = (t_end_s / h).round() as u64;
    let control_ticks = (CONTROL_PERIOD_S / h).round() as u64;
    let mut dead = vec![false; set.len()];
    let mut worst = Errors { eta: 0.0, nu: 0.0 };
    for k in 0..n {
        let t = k as f64 * h;
        if k % control_ticks == 0 {
            let c = cmds(id, t);
            tank.set_thrust(idx, &c).unwrap();
            cmd = DVector::from_vec(c);
        }
        set.lag(&mut actual, &cmd, h);
        let tau = set.wrench(&actual);
        let env: Environment = environment_at(&disturbances, t, &mut dead);
        reference = rk4_step(&vehicle, &reference, &tau, &env, h).unwrap();
        tank.step_substeps(1).unwrap();
        let s = tank.true_state(idx);
        worst.eta = worst.eta.max((s.eta - reference.eta).amax());
        worst.nu = worst.nu.max((s.nu - reference.nu).amax());
    }
    assert!(
        tank.drain_collisions().is_empty(),
        "free motion must touch nothing"
    );
    if coupling == Coupling::Rk4 && config.skip_idle_physics {
        assert_eq!(
            tank.stats().physics_steps,
            0,
            "nothing near: rapier skipped"
        );
    }
    // The run must have gone somewhere: translated, turned and stayed deep.
    let s = tank.true_state(idx);
    assert!((s.eta.xy() - initial.eta.xy()).norm() > 1.0, "{s:?}");
    assert!(s.eta[2] > 5.0, "{s:?}");
    eprintln!(
        "{id} {coupling:?} h = {h} s skip = {}, {}: max |Δη| = {:.2e}, max |Δν| = {:.2e}",
        config.skip_idle_physics,
        if disturbances.is_empty() {
            "no current"
        } else {
            "current"
        },
        worst.eta,
        worst.nu
    );
    worst
}

fn current() -> Vec<Disturbance> {
    vec![Disturbance::new(
        0.0,
        f64::INFINITY,
        Effect::Current {
            velocity_ned_m_s: [0.1, -0.05, 0.02],
        },
    )]
}

fn tank(coupling: Coupling, substep_s: f64, skip_idle_physics: bool) -> TankConfig {
    TankConfig {
        coupling,
        substep_s,
        skip_idle_physics,
        ..TankConfig::new([200.0, 200.0], 40.0).without_watchdog()
    }
}

#[test]
fn rk4_coupling_matches_the_reference_for_both_vehicles() {
    for id in ["lirmia3", "bluerov2-heavy"] {
        // With rapier skipped on idle substeps (the default) and with rapier stepping the body
        // every substep: the same.
        for skip in [true, false] {
            let e = run(
                id,
                tank(Coupling::Rk4, 0.01, skip),
                T_END_S,
                current(),
                commands,
            );
            assert!(e.eta < 1e-9 && e.nu < 1e-9, "{id}: {} {}", e.eta, e.nu);
        }
    }
}

#[test]
fn rk4_coupling_matches_under_a_slowly_varying_current() {
    let d = vec![Disturbance::new(
        0.0,
        f64::INFINITY,
        Effect::SinusoidalCurrent {
            mean_ned_m_s: [0.05, 0.0, 0.0],
            amplitude_ned_m_s: [0.1, 0.1, 0.0],
            period_s: 25.0,
            phase_rad: 0.3,
        },
    )];
    let e = run(
        "bluerov2-heavy",
        tank(Coupling::Rk4, 0.01, true),
        T_END_S,
        d,
        commands,
    );
    assert!(e.eta < 1e-9 && e.nu < 1e-9, "{} {}", e.eta, e.nu);
}

#[test]
fn rapier_force_coupling_is_close_and_first_order() {
    for id in ["lirmia3", "bluerov2-heavy"] {
        let e = run(
            id,
            tank(Coupling::RapierForces, 0.01, true),
            T_END_S,
            current(),
            commands,
        );
        assert!(e.eta < 0.3 && e.nu < 0.1, "{id}: {} {}", e.eta, e.nu);
        // Halving the substep halves the error: a consistent first-order scheme, not a bug.
        let coarse = run(
            id,
            tank(Coupling::RapierForces, 0.01, true),
            20.0,
            current(),
            commands,
        );
        let fine = run(
            id,
            tank(Coupling::RapierForces, 0.005, true),
            20.0,
            current(),
            commands,
        );
        let ratio = coarse.eta / fine.eta;
        assert!((1.7..2.3).contains(&ratio), "{id}: error ratio {ratio}");
    }
}

#[test]
fn skipping_idle_physics_changes_nothing_in_free_motion() {
    let run = |skip: bool| {
        let mut tank = Tank::new(TankConfig {
            skip_idle_physics: skip,
            ..TankConfig::new([100.0, 100.0], 30.0).without_watchdog()
        })
        .unwrap();
        let v = Vehicle::builtin("bluerov2-heavy").unwrap();
        let a = tank
            .add_vehicle(VehicleSpec::new(
                "a",
                v.clone(),
                Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0),
            ))
            .unwrap();
        let b = tank
            .add_vehicle(VehicleSpec::new(
                "b",
                v,
                Vector6::new(5.0, 5.0, 12.0, 0.0, 0.0, 1.0),
            ))
            .unwrap();
        for k in 0..200 {
            let t = k as f64 * 0.1;
            tank.set_thrust(a, &commands("bluerov2-heavy", t)).unwrap();
            tank.set_thrust(b, &commands("bluerov2-heavy", t + 3.0))
                .unwrap();
            tank.step(0.1).unwrap();
        }
        (tank.true_state(a), tank.true_state(b), tank.stats())
    };
    let (a1, b1, s1) = run(true);
    let (a2, b2, s2) = run(false);
    assert_eq!(s1.physics_steps, 0);
    assert_eq!(s2.skipped_steps, 0);
    assert_eq!(
        a1, a2,
        "bit-identical with or without rapier in free motion"
    );
    assert_eq!(b1, b2);
}

//! Each disturbance acting on a vehicle in the tank.

use nalgebra::{Vector3, Vector6};
use shoal_dynamics::{Vehicle, VehicleParams, kinematics::rotation};
use shoal_tank::{Actuator, Disturbance, Dof, Effect, Tank, TankConfig, VehicleIndex, VehicleSpec};

/// Neutral, with r_b = r_g: no restoring forces at all.
fn inert(id: &str) -> Vehicle {
    let mut p = VehicleParams::builtin(id).unwrap();
    p.rigid_body.volume_m3 = p.rigid_body.mass_kg / p.rigid_body.water_density_kg_m3;
    p.rigid_body.r_b_m = p.rigid_body.r_g_m;
    Vehicle::new(p)
}

fn tank_with(id: &str, actuator: Actuator, disturbances: Vec<Disturbance>) -> (Tank, VehicleIndex) {
    let mut tank = Tank::new(TankConfig::new([100.0, 100.0], 20.0).without_watchdog()).unwrap();
    let i = tank
        .add_vehicle(VehicleSpec {
            actuator,
            disturbances,
            ..VehicleSpec::new(id, inert(id), Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0))
        })
        .unwrap();
    (tank, i)
}

#[test]
fn a_wrench_pulse_pushes_only_inside_its_window() {
    // The paper's τ_pert = (0, 0, 0, 20, 20, 20) over [1, 2) s, plus a 10 N surge push.
    let pulse = Disturbance::new(
        1.0,
        2.0,
        Effect::Wrench {
            wrench_body: [10.0, 0.0, 0.0, 20.0, 20.0, 20.0],
        },
    );
    let (mut tank, i) = tank_with("bluerov2-heavy", Actuator::IdealWrench, vec![pulse]);
    tank.step(1.0).unwrap();
    assert_eq!(
        tank.true_state(i).nu,
        Vector6::zeros(),
        "nothing before 1 s"
    );
    tank.step(0.01).unwrap();
    // First substep of the pulse: ν̇ ≈ M⁻¹ w.
    let v = tank.vehicle(i).clone();
    let expect = v.m_inv * Vector6::new(10.0, 0.0, 0.0, 20.0, 20.0, 20.0) * 0.01;
    let nu = tank.true_state(i).nu;
    assert!(
        (nu - expect).amax() < 0.05 * expect.amax(),
        "{nu:?} vs {expect:?}"
    );
    assert_eq!(tank.environment(i).disturbance_body[5], 20.0);
    tank.step(0.99).unwrap();
    let at_end = tank.true_state(i).nu;
    assert!(at_end[0] > 0.05 && at_end[5] > 0.5, "{at_end:?}");
    tank.step(0.01).unwrap();
    assert_eq!(
        tank.environment(i).disturbance_body,
        Vector6::zeros(),
        "over at 2 s"
    );
    tank.step(5.0).unwrap();
    assert!(
        tank.true_state(i).nu[0] < at_end[0],
        "damped once the push is gone"
    );
}

#[test]
fn a_damping_plate_slows_the_yaw_rate() {
    // BlueROV2 yaw damping is purely quadratic (1.5 N·m/(rad/s)²): under a constant torque N the
    // yaw rate settles at √(N / (1.5 s)), so the +125 % plate (s = 2.25) gives 1/1.5 of it.
    let terminal_rate = |scale: Option<f64>| {
        let d = scale
            .map(|s| {
                vec![Disturbance::new(
                    0.0,
                    f64::INFINITY,
                    Effect::DampingScale {
                        dof: Dof::Yaw,
                        scale: s,
                    },
                )]
            })
            .unwrap_or_default();
        let (mut tank, i) = tank_with("bluerov2-heavy", Actuator::IdealWrench, d);
        tank.set_wrench(i, Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0))
            .unwrap();
        tank.step(30.0).unwrap();
        tank.true_state(i).nu[5]
    };
    let (free, plate) = (terminal_rate(None), terminal_rate(Some(2.25)));
    assert!((free - (1.0f64 / 1.5).sqrt()).abs() < 1e-3, "{free}");
    assert!((plate / free - 1.0 / 1.5).abs() < 1e-3, "{plate} / {free}");
}

#[test]
fn extra_buoyancy_lifts() {
    // +7.9 N on a neutral LIRMIA III: it rises at the heave terminal speed of that force.
    let floats = Disturbance::new(
        0.0,
        f64::INFINITY,
        Effect::ExtraBuoyancy { buoyancy_n: 7.9 },
    );
    let (mut tank, i) = tank_with("lirmia3", Actuator::Thrusters, vec![floats]);
    tank.step(20.0).unwrap();
    let v = tank.vehicle(i);
    let (a, b) = (v.quadratic_damping[2], v.linear_damping[2]);
    let w_terminal = (-b + (b * b + 4.0 * a * 7.9).sqrt()) / (2.0 * a);
    let w = tank.true_state(i).nu[2];
    assert!(
        (w + w_terminal).abs() < 1e-3 * w_terminal.max(1.0),
        "w = {w}, −{w_terminal} expected"
    );
    assert_eq!(tank.environment(i).extra_buoyancy_n, 7.9);
}

#[test]
fn a_constant_current_carries_the_vehicle() {
    let c = Disturbance::new(
        0.0,
        f64::INFINITY,
        Effect::Current {
            velocity_ned_m_s: [0.2, -0.1, 0.0],
        },
    );
    let (mut tank, i) = tank_with("bluerov2-heavy", Actuator::Thrusters, vec![c]);
    tank.step(60.0).unwrap();
    let s = tank.true_state(i);
    let v_ned = rotation(s.eta[3], s.eta[4], s.eta[5]) * Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
    // Sway has only quadratic damping on the BlueROV2, so the last few mm/s take long.
    assert!(
        (v_ned - Vector3::new(0.2, -0.1, 0.0)).amax() < 6e-3,
        "{v_ned:?}"
    );
    assert!(s.eta[0] > 10.0 && s.eta[1] < -4.0, "{:?}", s.eta);
}

#[test]
fn a_sinusoidal_current_varies_in_time() {
    let c = Disturbance::new(
        0.0,
        f64::INFINITY,
        Effect::SinusoidalCurrent {
            mean_ned_m_s: [0.1, 0.0, 0.0],
            amplitude_ned_m_s: [0.0, 0.15, 0.0],
            period_s: 40.0,
            phase_rad: 0.0,
        },
    );
    let (mut tank, i) = tank_with("bluerov2-heavy", Actuator::Thrusters, vec![c]);
    let mut ys = Vec::new();
    for _ in 0..8 {
        tank.step(10.0).unwrap();
        ys.push(tank.true_state(i).eta[1]);
        // The environment of the last substep (at t − h).
        let t = tank.time_s() - 0.01;
        let cur = tank.environment(i).current_ned_m_s;
        let expect = 0.15 * (std::f64::consts::TAU * t / 40.0).sin();
        assert!(
            (cur.y - expect).abs() < 1e-9 && (cur.x - 0.1).abs() < 1e-12,
            "{cur:?}"
        );
    }
    // It drifts east for the first half period and back west for the second.
    assert!(ys[1] > 1.0, "{ys:?}");
    assert!(ys[3] < ys[1], "{ys:?}");
    assert!(tank.true_state(i).eta[0] > 6.0, "and north with the mean");
}

#[test]
fn a_dead_thruster_gives_no_thrust_in_its_window() {
    // LIRMIA III: thruster 2 is the starboard yaw thruster.
    let dead = Disturbance::new(1.0, 3.0, Effect::DeadThruster { index: 2 });
    let (mut tank, i) = tank_with("lirmia3", Actuator::Thrusters, vec![dead]);
    tank.set_thrust(i, &[0.0, 0.0, 10.0, 10.0]).unwrap();
    tank.step(1.0).unwrap();
    let before = tank.applied_thrust(i).to_vec();
    assert!(
        before[2] > 9.9 && tank.applied_wrench(i)[5].abs() < 1e-9,
        "{before:?}"
    );
    tank.step(0.01).unwrap();
    assert_eq!(tank.applied_thrust(i)[2], 0.0);
    assert!(tank.applied_thrust(i)[3] > 9.9);
    // Port thruster alone (at y = −0.25 m, pushing forward): N = −y·X = +2.5 N·m, a turn to
    // starboard.
    assert!(
        (tank.applied_wrench(i)[5] - 2.5).abs() < 0.05,
        "{:?}",
        tank.applied_wrench(i)
    );
    tank.step(1.99).unwrap();
    assert_eq!(tank.applied_thrust(i)[2], 0.0);
    assert!(tank.true_state(i).nu[5] > 0.05, "turning to starboard");
    tank.step(0.01).unwrap();
    // Back from the dead at 3 s: it spins up through its motor lag.
    let f = tank.applied_thrust(i)[2];
    assert!(f > 0.0 && f < 2.0, "{f}");
}

#[test]
fn disturbances_can_be_added_later_and_are_checked() {
    let (mut tank, i) = tank_with("lirmia3", Actuator::Thrusters, vec![]);
    tank.add_disturbance(
        i,
        Disturbance::new(0.0, 1.0, Effect::DeadThruster { index: 3 }),
    )
    .unwrap();
    let e = tank
        .add_disturbance(
            i,
            Disturbance::new(0.0, 1.0, Effect::DeadThruster { index: 4 }),
        )
        .unwrap_err();
    assert!(e.to_string().contains("index"), "{e}");
    let (mut tank, i) = tank_with("lirmia3", Actuator::IdealWrench, vec![]);
    let e = tank
        .add_disturbance(
            i,
            Disturbance::new(0.0, 1.0, Effect::DeadThruster { index: 0 }),
        )
        .unwrap_err();
    assert!(e.to_string().contains("0 thruster"), "{e}");
}

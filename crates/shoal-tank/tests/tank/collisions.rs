//! Contacts: vehicles bounce off each other, the walls and the floor, and every contact start
//! is reported once with its impulse.

use nalgebra::{Vector3, Vector6};
use shoal_dynamics::{State, Vehicle, VehicleParams, kinematics::rotation};
use shoal_tank::{Actuator, Coupling, Tank, TankConfig, VehicleIndex, VehicleSpec};

/// LIRMIA III's two yaw thrusters forward: 40 N of pure surge (they sit at z = 0, so no pitch
/// moment; a BlueROV2's horizontal thrusters, 8.5 cm above its CG with 1 cm of BG, pitch it over).
const FORWARD: [f64; 4] = [0.0, 0.0, 20.0, 20.0];
const LENGTH_M: f64 = 0.60;
const WIDTH_M: f64 = 0.70;

fn lirmia() -> Vehicle {
    Vehicle::builtin("lirmia3").unwrap()
}

fn neutral(id: &str) -> Vehicle {
    let mut p = VehicleParams::builtin(id).unwrap();
    p.rigid_body.volume_m3 = p.rigid_body.mass_kg / p.rigid_body.water_density_kg_m3;
    Vehicle::new(p)
}

/// NED velocity of the body origin.
fn world_velocity(tank: &Tank, i: VehicleIndex) -> Vector3<f64> {
    let s = tank.true_state(i);
    rotation(s.eta[3], s.eta[4], s.eta[5]) * Vector3::new(s.nu[0], s.nu[1], s.nu[2])
}

/// Neutral vehicles meet face to face at the same depth: a clean central impact.
fn head_on(coupling: Coupling, skip_idle_physics: bool) {
    let mut tank = Tank::new(TankConfig {
        coupling,
        skip_idle_physics,
        ..TankConfig::new([20.0, 10.0], 5.0).without_watchdog()
    })
    .unwrap();
    let a = tank
        .add_vehicle(VehicleSpec::new(
            "a",
            neutral("lirmia3"),
            Vector6::new(-1.0, 0.0, 2.0, 0.0, 0.0, 0.0),
        ))
        .unwrap();
    let b = tank
        .add_vehicle(VehicleSpec::new(
            "b",
            neutral("lirmia3"),
            Vector6::new(1.0, 0.0, 2.0, 0.0, 0.0, std::f64::consts::PI),
        ))
        .unwrap();
    tank.set_thrust(a, &FORWARD).unwrap();
    tank.set_thrust(b, &FORWARD).unwrap();
    let mut approach = 0.0;
    let mut hit = None;
    for _ in 0..1000 {
        approach = (world_velocity(&tank, a) - world_velocity(&tank, b)).x;
        tank.step(0.01).unwrap();
        let events = tank.drain_collisions();
        if !events.is_empty() {
            hit = Some(events);
            break;
        }
    }
    let events = hit.expect("the vehicles must collide");
    assert_eq!(events.len(), 1, "{events:?}");
    let e = &events[0];
    assert_eq!((e.a.as_str(), e.b.as_str()), ("a", "b"));
    assert!(e.t_s > 0.5 && e.t_s < 5.0, "{e:?}");
    // Rigid-body impulse of a restitution-e impact, reduced mass m/2: (1 + e) m/2 v_rel.
    let expect = (1.0 + 0.4) * 35.8 / 2.0 * approach;
    assert!(
        approach > 0.3 && (e.impulse_n_s - expect).abs() < 0.3 * expect,
        "{coupling:?}: impulse {} N·s at approach {approach} m/s (≈ {expect} expected)",
        e.impulse_n_s
    );
    let separating = (world_velocity(&tank, a) - world_velocity(&tank, b)).x;
    assert!(
        separating < -0.2 * approach,
        "{coupling:?}: relative velocity {approach} → {separating} m/s must reverse"
    );
    assert!(world_velocity(&tank, a).x < 0.0 && world_velocity(&tank, b).x > 0.0);
    // The hulls never sink into each other by more than rapier's allowed error.
    let gap = tank.true_state(b).eta[0] - tank.true_state(a).eta[0] - LENGTH_M;
    assert!(gap > -0.01, "penetration {gap} m");
}

#[test]
fn two_vehicles_driven_at_each_other_bounce() {
    head_on(Coupling::Rk4, false);
    head_on(Coupling::Rk4, true);
    head_on(Coupling::RapierForces, true);
}

/// The real (buoyant) LIRMIA III pitches nose-up by ~3° while it rises and drives forward (the
/// Munk moment of its added mass), so two of them facing each other meet top edge to top edge:
/// an off-centre impact that sends much of the impulse into pitch. They still collide once,
/// bounce apart and do not interpenetrate.
#[test]
fn pitched_vehicles_meet_edge_to_edge_and_separate() {
    let mut tank = Tank::new(TankConfig::new([20.0, 10.0], 5.0).without_watchdog()).unwrap();
    let a = tank
        .add_vehicle(VehicleSpec::new(
            "a",
            lirmia(),
            Vector6::new(-1.0, 0.0, 2.0, 0.0, 0.0, 0.0),
        ))
        .unwrap();
    let b = tank
        .add_vehicle(VehicleSpec::new(
            "b",
            lirmia(),
            Vector6::new(1.0, 0.0, 2.0, 0.0, 0.0, std::f64::consts::PI),
        ))
        .unwrap();
    tank.set_thrust(a, &FORWARD).unwrap();
    tank.set_thrust(b, &FORWARD).unwrap();
    let mut first = None;
    let mut separated = false;
    for _ in 0..400 {
        tank.step(0.01).unwrap();
        let events = tank.drain_collisions();
        if first.is_none() && !events.is_empty() {
            assert!(tank.true_state(a).eta[4] < -0.03, "nose up");
            first = Some(events);
            // Thrust off: does the bounce alone part them?
            tank.set_thrust(a, &[0.0; 4]).unwrap();
            tank.set_thrust(b, &[0.0; 4]).unwrap();
        }
        if first.is_some() && (world_velocity(&tank, a) - world_velocity(&tank, b)).x < -0.02 {
            separated = true;
        }
        let gap = tank.true_state(b).eta[0] - tank.true_state(a).eta[0] - LENGTH_M;
        assert!(gap > -0.01, "penetration {gap} m");
    }
    let first = first.expect("they collide");
    assert_eq!(first.len(), 1);
    assert!(first[0].impulse_n_s > 1.0, "{first:?}");
    assert!(separated, "the impact must push them apart");
}

#[test]
fn a_vehicle_bounces_off_the_wall_and_reports_it() {
    let mut tank = Tank::new(TankConfig::new([6.0, 4.0], 3.0).without_watchdog()).unwrap();
    // Heading east, towards the wall at y = +2 m.
    let v = tank
        .add_vehicle(VehicleSpec::new(
            "lirmia",
            neutral("lirmia3"),
            Vector6::new(0.0, 0.5, 1.5, 0.0, 0.0, std::f64::consts::FRAC_PI_2),
        ))
        .unwrap();
    tank.set_thrust(v, &FORWARD).unwrap();
    let mut events = Vec::new();
    let mut vy_before = 0.0;
    for _ in 0..600 {
        vy_before = world_velocity(&tank, v).y;
        tank.step(0.01).unwrap();
        events = tank.drain_collisions();
        if !events.is_empty() {
            break;
        }
    }
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(
        (events[0].a.as_str(), events[0].b.as_str()),
        ("lirmia", "wall")
    );
    assert!(events[0].impulse_n_s > 0.0);
    let vy_after = world_velocity(&tank, v).y;
    assert!(
        vy_before > 0.3 && vy_after < 0.0,
        "{vy_before} → {vy_after}"
    );
    // Pressed on by its thrusters it stays at the wall, not through it.
    tank.step(5.0).unwrap();
    let s = tank.true_state(v);
    let nose = s.eta[1] + LENGTH_M / 2.0;
    assert!(
        nose < 2.0 + 0.01 && nose > 2.0 - 0.05,
        "nose at y = {nose} m: {s:?}"
    );
    let _ = WIDTH_M;
}

#[test]
fn a_heavy_vehicle_lands_on_the_floor_and_rests() {
    let mut p = VehicleParams::builtin("lirmia3").unwrap();
    p.rigid_body.volume_m3 *= 0.97; // ≈ 10 N heavy
    let mut tank = Tank::new(TankConfig::new([6.0, 6.0], 2.0).without_watchdog()).unwrap();
    let v = tank
        .add_vehicle(VehicleSpec::new(
            "sinker",
            Vehicle::new(p),
            Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.3),
        ))
        .unwrap();
    tank.step(30.0).unwrap();
    let events = tank.drain_collisions();
    assert_eq!(
        events.len(),
        1,
        "one landing, then resting contact: {events:?}"
    );
    assert_eq!(events[0].b, "floor");
    let s = tank.true_state(v);
    let bottom = s.eta[2] + 0.15;
    assert!(
        (bottom - 2.0).abs() < 0.01,
        "hull bottom at {bottom} m, floor at 2 m"
    );
    assert!(s.nu.norm() < 1e-3, "at rest: {:?}", s.nu);
}

#[test]
fn ideal_wrench_vehicle_collides_too() {
    let mut tank = Tank::new(TankConfig::new([10.0, 10.0], 5.0).without_watchdog()).unwrap();
    let spec = |id: &str, x: f64| VehicleSpec {
        actuator: Actuator::IdealWrench,
        initial: State::at_rest(Vector6::new(x, 0.0, 2.0, 0.0, 0.0, 0.0)),
        ..VehicleSpec::new(id, neutral("bluerov2-heavy"), Vector6::zeros())
    };
    let a = tank.add_vehicle(spec("a", -0.6)).unwrap();
    let _b = tank.add_vehicle(spec("b", 0.6)).unwrap();
    tank.set_wrench(a, Vector6::new(40.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        .unwrap();
    tank.step(3.0).unwrap();
    let events = tank.drain_collisions();
    assert!(!events.is_empty() && events[0].b == "b", "{events:?}");
    assert!(world_velocity(&tank, _b).x > 0.0, "b was pushed away");
}

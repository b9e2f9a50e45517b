//! Buoyancy and the water surface: a neutral vehicle stays put, a buoyant one floats at the
//! surface with the right draught and never leaves the water.

use nalgebra::Vector6;
use shoal_dynamics::{Vehicle, VehicleParams};
use shoal_tank::{Actuator, Tank, TankConfig, VehicleSpec};

fn neutral(id: &str) -> Vehicle {
    let mut p = VehicleParams::builtin(id).unwrap();
    p.rigid_body.volume_m3 = p.rigid_body.mass_kg / p.rigid_body.water_density_kg_m3;
    Vehicle::new(p)
}

#[test]
fn a_neutrally_buoyant_vehicle_at_rest_stays_put() {
    for id in ["lirmia3", "bluerov2-heavy"] {
        let mut tank = Tank::new(TankConfig::new([10.0, 10.0], 5.0).without_watchdog()).unwrap();
        let eta = Vector6::new(1.0, -2.0, 2.5, 0.0, 0.0, 0.7);
        let v = tank
            .add_vehicle(VehicleSpec::new(id, neutral(id), eta))
            .unwrap();
        tank.step(60.0).unwrap();
        let s = tank.true_state(v);
        assert!((s.eta - eta).amax() < 1e-12, "{id}: {:?}", s.eta - eta);
        assert!(s.nu.amax() < 1e-12, "{id}: {:?}", s.nu);
        assert!(tank.drain_collisions().is_empty());
    }
}

/// LIRMIA III is +3.9 N buoyant (the paper's float experiment): it rises and floats with
/// the fraction W/B of its hull height under water.
#[test]
fn a_buoyant_vehicle_floats_at_the_surface_and_does_not_fly_out() {
    let v = Vehicle::builtin("lirmia3").unwrap();
    let (w, b) = (v.weight_n, v.buoyancy_n);
    let height = v.params.hull.size_m[2];
    let z_float = height * w / b - height / 2.0; // body origin at equilibrium
    let mut tank = Tank::new(TankConfig::new([10.0, 10.0], 5.0).without_watchdog()).unwrap();
    let i = tank
        .add_vehicle(VehicleSpec::new(
            "lirmia",
            v,
            Vector6::new(0.0, 0.0, 2.0, 0.0, 0.0, 0.0),
        ))
        .unwrap();
    let mut highest = f64::INFINITY;
    for _ in 0..1800 {
        tank.step(0.1).unwrap();
        highest = highest.min(tank.true_state(i).eta[2]);
    }
    let s = tank.true_state(i);
    assert!(
        (s.eta[2] - z_float).abs() < 2e-3,
        "z = {}, expected {z_float}",
        s.eta[2]
    );
    assert!(s.nu.amax() < 1e-3, "{:?}", s.nu);
    assert!(
        highest > -height / 2.0,
        "the hull bottom must stay in the water (origin rose to z = {highest})"
    );
    let f = tank.environment(i).buoyancy_fraction;
    assert!((f - w / b).abs() < 1e-2, "fraction {f} vs W/B {}", w / b);
    assert!(
        tank.drain_collisions().is_empty(),
        "no lid: floating touches nothing"
    );
}

/// The floats of the paper (+7.9 N): it floats higher.
#[test]
fn extra_buoyancy_floats_higher() {
    let float_z = |extra: f64| {
        let mut tank = Tank::new(TankConfig::new([10.0, 10.0], 5.0).without_watchdog()).unwrap();
        let i = tank
            .add_vehicle(VehicleSpec {
                disturbances: vec![shoal_tank::Disturbance::new(
                    0.0,
                    f64::INFINITY,
                    shoal_tank::Effect::ExtraBuoyancy { buoyancy_n: extra },
                )],
                ..VehicleSpec::new(
                    "lirmia",
                    Vehicle::builtin("lirmia3").unwrap(),
                    Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
                )
            })
            .unwrap();
        tank.step(120.0).unwrap();
        tank.true_state(i).eta[2]
    };
    let (nominal, floats) = (float_z(0.0), float_z(7.9));
    let v = Vehicle::builtin("lirmia3").unwrap();
    let expect = 0.3 * v.weight_n / (v.buoyancy_n + 7.9) - 0.15;
    assert!(
        floats < nominal && (floats - expect).abs() < 2e-3,
        "{nominal} {floats} {expect}"
    );
}

/// A BlueROV2 Heavy whose vertical thrusters push up harder than its weight cannot lift itself
/// out: thrusters above the surface give nothing, and buoyancy falls off as it breaches.
#[test]
fn full_upward_thrust_cannot_lift_a_vehicle_out_of_the_water() {
    let v = Vehicle::builtin("bluerov2-heavy").unwrap();
    let up = -v.params.thrusters[4].max_reverse_n;
    let mut tank = Tank::new(TankConfig::new([10.0, 10.0], 5.0).without_watchdog()).unwrap();
    let i = tank
        .add_vehicle(VehicleSpec::new(
            "rov",
            v,
            Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
        ))
        .unwrap();
    tank.set_thrust(i, &[0.0, 0.0, 0.0, 0.0, up, up, up, up])
        .unwrap();
    let mut highest = f64::INFINITY;
    for _ in 0..600 {
        tank.step(0.05).unwrap();
        highest = highest.min(tank.true_state(i).eta[2]);
    }
    assert!(4.0 * up.abs() > 132.4, "the thrusters could lift it in air");
    // It breaches at ~0.8 m/s and coasts up a few cm, but the hull bottom (0.127 m below the
    // origin) stays in the water; then it is held with its thrusters (at body z = 0) at the
    // waterline.
    assert!(highest > -0.1, "origin rose to z = {highest}");
    let s = tank.true_state(i);
    assert!(
        s.eta[2].abs() < 0.02,
        "held at the surface: z = {}",
        s.eta[2]
    );
}

/// An ideal wrench is scaled by the submerged fraction: a huge one (1000 N up on a 13.5 kg
/// vehicle, 2.2 m/s terminal heave speed) makes it breach and coast up ballistically, but it
/// falls back and rests where the scaled wrench and buoyancy balance its weight.
#[test]
fn a_huge_ideal_wrench_breaches_then_settles_at_the_surface() {
    let mut tank = Tank::new(TankConfig::new([10.0, 10.0], 5.0).without_watchdog()).unwrap();
    let i = tank
        .add_vehicle(VehicleSpec {
            actuator: Actuator::IdealWrench,
            ..VehicleSpec::new(
                "rov",
                Vehicle::builtin("bluerov2-heavy").unwrap(),
                Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
            )
        })
        .unwrap();
    tank.set_wrench(i, Vector6::new(0.0, 0.0, -1000.0, 0.0, 0.0, 0.0))
        .unwrap();
    let mut highest = f64::INFINITY;
    for _ in 0..1000 {
        tank.step(0.01).unwrap();
        highest = highest.min(tank.true_state(i).eta[2]);
    }
    let v = tank.vehicle(i);
    let f = v.weight_n / (v.buoyancy_n + 1000.0);
    let z_eq = 0.254 * f - 0.127;
    let s = tank.true_state(i);
    assert!((s.eta[2] - z_eq).abs() < 5e-3, "z = {} vs {z_eq}", s.eta[2]);
    assert!(highest > z_eq - 0.3, "coasted up to z = {highest}");
}

//! Same seeds, same inputs → bit-identical states, sensor readings and events.

use nalgebra::Vector6;
use shoal_dynamics::Vehicle;
use shoal_tank::{
    ChannelConfig, CollisionEvent, SensorConfig, SensorSample, Tank, TankConfig, VehicleSpec,
};

struct Run {
    states: Vec<[u64; 12]>,
    samples: Vec<Option<SensorSample>>,
    events: Vec<CollisionEvent>,
}

fn bits(s: &shoal_dynamics::State) -> [u64; 12] {
    let mut b = [0u64; 12];
    for (k, x) in s.eta.iter().chain(s.nu.iter()).enumerate() {
        b[k] = x.to_bits();
    }
    b
}

/// Six vehicles in a small tank, driven so that they hit each other and the walls, with noisy,
/// biased, quantized, dropping sensors including the optional ones.
fn run(seed: u64) -> Run {
    let mut tank = Tank::new(TankConfig::new([4.0, 3.0], 2.0).without_watchdog()).unwrap();
    let mut sensors = SensorConfig::default();
    sensors.position.enabled = true;
    sensors.velocity.enabled = true;
    sensors.depth = ChannelConfig {
        bias: 0.02,
        dropout_probability: 0.1,
        ..sensors.depth
    };
    let mut idx = Vec::new();
    for k in 0..6 {
        let id = if k % 2 == 0 {
            "lirmia3"
        } else {
            "bluerov2-heavy"
        };
        let x = -1.2 + 1.2 * (k % 3) as f64;
        let y = if k < 3 { -0.7 } else { 0.7 };
        let spec = VehicleSpec {
            sensors,
            seed: seed + k,
            ..VehicleSpec::new(
                format!("v{k}"),
                Vehicle::builtin(id).unwrap(),
                Vector6::new(x, y, 1.0, 0.0, 0.0, 0.8 * k as f64),
            )
        };
        idx.push(tank.add_vehicle(spec).unwrap());
    }
    let mut out = Run {
        states: Vec::new(),
        samples: Vec::new(),
        events: Vec::new(),
    };
    for step in 0..300u32 {
        for (k, &i) in idx.iter().enumerate() {
            let phase = step as f64 * 0.18 + k as f64;
            // The BlueROV2's horizontal thrusters sit 8.5 cm above its CG with only 1 cm of BG:
            // strong commands pitch it over (into the Euler-angle singularity), so be gentle.
            let n = tank.vehicle(i).params.thrusters.len();
            let amplitude = if n == 4 { 15.0 } else { 3.0 };
            let cmd: Vec<f64> = (0..n)
                .map(|j| amplitude * (phase * (1.0 + 0.3 * j as f64)).sin())
                .collect();
            tank.set_thrust(i, &cmd).unwrap();
            out.samples
                .push(tank.sense(i, u64::from(step), tank.time_s()));
        }
        tank.step(0.18).unwrap();
        for &i in &idx {
            out.states.push(bits(&tank.true_state(i)));
        }
        out.events.extend(tank.drain_collisions());
    }
    out
}

#[test]
fn same_seed_gives_bit_identical_runs() {
    let (a, b) = (run(11), run(11));
    assert!(!a.events.is_empty(), "the scenario must have collisions");
    assert_eq!(a.states, b.states);
    assert_eq!(a.events, b.events);
    // PartialEq on f64 is not bitwise for NaN; none appear, and the values compare exactly.
    assert_eq!(a.samples, b.samples);
    assert!(
        a.samples
            .iter()
            .any(|s| s.is_some_and(|s| s.depth_m.is_none())),
        "dropouts"
    );
    assert!(
        a.samples
            .iter()
            .any(|s| s.is_some_and(|s| s.position_ned_m.is_some()))
    );
}

#[test]
fn another_seed_changes_the_sensors_not_the_physics() {
    let (a, c) = (run(11), run(12));
    assert_eq!(a.states, c.states, "the seed only drives sensor noise");
    assert_eq!(a.events, c.events);
    assert_ne!(a.samples, c.samples);
}

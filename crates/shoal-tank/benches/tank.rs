//! One simulated second of the tank (100 substeps of 10 ms) for 1, 4, 16 and 64 vehicles with
//! their thrusters running. Criterion's time per iteration *is* the wall time per simulated
//! second: the real-time factor is 1 s divided by it.
//!
//! * `tank_free/N`: LIRMIA III and BlueROV2 Heavy alternating on a 3 m grid, turning and
//!   diving on their thrusters, clear of each other and the walls (rapier's pipeline is
//!   skipped on such substeps, see `TankConfig::skip_idle_physics`).
//! * `tank_free_rapier_always/N`: the same with rapier stepped every substep.
//! * `tank_crowded/N`: the vehicles packed 2 cm apart against each other in a tank just big
//!   enough, driven into each other and the walls: rapier's contact solver works every substep.
//!
//! Run: `cargo bench -p shoal-tank --bench tank`.
//!
//! Measured on the 2-core dev machine (load ≈ 1 from other builds), wall time per simulated
//! second and the real-time factor, at commit 1a20693 (docs/performance.md has the before/after
//! table and how it was measured):
//!
//! | vehicles | free | free, rapier every substep | crowded |
//! |---|---|---|---|
//! | 1 | 92 µs (10 800×) | 0.66 ms (1500×) | 2.0 ms (500×) |
//! | 4 | 0.36 ms (2760×) | 1.25 ms (800×) | 2.9 ms (345×) |
//! | 16 | 1.42 ms (705×) | 3.5 ms (285×) | 6.5 ms (155×) |
//! | 64 | 5.7 ms (174×) | 12.2 ms (82×) | 21 ms (47×) |
//!
//! In free motion about two thirds of the time is `shoal_dynamics::rk4_step` (≈ 0.4 µs per
//! vehicle and substep: 4 matrix-free model evaluations). The table is an older measurement;
//! since the tank fills each vehicle's substep plan in place, free motion with 16 vehicles
//! runs at 658–677 µs per simulated second (1480–1520×, load 1.0–1.6, 2026-12-18;
//! docs/performance.md has the current figures).

use std::hint::black_box;

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use nalgebra::Vector6;
use shoal_dynamics::Vehicle;
use shoal_tank::{Tank, TankConfig, VehicleSpec};

fn thrust(n_thrusters: usize, k: usize) -> Vec<f64> {
    if n_thrusters == 4 {
        // LIRMIA III: heave pair down a little, yaw pair unequal → forward while turning.
        vec![2.0, 2.0, 12.0 + k as f64 % 3.0, 8.0]
    } else {
        // BlueROV2 Heavy: gentle forward/turn and a little down.
        vec![4.0, 3.0, 3.0, 4.0, 1.0, 1.0, 1.0, 1.0]
    }
}

fn build(n: usize, spacing_m: f64, skip_idle_physics: bool) -> Tank {
    let side = (n as f64).sqrt().ceil() as usize;
    let extent = side as f64 * spacing_m;
    let margin = if spacing_m < 1.0 { 0.02 } else { 4.0 };
    let mut tank = Tank::new(TankConfig {
        skip_idle_physics,
        ..TankConfig::new([extent + margin, extent + margin], 6.0).without_watchdog()
    })
    .unwrap();
    let vehicles = [
        Vehicle::builtin("lirmia3").unwrap(),
        Vehicle::builtin("bluerov2-heavy").unwrap(),
    ];
    for k in 0..n {
        let (i, j) = (k % side, k / side);
        let x = (i as f64 + 0.5) * spacing_m - extent / 2.0;
        let y = (j as f64 + 0.5) * spacing_m - extent / 2.0;
        let v = vehicles[k % 2].clone();
        let idx = tank
            .add_vehicle(VehicleSpec::new(
                format!("v{k}"),
                v,
                Vector6::new(x, y, 3.0, 0.0, 0.0, 0.0),
            ))
            .unwrap();
        let n_thr = tank.vehicle(idx).params.thrusters.len();
        tank.set_thrust(idx, &thrust(n_thr, k)).unwrap();
    }
    tank
}

fn bench(c: &mut Criterion) {
    for (name, spacing, skip) in [
        ("tank_free", 3.0, true),
        ("tank_free_rapier_always", 3.0, false),
        ("tank_crowded", 0.72, true),
    ] {
        let mut g = c.benchmark_group(name);
        g.sample_size(20);
        for n in [1usize, 4, 16, 64] {
            g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, &n| {
                b.iter_batched(
                    || build(n, spacing, skip),
                    |mut tank| {
                        tank.step(1.0).unwrap();
                        black_box(tank.time_s())
                    },
                    BatchSize::SmallInput,
                )
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

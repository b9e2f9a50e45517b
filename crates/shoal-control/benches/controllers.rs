//! One control step of each law, in the depth/yaw mode (LIRMIA III, Table 2, 180 ms) and in the
//! 6-DOF mode (BlueROV2 Heavy, Table 1, 1 ms).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector6;
use shoal_control::reference::{ReferenceSet, paper_depth_sine, paper_yaw_sine};
use shoal_control::{Autopilot, AutopilotConfig, ControllerKind, Measurement};
use shoal_dynamics::{State, Vehicle};

fn bench(c: &mut Criterion) {
    let lirmia = Vehicle::builtin("lirmia3").unwrap();
    let rov = Vehicle::builtin("bluerov2-heavy").unwrap();
    let depth_yaw = ReferenceSet {
        z: Some(paper_depth_sine()),
        yaw: Some(paper_yaw_sine()),
        ..ReferenceSet::default()
    };
    let spiral = ReferenceSet::paper_spiral();
    let s = State {
        eta: Vector6::new(0.1, -0.2, 1.8, 0.02, -0.03, 1.6),
        nu: Vector6::new(0.1, 0.0, 0.05, 0.01, 0.0, 0.1),
    };
    for kind in [ControllerKind::Gsta, ControllerKind::Bbsc] {
        let name = format!("{kind:?}").to_lowercase();
        let mut ap = Autopilot::new(AutopilotConfig::paper_depth_yaw(kind), &lirmia).unwrap();
        let m = Measurement::lirmia_sensors(&s);
        let targets = depth_yaw.sample(3.0);
        let mut t = 0.0;
        c.bench_function(&format!("{name}_depth_yaw_step"), |b| {
            b.iter(|| {
                t += 0.18;
                black_box(ap.step(t, black_box(&m), black_box(&targets)))
            })
        });
        let mut ap = Autopilot::new(AutopilotConfig::paper_six_dof(kind), &rov).unwrap();
        let m = Measurement::from_state(&s);
        let targets = spiral.sample(3.0);
        let mut t = 0.0;
        c.bench_function(&format!("{name}_six_dof_step"), |b| {
            b.iter(|| {
                t += 0.001;
                black_box(ap.step(t, black_box(&m), black_box(&targets)))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

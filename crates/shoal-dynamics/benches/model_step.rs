use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector6;
use shoal_dynamics::{Environment, State, Vehicle, rk4_step};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for id in ["bluerov2-heavy", "lirmia3"] {
        let v = Vehicle::builtin(id).unwrap();
        let s = State {
            eta: Vector6::new(1.0, 2.0, 3.0, 0.1, -0.1, 0.5),
            nu: Vector6::new(0.3, 0.1, -0.1, 0.05, 0.02, 0.2),
        };
        let tau = Vector6::new(10.0, 0.0, 5.0, 0.0, 0.0, 1.0);
        let env = Environment::default();
        c.bench_function(&format!("rk4_step/{id}"), |b| {
            b.iter(|| rk4_step(&v, black_box(&s), black_box(&tau), &env, 0.01).unwrap())
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

// Scratch profiling workload (not committed).
use nalgebra::Vector6;
use shoal_dynamics::{Environment, State, Vehicle, rk4_step};
use shoal_tank::{Tank, TankConfig, VehicleSpec};
fn main() {
    let mode = std::env::args().nth(1).unwrap_or_default();
    if mode == "rk4" {
        let v = Vehicle::builtin("lirmia3").unwrap();
        let mut s = State::at_rest(Vector6::new(0.0, 0.0, 3.0, 0.0, 0.0, 0.0));
        let tau = Vector6::new(10.0, 0.0, 2.0, 0.0, 0.0, 1.0);
        for _ in 0..1_000_000 {
            s = rk4_step(&v, &s, &tau, &Environment::default(), 0.01).unwrap();
        }
        println!("{:?}", s.eta[0]);
        return;
    }
    let mut total = std::time::Duration::ZERO;
    let mut stats = Vec::new();
    for _rep in 0..200 {
        let n = 16;
        let side = 4;
        let mut tank = Tank::new(TankConfig::new([16.0, 16.0], 6.0)).unwrap();
        let vs = [
            Vehicle::builtin("lirmia3").unwrap(),
            Vehicle::builtin("bluerov2-heavy").unwrap(),
        ];
        for k in 0..n {
            let x = (k % side) as f64 * 3.0 - 4.5;
            let y = (k / side) as f64 * 3.0 - 4.5;
            let i = tank
                .add_vehicle(VehicleSpec::new(
                    format!("v{k}"),
                    vs[k % 2].clone(),
                    Vector6::new(x, y, 3.0, 0.0, 0.0, 0.0),
                ))
                .unwrap();
            let t = if k % 2 == 0 {
                vec![2.0, 2.0, 12.0, 8.0]
            } else {
                vec![4.0, 3.0, 3.0, 4.0, 1.0, 1.0, 1.0, 1.0]
            };
            tank.set_thrust(i, &t).unwrap();
        }
        let t0 = std::time::Instant::now();
        tank.step(1.0).unwrap();
        total += t0.elapsed();
        stats.push(tank.stats());
    }
    println!("{:?} per simulated second; {:?}", total / 200, stats[0]);
}

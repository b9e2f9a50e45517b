//! The BlueROV2 Heavy model against open-loop trajectories computed with Fossen's own
//! PythonVehicleSimulator building blocks (`tests/data/fossen-bluerov2-heavy/`, whose README
//! gives their provenance, conditions and analytic checks).

use std::path::{Path, PathBuf};

use nalgebra::Vector6;
use shoal_dynamics::{Environment, State, Vehicle, rk4_step};

const REFERENCE_DIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/fossen-bluerov2-heavy"
);

/// The path of one reference file, which must exist (it is part of the repository).
fn reference_file(name: &str) -> PathBuf {
    let path = Path::new(REFERENCE_DIR).join(name);
    assert!(
        path.is_file(),
        "reference file {} is missing (it ships with the repository, see the README beside it)",
        path.display()
    );
    path
}

/// Rows (t, η, ν) of one reference file.
fn read_reference(name: &str) -> Vec<(f64, Vector6<f64>, Vector6<f64>)> {
    let path = reference_file(name);
    let mut reader =
        csv::Reader::from_path(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            let v: Vec<f64> = r.iter().map(|x| x.parse().unwrap()).collect();
            (
                v[0],
                Vector6::from_column_slice(&v[1..7]),
                Vector6::from_column_slice(&v[7..13]),
            )
        })
        .collect()
}

/// Worst absolute difference between our RK4 (dt = 1 ms, as the reference) and the file.
fn worst_error(name: &str, tau: Vector6<f64>) -> (f64, State) {
    let v = Vehicle::builtin("bluerov2-heavy").unwrap();
    let rows = read_reference(name);
    let dt = 0.001;
    let mut s = State {
        eta: rows[0].1,
        nu: rows[0].2,
    };
    let env = Environment::default();
    let mut step = 0usize;
    let mut worst = 0.0f64;
    for (t, eta, nu) in &rows {
        let target = (t / dt).round() as usize;
        while step < target {
            s = rk4_step(&v, &s, &tau, &env, dt).unwrap();
            step += 1;
        }
        let e = (s.eta - eta).amax().max((s.nu - nu).amax());
        worst = worst.max(e);
    }
    (worst, s)
}

/// Stated tolerance: the same algorithm in f64 should agree to round-off; 1e-9 in every state
/// component (m, rad, m/s, rad/s) over 30 s leaves room for a different summation order only.
const TOLERANCE: f64 = 1e-9;

#[test]
fn parameters_match_the_reference_file() {
    let path = reference_file("params.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let j: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()));
    let v = Vehicle::builtin("bluerov2-heavy").unwrap();
    let p = &v.params;
    let f = |k: &str| j[k].as_f64().unwrap();
    assert_eq!(p.rigid_body.mass_kg, f("m"));
    assert_eq!(p.rigid_body.volume_m3, f("V"));
    assert!((v.weight_n - f("W")).abs() < 1e-9 && (v.buoyancy_n - f("B")).abs() < 1e-9);
    assert_eq!(p.rigid_body.inertia_kg_m2, [f("Ix"), f("Iy"), f("Iz")]);
    let am = p.added_mass.to_array();
    let ld = p.linear_damping.to_array();
    let qd = p.quadratic_damping.to_array();
    for (i, (a, l, q)) in [
        ("Xudot", "Xu", "Xuu"),
        ("Yvdot", "Yv", "Yvv"),
        ("Zwdot", "Zw", "Zww"),
        ("Kpdot", "Kp", "Kpp"),
        ("Mqdot", "Mq", "Mqq"),
        ("Nrdot", "Nr", "Nrr"),
    ]
    .iter()
    .enumerate()
    {
        assert_eq!((am[i], ld[i], qd[i]), (f(a), f(l), f(q)), "DOF {i}");
    }
}

#[test]
fn surge_20_n() {
    let (e, s) = worst_error("a_surge20.csv", Vector6::new(20.0, 0.0, 0.0, 0.0, 0.0, 0.0));
    assert!(e < TOLERANCE, "worst error {e:e}");
    // Analytic check of the README: 20 − (W−B) sin θ = 13.7u + 141u², Munk moment sets θ ≈ 0.080.
    assert!((s.nu[0] - 0.33043).abs() < 1e-5 && (s.eta[4] - 0.0800).abs() < 1e-3);
}

#[test]
fn heave_10_n() {
    let (e, s) = worst_error("b_heave10.csv", Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0));
    assert!(e < TOLERANCE, "worst error {e:e}");
    assert!((s.nu[2] - 0.168768).abs() < 1e-5);
}

#[test]
fn yaw_1_nm() {
    let (e, s) = worst_error("c_yaw1.csv", Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0));
    assert!(e < TOLERANCE, "worst error {e:e}");
    assert!((s.nu[5] - 0.816497).abs() < 1e-5);
}

#[test]
fn sink_without_thrust() {
    let (e, s) = worst_error("f_sink.csv", Vector6::zeros());
    assert!(e < TOLERANCE, "worst error {e:e}");
    assert!((s.nu[2] - 0.0258731).abs() < 1e-6);
}

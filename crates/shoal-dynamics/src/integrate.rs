//! Classic fourth-order Runge–Kutta with the input held over the step, as in Fossen's
//! reference code. This is the reference integrator the tank is validated against.

use nalgebra::{Vector3, Vector6};

use crate::kinematics::{Attitude, GimbalLock};
use crate::model::{Environment, Vehicle};

/// Position/attitude η (NED, rad) and body velocity ν.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    pub eta: Vector6<f64>,
    pub nu: Vector6<f64>,
}

impl State {
    /// At rest at the given NED position and attitude.
    pub fn at_rest(eta: Vector6<f64>) -> Self {
        Self {
            eta,
            nu: Vector6::zeros(),
        }
    }

    pub fn is_finite(&self) -> bool {
        self.eta.iter().chain(self.nu.iter()).all(|x| x.is_finite())
    }
}

/// (η̇, ν̇) at a state: the same values as `Kinematics::eta_dot` and `Vehicle::acceleration`
/// (up to round-off), computed for speed: one sin and cos per Euler angle, R(Θ) the only matrix
/// built, C ν with cross products, D ν_r and T ω elementwise, M⁻¹ precomputed in [`Vehicle`].
#[inline]
pub fn derivative(
    vehicle: &Vehicle,
    s: &State,
    tau: &Vector6<f64>,
    env: &Environment,
) -> Result<(Vector6<f64>, Vector6<f64>), GimbalLock> {
    let att = Attitude::new(&s.eta)?;
    let r = att.rotation();
    let p = r * Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
    let th = att.euler_rates(&Vector3::new(s.nu[3], s.nu[4], s.nu[5]));
    let nu_dot = vehicle.acceleration_rotated(&r, &s.nu, tau, env);
    Ok((Vector6::new(p.x, p.y, p.z, th.x, th.y, th.z), nu_dot))
}

/// One RK4 step of length `dt_s` with τ and the environment held constant.
pub fn rk4_step(
    vehicle: &Vehicle,
    s: &State,
    tau: &Vector6<f64>,
    env: &Environment,
    dt_s: f64,
) -> Result<State, GimbalLock> {
    let add = |s: &State, k: &(Vector6<f64>, Vector6<f64>), h: f64| State {
        eta: s.eta + k.0 * h,
        nu: s.nu + k.1 * h,
    };
    let k1 = derivative(vehicle, s, tau, env)?;
    let k2 = derivative(vehicle, &add(s, &k1, dt_s / 2.0), tau, env)?;
    let k3 = derivative(vehicle, &add(s, &k2, dt_s / 2.0), tau, env)?;
    let k4 = derivative(vehicle, &add(s, &k3, dt_s), tau, env)?;
    Ok(State {
        eta: s.eta + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (dt_s / 6.0),
        nu: s.nu + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (dt_s / 6.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Kinematics;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    fn run(
        v: &Vehicle,
        mut s: State,
        tau: Vector6<f64>,
        env: &Environment,
        t_s: f64,
        dt: f64,
    ) -> State {
        let n = (t_s / dt).round() as usize;
        for _ in 0..n {
            s = rk4_step(v, &s, &tau, env, dt).unwrap();
        }
        s
    }

    proptest::proptest! {
        #[test]
        fn derivative_matches_the_matrix_form(
            eta in proptest::array::uniform6(-1.4f64..1.4),
            nu in proptest::array::uniform6(-2.0f64..2.0),
            tau in proptest::array::uniform6(-50.0f64..50.0),
            current in proptest::array::uniform3(-0.5f64..0.5),
        ) {
            // η̇ = J ν and ν̇ = M⁻¹ (τ − C ν − D ν_r − g) with the 6×6 matrices of the definitions.
            let (eta, nu, tau) = (Vector6::from(eta), Vector6::from(nu), Vector6::from(tau));
            let env = Environment {
                current_ned_m_s: Vector3::from(current),
                ..Environment::default()
            };
            for id in ["bluerov2-heavy", "lirmia3"] {
                let v = Vehicle::builtin(id).unwrap();
                let kin = Kinematics::new(&eta).unwrap();
                let nu_r = v.relative_velocity(&kin, &nu, &env);
                let (c_rb, c_a) = v.coriolis_matrices(&nu, &nu_r);
                let rhs = tau
                    - c_rb * nu
                    - c_a * nu_r
                    - v.damping_matrix(&nu_r, &env.damping_scale) * nu_r
                    - v.restoring(&eta, v.effective_buoyancy_n(&env));
                let nu_dot = v.m_inv * rhs;
                let (e_dot, n_dot) = derivative(&v, &State { eta, nu }, &tau, &env).unwrap();
                let e_ref = kin.j * nu;
                proptest::prop_assert!((e_dot - e_ref).amax() < 1e-13 * (1.0 + kin.j.amax() * nu.amax()));
                proptest::prop_assert!(
                    (n_dot - nu_dot).amax() < 1e-12 * (1.0 + nu_dot.amax()),
                    "{n_dot} vs {nu_dot}"
                );
            }
        }
    }

    #[test]
    fn derivative_refuses_gimbal_lock() {
        let v = Vehicle::builtin("lirmia3").unwrap();
        let s = State::at_rest(Vector6::new(
            0.0,
            0.0,
            1.0,
            0.0,
            std::f64::consts::FRAC_PI_2,
            0.0,
        ));
        let err = derivative(&v, &s, &Vector6::zeros(), &Environment::default()).unwrap_err();
        assert_eq!(err, Kinematics::new(&s.eta).unwrap_err());
    }

    #[test]
    fn neutrally_buoyant_vehicle_at_rest_stays_at_rest() {
        let mut p = crate::params::VehicleParams::builtin("bluerov2-heavy").unwrap();
        p.rigid_body.volume_m3 = p.rigid_body.mass_kg / p.rigid_body.water_density_kg_m3;
        let v = Vehicle::new(p);
        let s0 = State::at_rest(Vector6::new(1.0, -2.0, 3.0, 0.0, 0.0, 0.7));
        let s = run(
            &v,
            s0,
            Vector6::zeros(),
            &Environment::default(),
            20.0,
            0.01,
        );
        assert_relative_eq!(s.eta, s0.eta, epsilon = 1e-12);
        assert_relative_eq!(s.nu.norm(), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn kinetic_energy_never_increases_without_thrust_or_current() {
        // Neutral buoyancy and r_b = r_g so that g(η) = 0: only C (no work) and D (dissipative) act.
        let mut p = crate::params::VehicleParams::builtin("lirmia3").unwrap();
        p.rigid_body.volume_m3 = p.rigid_body.mass_kg / p.rigid_body.water_density_kg_m3;
        p.rigid_body.r_b_m = p.rigid_body.r_g_m;
        let v = Vehicle::new(p);
        let mut s = State {
            eta: Vector6::new(0.0, 0.0, 2.0, 0.1, -0.2, 0.3),
            nu: Vector6::new(0.8, -0.4, 0.3, 0.5, -0.6, 0.9),
        };
        let mut e = v.kinetic_energy_j(&s.nu);
        for _ in 0..5000 {
            s = rk4_step(&v, &s, &Vector6::zeros(), &Environment::default(), 0.002).unwrap();
            let e_next = v.kinetic_energy_j(&s.nu);
            assert!(e_next <= e + 1e-12, "energy rose from {e} to {e_next}");
            e = e_next;
        }
        assert!(e < 0.05 * v.kinetic_energy_j(&Vector6::new(0.8, -0.4, 0.3, 0.5, -0.6, 0.9)));
    }

    #[test]
    fn constant_surge_force_reaches_the_terminal_speed_of_the_damping_law() {
        // Neutral, r_b = r_g: X = Xu u + Xu|u| u² at steady state.
        let mut p = crate::params::VehicleParams::builtin("bluerov2-heavy").unwrap();
        p.rigid_body.volume_m3 = p.rigid_body.mass_kg / p.rigid_body.water_density_kg_m3;
        p.rigid_body.r_b_m = p.rigid_body.r_g_m;
        let v = Vehicle::new(p);
        let x = 30.0;
        let (a, b) = (v.quadratic_damping[0], v.linear_damping[0]);
        let u_terminal = (-b + (b * b + 4.0 * a * x).sqrt()) / (2.0 * a);
        let s = run(
            &v,
            State::default(),
            Vector6::new(x, 0.0, 0.0, 0.0, 0.0, 0.0),
            &Environment::default(),
            30.0,
            0.01,
        );
        assert_relative_eq!(s.nu[0], u_terminal, max_relative = 1e-6);
        assert!(s.nu.fixed_rows::<5>(1).norm() < 1e-9);
    }

    #[test]
    fn pitched_vehicle_with_buoyancy_above_gravity_rights_itself() {
        let v = Vehicle::builtin("lirmia3").unwrap();
        let mut s = State::at_rest(Vector6::new(0.0, 0.0, 2.0, 0.0, 0.4, 0.0));
        let mut max_late = 0.0f64;
        for k in 0..6000 {
            s = rk4_step(&v, &s, &Vector6::zeros(), &Environment::default(), 0.01).unwrap();
            if k > 5000 {
                max_late = max_late.max(s.eta[4].abs());
            }
        }
        assert!(max_late < 0.01, "pitch still {max_late} rad after 50 s");
        let flipped = Vehicle::new({
            let mut p = v.params.clone();
            p.rigid_body.r_b_m = [0.0, 0.0, 0.03];
            p
        });
        let s = run(
            &flipped,
            State::at_rest(Vector6::new(0.0, 0.0, 2.0, 0.0, 0.4, 0.0)),
            Vector6::zeros(),
            &Environment::default(),
            0.5,
            0.01,
        );
        assert!(
            s.eta[4].abs() > 0.5,
            "r_b below r_g must not right itself: θ = {}",
            s.eta[4]
        );
    }

    #[test]
    fn vehicle_drifts_with_a_current() {
        let mut p = crate::params::VehicleParams::builtin("bluerov2-heavy").unwrap();
        p.rigid_body.volume_m3 = p.rigid_body.mass_kg / p.rigid_body.water_density_kg_m3;
        let v = Vehicle::new(p);
        let env = Environment {
            current_ned_m_s: Vector3::new(0.2, 0.0, 0.0),
            ..Environment::default()
        };
        let s = run(
            &v,
            State::at_rest(Vector6::new(0.0, 0.0, 2.0, 0.0, 0.0, 0.0)),
            Vector6::zeros(),
            &env,
            60.0,
            0.01,
        );
        assert_relative_eq!(s.nu[0], 0.2, epsilon = 1e-3);
    }
}

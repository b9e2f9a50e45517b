//! Fossen's 6-DOF model (Fossen 2011, eq. 7.190; paper eq. 1):
//!
//! M ν̇ + C_RB(ν) ν + C_A(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ + w,   η̇ = J(η) ν,
//!
//! with M = M_RB + M_A and ν_r = ν − ν_c the velocity relative to an irrotational water current.
//! As in Fossen's PythonVehicleSimulator, M_A ν̇_c is neglected (slowly varying currents) and the
//! Munk moments of C_A are kept (the reference trajectories in
//! `tests/data/fossen-bluerov2-heavy/` depend on them; `docs/vehicles.md`).

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::kinematics::{GimbalLock, Kinematics, skew};
use crate::params::VehicleParams;

/// What acts on the vehicle besides its thrusters. All zero by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    /// Water current in the NED frame.
    pub current_ned_m_s: Vector3<f64>,
    /// External wrench w in the body frame (pushes, τ_pert of the paper).
    pub disturbance_body: Vector6<f64>,
    /// Extra buoyancy at the centre of buoyancy (e.g. the paper's floats), N.
    pub extra_buoyancy_n: f64,
    /// Multiplies each DOF's linear and quadratic damping (e.g. 2.25 in yaw for a +125 % plate).
    pub damping_scale: Vector6<f64>,
    /// Multiplies the buoyancy B (1.0 fully submerged; less when the hull breaches the surface).
    pub buoyancy_fraction: f64,
}

impl Default for Environment {
    fn default() -> Self {
        Self {
            current_ned_m_s: Vector3::zeros(),
            disturbance_body: Vector6::zeros(),
            extra_buoyancy_n: 0.0,
            damping_scale: Vector6::repeat(1.0),
            buoyancy_fraction: 1.0,
        }
    }
}

/// A vehicle's constant matrices, built once from its parameters.
#[derive(Debug, Clone)]
pub struct Vehicle {
    pub params: VehicleParams,
    pub m_rb: Matrix6<f64>,
    pub m_a: Matrix6<f64>,
    /// M = M_RB + M_A.
    pub m: Matrix6<f64>,
    pub m_inv: Matrix6<f64>,
    pub weight_n: f64,
    pub buoyancy_n: f64,
    pub r_g_m: Vector3<f64>,
    pub r_b_m: Vector3<f64>,
    pub linear_damping: Vector6<f64>,
    pub quadratic_damping: Vector6<f64>,
}

/// Fossen's `m2c`: the Coriolis–centripetal matrix of a symmetric 6×6 inertia M at velocity ν,
/// C(ν) = [[0, −S(M11 ν1 + M12 ν2)], [−S(M11 ν1 + M12 ν2), −S(M21 ν1 + M22 ν2)]] (eq. 3.46).
/// It is skew-symmetric, so νᵀ C(ν) ν = 0.
pub fn m2c(m: &Matrix6<f64>, nu: &Vector6<f64>) -> Matrix6<f64> {
    let ms = (m + m.transpose()) * 0.5;
    let nu1 = nu.fixed_rows::<3>(0);
    let nu2 = nu.fixed_rows::<3>(3);
    let m11 = ms.fixed_view::<3, 3>(0, 0);
    let m12 = ms.fixed_view::<3, 3>(0, 3);
    let m21 = ms.fixed_view::<3, 3>(3, 0);
    let m22 = ms.fixed_view::<3, 3>(3, 3);
    let a: Vector3<f64> = m11 * nu1 + m12 * nu2;
    let b: Vector3<f64> = m21 * nu1 + m22 * nu2;
    let sa = skew(&a);
    let mut c = Matrix6::zeros();
    c.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sa));
    c.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sa));
    c.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-skew(&b)));
    c
}

/// m2c(M, ν) ν for a symmetric M, with cross products (see [`Vehicle::coriolis_vector`]).
#[inline]
fn m2c_times(m: &Matrix6<f64>, nu: &Vector6<f64>) -> Vector6<f64> {
    let p = m * nu;
    let nu1 = Vector3::new(nu[0], nu[1], nu[2]);
    let nu2 = Vector3::new(nu[3], nu[4], nu[5]);
    let a = Vector3::new(p[0], p[1], p[2]);
    let b = Vector3::new(p[3], p[4], p[5]);
    let f = nu2.cross(&a);
    let t = nu1.cross(&a) + nu2.cross(&b);
    Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z)
}

/// The Fossen model's terms at one state, body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyTerms {
    /// C_RB(ν) ν + C_A(ν_r) ν_r.
    pub coriolis: Vector6<f64>,
    /// D(ν_r) ν_r.
    pub damping: Vector6<f64>,
    /// g(η).
    pub restoring: Vector6<f64>,
}

/// Earth-frame quantities of paper eq. (2): M_η = J⁻ᵀ M J⁻¹, C_η = J⁻ᵀ [C − M J⁻¹ J̇] J⁻¹,
/// D_η = J⁻ᵀ D J⁻¹, g_η = J⁻ᵀ g, τ_η = J⁻ᵀ τ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarthFrame {
    pub kinematics: Kinematics,
    /// J⁻ᵀ(η).
    pub j_inv_t: Matrix6<f64>,
    pub m_eta: Matrix6<f64>,
    /// M_η⁻¹ = J M⁻¹ Jᵀ.
    pub m_eta_inv: Matrix6<f64>,
    pub c_eta: Matrix6<f64>,
    pub d_eta: Matrix6<f64>,
    pub g_eta: Vector6<f64>,
    /// η̇ = J ν.
    pub eta_dot: Vector6<f64>,
}

/// Which model terms the drift F(x) of eq. (7) includes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriftTerms {
    pub coriolis: bool,
    pub damping: bool,
    pub restoring: bool,
}

impl DriftTerms {
    pub const ALL: Self = Self {
        coriolis: true,
        damping: true,
        restoring: true,
    };
    pub const NONE: Self = Self {
        coriolis: false,
        damping: false,
        restoring: false,
    };
}

impl EarthFrame {
    /// F(x) = −M_η⁻¹ [C_η η̇ + D_η η̇ + g_η] of eq. (7), with the chosen terms.
    pub fn drift(&self, terms: DriftTerms) -> Vector6<f64> {
        let mut f = Vector6::zeros();
        if terms.coriolis {
            f += self.c_eta * self.eta_dot;
        }
        if terms.damping {
            f += self.d_eta * self.eta_dot;
        }
        if terms.restoring {
            f += self.g_eta;
        }
        -(self.m_eta_inv * f)
    }

    /// G(x)⁻¹ a = Jᵀ M_η a (eq. 10): the body wrench that gives earth-frame acceleration `a`.
    pub fn wrench_for_acceleration(&self, accel: &Vector6<f64>) -> Vector6<f64> {
        self.kinematics.j.transpose() * (self.m_eta * accel)
    }
}

impl Vehicle {
    pub fn new(params: VehicleParams) -> Self {
        let rb = &params.rigid_body;
        let m = rb.mass_kg;
        let r_g = Vector3::from(rb.r_g_m);
        let r_b = Vector3::from(rb.r_b_m);
        let i_cg = Matrix3::from_diagonal(&Vector3::from(rb.inertia_kg_m2));
        let s = skew(&r_g);
        // Fossen eq. 3.44: M_RB about the body origin, with I_b = I_g − m S²(r_g).
        let mut m_rb = Matrix6::zeros();
        m_rb.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * m));
        m_rb.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-s * m));
        m_rb.fixed_view_mut::<3, 3>(3, 0).copy_from(&(s * m));
        m_rb.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(i_cg - s * s * m));
        let m_a = Matrix6::from_diagonal(&Vector6::from(params.added_mass.to_array()));
        let m_total = m_rb + m_a;
        // M is symmetric positive definite for validated parameters.
        let m_inv = m_total
            .cholesky()
            .map(|c| c.inverse())
            .unwrap_or_else(|| m_total.try_inverse().unwrap_or_else(Matrix6::zeros));
        Self {
            weight_n: params.weight_n(),
            buoyancy_n: params.buoyancy_n(),
            r_g_m: r_g,
            r_b_m: r_b,
            linear_damping: Vector6::from(params.linear_damping.to_array()),
            quadratic_damping: Vector6::from(params.quadratic_damping.to_array()),
            m_rb,
            m_a,
            m: m_total,
            m_inv,
            params,
        }
    }

    /// A built-in vehicle by id.
    pub fn builtin(id: &str) -> Result<Self, crate::params::ParamsError> {
        crate::params::VehicleParams::builtin(id).map(Self::new)
    }

    /// C(ν, ν_r) = C_RB(ν) + C_A(ν_r) as matrices (the caller multiplies each by its velocity).
    pub fn coriolis_matrices(
        &self,
        nu: &Vector6<f64>,
        nu_r: &Vector6<f64>,
    ) -> (Matrix6<f64>, Matrix6<f64>) {
        (m2c(&self.m_rb, nu), m2c(&self.m_a, nu_r))
    }

    /// C_RB(ν) ν + C_A(ν_r) ν_r without building the matrices: with (a, b) = M ν (M symmetric),
    /// `m2c`'s C(ν) ν = (−S(a) ν₂, −S(a) ν₁ − S(b) ν₂) = (ν₂ × a, ν₁ × a + ν₂ × b).
    ///
    /// M_RB and M_A are used as they are: [`Vehicle::new`] builds them exactly symmetric, for
    /// which `m2c`'s symmetrisation (M + Mᵀ)/2 is the identity. Equal to
    /// `c_rb * nu + c_a * nu_r` of [`Vehicle::coriolis_matrices`] up to round-off.
    #[inline]
    pub fn coriolis_vector(&self, nu: &Vector6<f64>, nu_r: &Vector6<f64>) -> Vector6<f64> {
        m2c_times(&self.m_rb, nu) + m2c_times(&self.m_a, nu_r)
    }

    /// D(ν_r) ν_r with D = [`Vehicle::damping_matrix`], without building the matrix.
    #[inline]
    pub fn damping_vector(&self, nu_r: &Vector6<f64>, scale: &Vector6<f64>) -> Vector6<f64> {
        (self.linear_damping + self.quadratic_damping.component_mul(&nu_r.abs()))
            .component_mul(scale)
            .component_mul(nu_r)
    }

    /// D(ν_r) = diag(D_lin) + diag(D_quad)·|ν_r|, each DOF scaled.
    pub fn damping_matrix(&self, nu_r: &Vector6<f64>, scale: &Vector6<f64>) -> Matrix6<f64> {
        let d = (self.linear_damping + self.quadratic_damping.component_mul(&nu_r.abs()))
            .component_mul(scale);
        Matrix6::from_diagonal(&d)
    }

    /// Restoring forces g(η) (Fossen's `gvect`, eq. 4.6) for weight W and buoyancy B.
    pub fn restoring(&self, eta: &Vector6<f64>, buoyancy_n: f64) -> Vector6<f64> {
        restoring_forces(
            self.weight_n,
            buoyancy_n,
            eta[3],
            eta[4],
            &self.r_g_m,
            &self.r_b_m,
        )
    }

    /// Buoyancy acting in `env`.
    pub fn effective_buoyancy_n(&self, env: &Environment) -> f64 {
        (self.buoyancy_n + env.extra_buoyancy_n) * env.buoyancy_fraction
    }

    /// Velocity relative to the water, ν_r = ν − (Rᵀ v_c, 0).
    pub fn relative_velocity(
        &self,
        kin: &Kinematics,
        nu: &Vector6<f64>,
        env: &Environment,
    ) -> Vector6<f64> {
        let vc_body = kin.rotation.transpose() * env.current_ned_m_s;
        let mut nu_r = *nu;
        for i in 0..3 {
            nu_r[i] -= vc_body[i];
        }
        nu_r
    }

    /// The model's force terms at (η, ν) in the body frame.
    pub fn body_terms(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        env: &Environment,
    ) -> Result<BodyTerms, GimbalLock> {
        Ok(self.body_terms_with(&Kinematics::new(eta)?, eta, nu, env))
    }

    /// [`Vehicle::body_terms`] with `kin = Kinematics::new(eta)` already at hand (only
    /// `kin.rotation` is read: η's angles enter through it).
    pub fn body_terms_with(
        &self,
        kin: &Kinematics,
        _eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        env: &Environment,
    ) -> BodyTerms {
        self.body_terms_rotated(&kin.rotation, nu, env)
    }

    /// The body terms from R(Θ) alone: ν_r needs Rᵀ v_c, and g(η) needs sin θ, cos θ sin φ and
    /// cos θ cos φ, which are R's bottom row (−sin θ, cos θ sin φ, cos θ cos φ). No 6×6 matrix
    /// is built and no trigonometric function called.
    #[inline]
    pub(crate) fn body_terms_rotated(
        &self,
        rotation: &Matrix3<f64>,
        nu: &Vector6<f64>,
        env: &Environment,
    ) -> BodyTerms {
        let vc_body = rotation.tr_mul(&env.current_ned_m_s);
        let mut nu_r = *nu;
        for i in 0..3 {
            nu_r[i] -= vc_body[i];
        }
        BodyTerms {
            coriolis: self.coriolis_vector(nu, &nu_r),
            damping: self.damping_vector(&nu_r, &env.damping_scale),
            restoring: restoring_from_trig(
                self.weight_n,
                self.effective_buoyancy_n(env),
                -rotation[(2, 0)],
                rotation[(2, 1)],
                rotation[(2, 2)],
                &self.r_g_m,
                &self.r_b_m,
            ),
        }
    }

    /// ν̇ = M⁻¹ (τ + w − C ν − D ν_r − g) from R(Θ) alone (see [`Vehicle::body_terms_rotated`]).
    #[inline]
    pub(crate) fn acceleration_rotated(
        &self,
        rotation: &Matrix3<f64>,
        nu: &Vector6<f64>,
        tau: &Vector6<f64>,
        env: &Environment,
    ) -> Vector6<f64> {
        let t = self.body_terms_rotated(rotation, nu, env);
        self.m_inv * (tau + env.disturbance_body - t.coriolis - t.damping - t.restoring)
    }

    /// ν̇ = M⁻¹ (τ + w − C ν − D ν_r − g).
    pub fn acceleration(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        tau: &Vector6<f64>,
        env: &Environment,
    ) -> Result<Vector6<f64>, GimbalLock> {
        Ok(self.acceleration_with(&Kinematics::new(eta)?, eta, nu, tau, env))
    }

    /// [`Vehicle::acceleration`] with `kin = Kinematics::new(eta)` already at hand (only
    /// `kin.rotation` is read: η's angles enter through it).
    pub fn acceleration_with(
        &self,
        kin: &Kinematics,
        _eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        tau: &Vector6<f64>,
        env: &Environment,
    ) -> Vector6<f64> {
        self.acceleration_rotated(&kin.rotation, nu, tau, env)
    }

    /// Kinetic energy ½ νᵀ M ν (M_A included).
    pub fn kinetic_energy_j(&self, nu: &Vector6<f64>) -> f64 {
        0.5 * nu.dot(&(self.m * nu))
    }

    /// Earth-frame model of eq. (2) at (η, ν), no current, nominal buoyancy and damping.
    pub fn earth_frame(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
    ) -> Result<EarthFrame, GimbalLock> {
        let kin = Kinematics::new(eta)?;
        let j_inv_t = kin.j_inv.transpose();
        let (c_rb, c_a) = self.coriolis_matrices(nu, nu);
        let c = c_rb + c_a;
        let d = self.damping_matrix(nu, &Vector6::repeat(1.0));
        let j_dot = kin.j_dot(eta, nu);
        Ok(EarthFrame {
            m_eta: j_inv_t * self.m * kin.j_inv,
            m_eta_inv: kin.j * self.m_inv * kin.j.transpose(),
            c_eta: j_inv_t * (c - self.m * kin.j_inv * j_dot) * kin.j_inv,
            d_eta: j_inv_t * d * kin.j_inv,
            g_eta: j_inv_t * self.restoring(eta, self.buoyancy_n),
            eta_dot: kin.eta_dot(nu),
            j_inv_t,
            kinematics: kin,
        })
    }
}

/// Fossen's `gvect`: restoring forces and moments for weight W at r_g and buoyancy B at r_b.
pub fn restoring_forces(
    weight_n: f64,
    buoyancy_n: f64,
    phi: f64,
    theta: f64,
    r_g: &Vector3<f64>,
    r_b: &Vector3<f64>,
) -> Vector6<f64> {
    let (sth, cth) = theta.sin_cos();
    let (sphi, cphi) = phi.sin_cos();
    restoring_from_trig(weight_n, buoyancy_n, sth, cth * sphi, cth * cphi, r_g, r_b)
}

/// [`restoring_forces`] from sin θ, cos θ sin φ and cos θ cos φ.
#[inline]
fn restoring_from_trig(
    weight_n: f64,
    buoyancy_n: f64,
    sth: f64,
    cth_sphi: f64,
    cth_cphi: f64,
    r_g: &Vector3<f64>,
    r_b: &Vector3<f64>,
) -> Vector6<f64> {
    let (w, b) = (weight_n, buoyancy_n);
    Vector6::new(
        (w - b) * sth,
        -(w - b) * cth_sphi,
        -(w - b) * cth_cphi,
        -(r_g.y * w - r_b.y * b) * cth_cphi + (r_g.z * w - r_b.z * b) * cth_sphi,
        (r_g.z * w - r_b.z * b) * sth + (r_g.x * w - r_b.x * b) * cth_cphi,
        -(r_g.x * w - r_b.x * b) * cth_sphi - (r_g.y * w - r_b.y * b) * sth,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn rov() -> Vehicle {
        Vehicle::builtin("bluerov2-heavy").unwrap()
    }

    proptest! {
        #[test]
        fn coriolis_does_no_work(nu in proptest::array::uniform6(-3.0f64..3.0)) {
            let nu = Vector6::from(nu);
            for v in [rov(), Vehicle::builtin("lirmia3").unwrap()] {
                let (c_rb, c_a) = v.coriolis_matrices(&nu, &nu);
                let p = nu.dot(&((c_rb + c_a) * nu));
                prop_assert!(p.abs() < 1e-9 * (1.0 + nu.norm_squared()), "νᵀCν = {p}");
            }
        }

        #[test]
        fn coriolis_vector_matches_the_m2c_matrices(
            nu in proptest::array::uniform6(-3.0f64..3.0),
            nu_r in proptest::array::uniform6(-3.0f64..3.0),
        ) {
            let (nu, nu_r) = (Vector6::from(nu), Vector6::from(nu_r));
            for v in [rov(), Vehicle::builtin("lirmia3").unwrap()] {
                let (c_rb, c_a) = v.coriolis_matrices(&nu, &nu_r);
                let matrices = c_rb * nu + c_a * nu_r;
                let fast = v.coriolis_vector(&nu, &nu_r);
                let scale = 1.0 + (v.m * nu).norm() * nu.norm() + (v.m_a * nu_r).norm() * nu_r.norm();
                prop_assert!((fast - matrices).amax() < 1e-14 * scale, "{fast} vs {matrices}");
            }
        }

        #[test]
        fn body_terms_match_the_matrix_form(
            eta in proptest::array::uniform6(-1.4f64..1.4),
            nu in proptest::array::uniform6(-2.0f64..2.0),
            current in proptest::array::uniform3(-0.5f64..0.5),
            scale in proptest::array::uniform6(0.5f64..2.5),
            fraction in 0.0f64..1.0,
        ) {
            // The matrix-free terms against the definitions: m2c matrices, diagonal D, gvect.
            let (eta, nu) = (Vector6::from(eta), Vector6::from(nu));
            let env = Environment {
                current_ned_m_s: Vector3::from(current),
                damping_scale: Vector6::from(scale),
                buoyancy_fraction: fraction,
                ..Environment::default()
            };
            for v in [rov(), Vehicle::builtin("lirmia3").unwrap()] {
                let kin = Kinematics::new(&eta).unwrap();
                let nu_r = v.relative_velocity(&kin, &nu, &env);
                let (c_rb, c_a) = v.coriolis_matrices(&nu, &nu_r);
                let t = v.body_terms(&eta, &nu, &env).unwrap();
                let tol = 1e-13 * (1.0 + v.m.norm() * (1.0 + nu.norm_squared()));
                prop_assert!((t.coriolis - (c_rb * nu + c_a * nu_r)).amax() < tol);
                let d = v.damping_matrix(&nu_r, &env.damping_scale) * nu_r;
                prop_assert!((t.damping - d).amax() < 1e-13 * (1.0 + d.amax()));
                let g = v.restoring(&eta, v.effective_buoyancy_n(&env));
                prop_assert!((t.restoring - g).amax() < 1e-12 * (1.0 + v.weight_n));
            }
        }

        #[test]
        fn earth_frame_model_agrees_with_body_model(
            eta in proptest::array::uniform6(-1.2f64..1.2),
            nu in proptest::array::uniform6(-1.0f64..1.0),
            tau in proptest::array::uniform6(-20.0f64..20.0),
        ) {
            // M_η η̈ + C_η η̇ + D_η η̇ + g_η = J⁻ᵀ τ with η̈ = J ν̇ + J̇ ν.
            let (eta, nu, tau) = (Vector6::from(eta), Vector6::from(nu), Vector6::from(tau));
            let v = rov();
            let nu_dot = v.acceleration(&eta, &nu, &tau, &Environment::default()).unwrap();
            let ef = v.earth_frame(&eta, &nu).unwrap();
            let eta_ddot = ef.kinematics.j * nu_dot + ef.kinematics.j_dot(&eta, &nu) * nu;
            let lhs = ef.m_eta * eta_ddot + ef.c_eta * ef.eta_dot + ef.d_eta * ef.eta_dot + ef.g_eta;
            let rhs = ef.j_inv_t * tau;
            prop_assert!((lhs - rhs).norm() < 1e-8 * (1.0 + rhs.norm()), "{lhs} vs {rhs}");
            // And the control-oriented form: G⁻¹ (η̈ − F) = τ.
            let back = ef.wrench_for_acceleration(&(eta_ddot - ef.drift(DriftTerms::ALL)));
            prop_assert!((back - tau).norm() < 1e-7 * (1.0 + tau.norm()), "{back} vs {tau}");
        }
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite() {
        for id in crate::params::BUILTIN_IDS {
            let v = Vehicle::builtin(id).unwrap();
            assert_relative_eq!(v.m, v.m.transpose(), epsilon = 1e-12);
            assert!(v.m.symmetric_eigenvalues().iter().all(|&e| e > 0.0));
            assert_relative_eq!(v.m * v.m_inv, Matrix6::identity(), epsilon = 1e-10);
        }
    }

    #[test]
    fn restoring_heave_is_net_weight_when_level() {
        let v = rov();
        let g = v.restoring(&Vector6::zeros(), v.buoyancy_n);
        assert_relative_eq!(g[2], -(132.435 - 131.454), epsilon = 1e-9);
        assert_relative_eq!(g.fixed_rows::<3>(3).norm(), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn current_enters_through_relative_velocity_only() {
        // A vehicle drifting with the current feels no damping.
        let v = rov();
        let env = Environment {
            current_ned_m_s: Vector3::new(0.3, 0.1, 0.0),
            ..Environment::default()
        };
        let eta = Vector6::new(0.0, 0.0, 2.0, 0.0, 0.0, 0.4);
        let kin = Kinematics::new(&eta).unwrap();
        let vc_body = kin.rotation.transpose() * env.current_ned_m_s;
        let nu = Vector6::new(vc_body.x, vc_body.y, vc_body.z, 0.0, 0.0, 0.0);
        let t = v.body_terms(&eta, &nu, &env).unwrap();
        assert_relative_eq!(t.damping.norm(), 0.0, epsilon = 1e-12);
    }
}

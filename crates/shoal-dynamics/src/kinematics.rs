//! Euler-angle kinematics η̇ = J(η)ν (Fossen 2011, eqs. 2.18–2.40; zyx convention).
//!
//! η = (x, y, z, φ, θ, ψ) in NED (z down), ν = (u, v, w, p, q, r) in the body frame
//! (forward, starboard, down).

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// |cos θ| below which the Euler-angle representation is refused (θ within ≈ 0.57° of ±90°).
pub const MIN_ABS_COS_PITCH: f64 = 1.0e-2;

/// The attitude cannot be represented with Euler angles here.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "pitch θ = {pitch_deg:.3}° is within {margin_deg:.2}° of ±90°: the Euler-angle kinematics T(Θ) is singular there (paper, Assumption 3)"
)]
pub struct GimbalLock {
    pub pitch_deg: f64,
    pub margin_deg: f64,
}

/// Checks that θ is away from ±90° and returns cos θ.
pub fn checked_cos_pitch(theta_rad: f64) -> Result<f64, GimbalLock> {
    check_cos_pitch(theta_rad, theta_rad.cos())
}

/// [`checked_cos_pitch`] with `c = cos θ` already at hand.
fn check_cos_pitch(theta_rad: f64, c: f64) -> Result<f64, GimbalLock> {
    if c.abs() < MIN_ABS_COS_PITCH || !c.is_finite() {
        return Err(GimbalLock {
            pitch_deg: theta_rad.to_degrees(),
            margin_deg: MIN_ABS_COS_PITCH.acos().to_degrees().mul_add(-1.0, 90.0),
        });
    }
    Ok(c)
}

/// sin and cos of the Euler angles of one η, computed once (the model's hot path needs R, T ω
/// and the restoring terms, all from these six numbers). θ is checked as in
/// [`checked_cos_pitch`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Attitude {
    pub sphi: f64,
    pub cphi: f64,
    pub sth: f64,
    pub cth: f64,
    pub spsi: f64,
    pub cpsi: f64,
}

impl Attitude {
    pub fn new(eta: &Vector6<f64>) -> Result<Self, GimbalLock> {
        let a = Self::unchecked(eta[3], eta[4], eta[5]);
        check_cos_pitch(eta[4], a.cth)?;
        Ok(a)
    }

    fn unchecked(phi: f64, theta: f64, psi: f64) -> Self {
        let (sphi, cphi) = phi.sin_cos();
        let (sth, cth) = theta.sin_cos();
        let (spsi, cpsi) = psi.sin_cos();
        Self {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        }
    }

    /// R(Θ) = Rz(ψ) Ry(θ) Rx(φ), body → NED.
    #[inline]
    pub fn rotation(&self) -> Matrix3<f64> {
        let Self {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        } = *self;
        Matrix3::new(
            cpsi * cth,
            -spsi * cphi + cpsi * sth * sphi,
            spsi * sphi + cpsi * cphi * sth,
            spsi * cth,
            cpsi * cphi + sphi * sth * spsi,
            -cpsi * sphi + sth * spsi * cphi,
            -sth,
            cth * sphi,
            cth * cphi,
        )
    }

    /// Θ̇ = T(Θ) ω without building T.
    #[inline]
    pub fn euler_rates(&self, omega: &Vector3<f64>) -> Vector3<f64> {
        let (p, q, r) = (omega.x, omega.y, omega.z);
        let a = self.sphi * q + self.cphi * r;
        Vector3::new(
            p + a * (self.sth / self.cth),
            self.cphi * q - self.sphi * r,
            a / self.cth,
        )
    }
}

/// Rotation body → NED, R(Θ) = Rz(ψ) Ry(θ) Rx(φ).
pub fn rotation(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    Attitude::unchecked(phi, theta, psi).rotation()
}

/// Angular-velocity transformation T(Θ): Θ̇ = T(Θ) ω.
pub fn euler_rate_matrix(phi: f64, theta: f64) -> Result<Matrix3<f64>, GimbalLock> {
    let cth = checked_cos_pitch(theta)?;
    let (sphi, cphi) = phi.sin_cos();
    let tth = theta.sin() / cth;
    Ok(Matrix3::new(
        1.0,
        sphi * tth,
        cphi * tth,
        0.0,
        cphi,
        -sphi,
        0.0,
        sphi / cth,
        cphi / cth,
    ))
}

/// T(Θ)⁻¹: ω = T⁻¹(Θ) Θ̇ (defined everywhere).
pub fn euler_rate_matrix_inv(phi: f64, theta: f64) -> Matrix3<f64> {
    let (sphi, cphi) = phi.sin_cos();
    let (sth, cth) = theta.sin_cos();
    Matrix3::new(
        1.0,
        0.0,
        -sth,
        0.0,
        cphi,
        cth * sphi,
        0.0,
        -sphi,
        cth * cphi,
    )
}

/// Skew-symmetric cross-product matrix S(a): S(a) b = a × b.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// J(η) = diag(R(Θ), T(Θ)) and its exact inverse diag(Rᵀ, T⁻¹).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    pub j: Matrix6<f64>,
    pub j_inv: Matrix6<f64>,
    pub rotation: Matrix3<f64>,
    pub euler_rate: Matrix3<f64>,
}

impl Kinematics {
    pub fn new(eta: &Vector6<f64>) -> Result<Self, GimbalLock> {
        // One sin and cos per angle for R, T and T⁻¹ (same values as `rotation`,
        // `euler_rate_matrix` and `euler_rate_matrix_inv`).
        let a = Attitude::new(eta)?;
        let rotation = a.rotation();
        let tth = a.sth / a.cth;
        let euler_rate = Matrix3::new(
            1.0,
            a.sphi * tth,
            a.cphi * tth,
            0.0,
            a.cphi,
            -a.sphi,
            0.0,
            a.sphi / a.cth,
            a.cphi / a.cth,
        );
        let euler_rate_inv = Matrix3::new(
            1.0,
            0.0,
            -a.sth,
            0.0,
            a.cphi,
            a.cth * a.sphi,
            0.0,
            -a.sphi,
            a.cth * a.cphi,
        );
        let mut j = Matrix6::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&rotation);
        j.fixed_view_mut::<3, 3>(3, 3).copy_from(&euler_rate);
        let mut j_inv = Matrix6::zeros();
        j_inv
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&rotation.transpose());
        j_inv
            .fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&euler_rate_inv);
        Ok(Self {
            j,
            j_inv,
            rotation,
            euler_rate,
        })
    }

    /// η̇ = J(η) ν.
    pub fn eta_dot(&self, nu: &Vector6<f64>) -> Vector6<f64> {
        self.j * nu
    }

    /// J̇(η, ν) = diag(R S(ω), Ṫ) with Ṫ = ∂T/∂φ φ̇ + ∂T/∂θ θ̇.
    pub fn j_dot(&self, eta: &Vector6<f64>, nu: &Vector6<f64>) -> Matrix6<f64> {
        let (phi, theta) = (eta[3], eta[4]);
        let omega = Vector3::new(nu[3], nu[4], nu[5]);
        let theta_dot = self.euler_rate * omega;
        let (phi_dot, th_dot) = (theta_dot[0], theta_dot[1]);
        let (sphi, cphi) = phi.sin_cos();
        let (sth, cth) = theta.sin_cos();
        let tth = sth / cth;
        let c2 = cth * cth;
        let d_dphi = Matrix3::new(
            0.0,
            cphi * tth,
            -sphi * tth,
            0.0,
            -sphi,
            -cphi,
            0.0,
            cphi / cth,
            -sphi / cth,
        );
        let d_dtheta = Matrix3::new(
            0.0,
            sphi / c2,
            cphi / c2,
            0.0,
            0.0,
            0.0,
            0.0,
            sphi * sth / c2,
            cphi * sth / c2,
        );
        let mut jd = Matrix6::zeros();
        jd.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(self.rotation * skew(&omega)));
        jd.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(d_dphi * phi_dot + d_dtheta * th_dot));
        jd
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let r = (a + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if r <= -std::f64::consts::PI {
        r + two_pi
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn j_inv_inverts_j() {
        let eta = Vector6::new(1.0, 2.0, 3.0, 0.3, -0.4, 2.0);
        let k = Kinematics::new(&eta).unwrap();
        assert_relative_eq!(k.j * k.j_inv, Matrix6::identity(), epsilon = 1e-12);
    }

    #[test]
    fn j_dot_matches_finite_difference() {
        let eta = Vector6::new(0.0, 0.0, 1.0, 0.2, 0.5, -1.0);
        let nu = Vector6::new(0.3, -0.2, 0.1, 0.4, -0.3, 0.6);
        let k = Kinematics::new(&eta).unwrap();
        let h = 1e-6;
        let eta_dot = k.eta_dot(&nu);
        let k2 = Kinematics::new(&(eta + eta_dot * h)).unwrap();
        let k1 = Kinematics::new(&(eta - eta_dot * h)).unwrap();
        let fd = (k2.j - k1.j) / (2.0 * h);
        assert_relative_eq!(k.j_dot(&eta, &nu), fd, epsilon = 1e-7);
    }

    #[test]
    fn gimbal_lock_is_an_error_that_names_the_pitch() {
        let eta = Vector6::new(0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0);
        let err = Kinematics::new(&eta).unwrap_err();
        assert!(err.to_string().contains("90.000°"), "{err}");
        assert!(Kinematics::new(&Vector6::new(0.0, 0.0, 0.0, 0.0, 1.55, 0.0)).is_ok());
    }

    #[test]
    fn wrap_angle_stays_in_range() {
        for k in -20..20 {
            let a = k as f64 * 0.7;
            let w = wrap_angle(a);
            assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
            assert_relative_eq!(w.sin(), a.sin(), epsilon = 1e-12);
            assert_relative_eq!(w.cos(), a.cos(), epsilon = 1e-12);
        }
        assert_relative_eq!(wrap_angle(-std::f64::consts::PI), std::f64::consts::PI);
    }
}

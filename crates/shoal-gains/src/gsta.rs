//! The GSTA closed loop in the form the gain design needs (paper §3.1, eqs. 16–32).
//!
//! Along one axis the GSTA closed loop, written in χ = [φ₁(s₁), s₂], is
//! χ̇ = φ₁′(s₁)[Aχ + Bρ] (eq. 16) with A = [[−k₁, 1], [−k₂, 0]] and B = [0; 1] (eq. 17). The
//! perturbation satisfies the sector condition ρ² ≤ L²(Cχ)², C = [1, 0] (eqs. 23–25). Writing
//! A = A₀ − K₀C₀ (eqs. 26–27), the gains K₀ = (k₁, k₂) are robust when some P ≻ 0 gives
//! W(K₀, P | ᾱ, L) ⪯ 0; with Y = PK₀ (eq. 31) this is the LMI (32) in (P, Y), and
//! K₀ = P⁻¹Y (eq. 33). The design itself is in [`crate::gsta_lmi`].

use nalgebra::{Complex, Matrix2, Matrix2x1, Matrix3, RowVector2, Vector2};

use crate::GainsError;
use crate::error::finite;
use crate::linalg::{eigenvalues_2x2, is_hurwitz};

/// A₀ of eq. (27).
pub(crate) fn a0() -> Matrix2<f64> {
    Matrix2::new(0.0, 1.0, 0.0, 0.0)
}

/// C₀ = C = [1, 0] of eqs. (25) and (27).
pub(crate) fn c0() -> RowVector2<f64> {
    RowVector2::new(1.0, 0.0)
}

/// B = [0; 1] of eq. (17).
pub(crate) fn b() -> Matrix2x1<f64> {
    Matrix2x1::new(0.0, 1.0)
}

/// The GSTA matrix A = [[−k₁, 1], [−k₂, 0]] of eq. (17), built as A₀ − K₀C₀ (eq. 26).
pub fn gsta_matrix(k1: f64, k2: f64) -> Matrix2<f64> {
    a0() - Vector2::new(k1, k2) * c0()
}

/// Checks GSTA gains against Remark 2: without disturbance the loop converges iff A of
/// eq. (17) is Hurwitz, i.e. k₁ > 0 and k₂ > 0 (its characteristic polynomial is
/// s² + k₁s + k₂). Returns the eigenvalues of A when it is Hurwitz, an error naming them when not.
pub fn check_gsta_hurwitz(k1: f64, k2: f64) -> Result<[Complex<f64>; 2], GainsError> {
    finite("k1", k1)?;
    finite("k2", k2)?;
    let eigenvalues = eigenvalues_2x2(&gsta_matrix(k1, k2));
    if is_hurwitz(&eigenvalues) {
        Ok(eigenvalues)
    } else {
        Err(GainsError::NotHurwitz {
            what: "GSTA matrix A of eq. (17)",
            eigenvalues: eigenvalues.to_vec(),
        })
    }
}

/// W(K₀, P | ᾱ, L) of eq. (32) as a function of (P, Y = PK₀):
/// W = [[A₀ᵀP + PA₀ − C₀ᵀYᵀ − YC₀ + ᾱP + L²CᵀC, PB], [BᵀP, −1]].
/// Affine in (P, Y). `lipschitz_l` is L of eq. (25), `alpha` is ᾱ of eqs. (28)–(30).
pub fn gsta_lmi_w(
    p: &Matrix2<f64>,
    y: &Vector2<f64>,
    lipschitz_l: f64,
    alpha: f64,
) -> Matrix3<f64> {
    let c = c0();
    let w11 = a0().transpose() * p + p * a0() - c.transpose() * y.transpose() - y * c
        + alpha * p
        + lipschitz_l * lipschitz_l * c.transpose() * c;
    let pb = p * b();
    let mut w = Matrix3::zeros();
    w.fixed_view_mut::<2, 2>(0, 0).copy_from(&w11);
    w.fixed_view_mut::<2, 1>(0, 2).copy_from(&pb);
    w.fixed_view_mut::<1, 2>(2, 0).copy_from(&pb.transpose());
    w[(2, 2)] = -1.0;
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn a_is_a0_minus_k0_c0() {
        assert_eq!(gsta_matrix(3.0, 2.0), Matrix2::new(-3.0, 1.0, -2.0, 0.0));
    }

    #[test]
    fn w_matches_the_entrywise_form_of_design_section_4() {
        let (p11, p12, p22, y1, y2, l, a) = (3.0, -0.7, 1.3, 5.0, 2.0, 10.0, 0.5);
        let w = gsta_lmi_w(
            &Matrix2::new(p11, p12, p12, p22),
            &Vector2::new(y1, y2),
            l,
            a,
        );
        let expected = Matrix3::new(
            -2.0 * y1 + a * p11 + l * l,
            p11 - y2 + a * p12,
            p12,
            p11 - y2 + a * p12,
            2.0 * p12 + a * p22,
            p22,
            p12,
            p22,
            -1.0,
        );
        assert_eq!(w, expected);
    }

    #[test]
    fn hurwitz_check_follows_remark_2() {
        let eigs = check_gsta_hurwitz(3.0, 2.0).expect("k1, k2 > 0");
        // s² + 3s + 2 = (s + 1)(s + 2)
        assert_relative_eq!(eigs[0].re, -1.0, epsilon = 1e-12);
        assert_relative_eq!(eigs[1].re, -2.0, epsilon = 1e-12);
        // Complex pair for k₁² < 4k₂: s² + 2s + 5 has roots −1 ± 2i.
        let eigs = check_gsta_hurwitz(2.0, 5.0).expect("k1, k2 > 0");
        assert_relative_eq!(eigs[0].re, -1.0, epsilon = 1e-12);
        assert_relative_eq!(eigs[0].im, 2.0, epsilon = 1e-12);
        for (k1, k2) in [
            (-1.0, 2.0),
            (1.0, -2.0),
            (0.0, 1.0),
            (1.0, 0.0),
            (-2.0, -1.0),
        ] {
            assert!(
                matches!(
                    check_gsta_hurwitz(k1, k2),
                    Err(GainsError::NotHurwitz { .. })
                ),
                "({k1}, {k2}) accepted"
            );
        }
        assert!(matches!(
            check_gsta_hurwitz(f64::NAN, 1.0),
            Err(GainsError::NotFinite { name: "k1", .. })
        ));
    }
}

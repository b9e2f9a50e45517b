//! Ultimate bound of the block-backstepping controller (paper §3.2, eqs. 45–54).
//!
//! With the control law (34) and a disturbance ω(t), the tracking errors e₁ = x_d − x and
//! e₂ = ẋ − ẋ_d − Γe₁ obey ė₁ = −Γe₁ − e₂, ė₂ = e₁ − Υe₂ + ω (eq. 45). Γ and Υ are diagonal,
//! so the 12-state system (46) splits into six 2-state systems, one per axis:
//!
//! d/dt [e₁; e₂] = A [e₁; e₂] + B ω,  A = [[−γ, −1], [1, −υ]],  B = [0; 1]  (eqs. 46–47).
//!
//! For Hurwitz A and any Q ≻ 0, the Lyapunov equation AᵀP + PA = −Q has a solution P ≻ 0, and
//! V = eᵀPe (eq. 48) gives V̇ ≤ −λ_min(Q)‖e‖² + 2‖PB‖‖e‖δ when |ω| ≤ δ (eqs. 49–52; eq. 50
//! prints +eᵀQe, read −eᵀQe). So V decreases whenever ‖e‖ > μ = 2‖PB‖δ/λ_min(Q) (eq. 54).
//!
//! # The choice of Q
//!
//! The paper leaves Q free. We take **Q = I** by default: λ_min(Q) = 1, so μ = 2‖PB‖δ, and
//! the bound is the same in every direction of the error plane. Any other Q can be passed to
//! [`bbsc_ultimate_bound_with_q`]. One alternative worth knowing: Q = diag(γ, υ) makes
//! P = ½I exactly (the skew part of A cancels; this is the
//! paper's own V₂ = ½‖e‖² of eq. 42), and then μ = δ/min(γ, υ). For the depth gains of
//! Table 2 (γ = 5, υ = 4) the two choices give 0.2487δ (Q = I) and 0.25δ (Q = diag(γ, υ)).
//!
//! # What μ bounds
//!
//! Eq. (53) states ‖e‖ ≤ μ after a long time. Strictly, V̇ < 0 outside the ball ‖e‖ ≤ μ, so the
//! errors end up in the smallest level set of V that contains that ball, whose radius is
//! μ·√(λ_max(P)/λ_min(P)) (Khalil, *Nonlinear Systems*, Thm. 4.18). We report both:
//! [`BbscBound::mu`] (eq. 54, as in the paper) and [`BbscBound::level_set_bound`].
//!
//! Units (SI): γ and υ in 1/s; e₁ in m (or rad), e₂ in m/s (or rad/s); ω and δ in m/s² (or
//! rad/s²) along the axis. ‖e‖ mixes the two error components, so μ is in the units of e₁ only
//! after the paper's implicit time scaling (the "1" couplings of A carry 1/s).

use nalgebra::{Complex, DMatrix, Matrix2, Vector2};

use crate::GainsError;
use crate::error::{finite, non_negative};
use crate::linalg::{eigenvalues_2x2, is_hurwitz, solve_lyapunov, symmetric_eigenvalues};

/// The per-axis closed-loop matrix A = [[−γ, −1], [1, −υ]] of eq. (46).
pub fn bbsc_matrix(gamma: f64, upsilon: f64) -> Matrix2<f64> {
    Matrix2::new(-gamma, -1.0, 1.0, -upsilon)
}

/// Everything eq. (54) needs for one axis, and the bound.
#[derive(Debug, Clone, PartialEq)]
pub struct BbscBound {
    /// γ, the gain of Γ on this axis (1/s).
    pub gamma: f64,
    /// υ, the gain of Υ on this axis (1/s).
    pub upsilon: f64,
    /// δ, the bound |ω(t)| ≤ δ of the disturbance on this axis.
    pub delta: f64,
    /// A of eq. (46).
    pub a: Matrix2<f64>,
    /// Eigenvalues of A: −(γ + υ)/2 ± √((γ − υ)²/4 − 1); all real parts are < 0 (A is Hurwitz).
    pub eigenvalues: [Complex<f64>; 2],
    /// Q of the Lyapunov equation.
    pub q: Matrix2<f64>,
    /// P solving AᵀP + PA = −Q.
    pub p: Matrix2<f64>,
    /// ‖AᵀP + PA + Q‖_F, recomputed from P (≈ 1e-16 relative).
    pub lyapunov_residual: f64,
    /// λ_min(P) > 0.
    pub min_eig_p: f64,
    /// λ_max(P).
    pub max_eig_p: f64,
    /// λ_min(Q), written λ_mQ in the paper.
    pub min_eig_q: f64,
    /// ‖PB‖₂ with B = [0; 1].
    pub pb_norm: f64,
    /// μ = 2‖PB‖δ/λ_min(Q) of eq. (54): V̇ < 0 whenever ‖e‖ > μ.
    pub mu: f64,
    /// μ·√(λ_max(P)/λ_min(P)): the radius of the smallest level set of V containing the ball
    /// ‖e‖ ≤ μ, which the errors enter and do not leave.
    pub level_set_bound: f64,
}

/// Ultimate bound (eq. 54) of one BBSC axis with Q = I (see the module docs for that choice).
/// `gamma` = γ and `upsilon` = υ are the axis' entries of Γ and Υ (eq. 34), `delta` = δ ≥ 0
/// bounds the disturbance |ω(t)| of eq. (45). Errors if an input is not finite, δ < 0, or A is
/// not Hurwitz (then no P ≻ 0 exists and there is no bound).
pub fn bbsc_ultimate_bound(gamma: f64, upsilon: f64, delta: f64) -> Result<BbscBound, GainsError> {
    bbsc_ultimate_bound_with_q(gamma, upsilon, delta, &Matrix2::identity())
}

/// [`bbsc_ultimate_bound`] with an explicit Q = Qᵀ ≻ 0.
pub fn bbsc_ultimate_bound_with_q(
    gamma: f64,
    upsilon: f64,
    delta: f64,
    q: &Matrix2<f64>,
) -> Result<BbscBound, GainsError> {
    finite("gamma", gamma)?;
    finite("upsilon", upsilon)?;
    non_negative("delta", delta)?;
    let q_dyn = DMatrix::from_column_slice(2, 2, q.as_slice());
    let q_eigs = symmetric_eigenvalues(&q_dyn);
    if !q.iter().all(|v| v.is_finite()) || (q - q.transpose()).norm() > 0.0 || q_eigs[0] <= 0.0 {
        return Err(GainsError::OutOfRange {
            name: "Q",
            expected: "symmetric positive definite",
            value: q_eigs[0],
        });
    }
    let a = bbsc_matrix(gamma, upsilon);
    let eigenvalues = eigenvalues_2x2(&a);
    if !is_hurwitz(&eigenvalues) {
        return Err(GainsError::NotHurwitz {
            what: "BBSC matrix A of eq. (46)",
            eigenvalues: eigenvalues.to_vec(),
        });
    }
    let a_dyn = DMatrix::from_column_slice(2, 2, a.as_slice());
    let p_dyn = solve_lyapunov(&a_dyn, &q_dyn)?;
    let p = Matrix2::from_column_slice(p_dyn.as_slice());
    let lyapunov_residual = (a.transpose() * p + p * a + q).norm();
    let p_eigs = symmetric_eigenvalues(&p_dyn);
    let pb_norm = (p * Vector2::new(0.0, 1.0)).norm();
    let mu = 2.0 * pb_norm * delta / q_eigs[0];
    Ok(BbscBound {
        gamma,
        upsilon,
        delta,
        a,
        eigenvalues,
        q: *q,
        p,
        lyapunov_residual,
        min_eig_p: p_eigs[0],
        max_eig_p: p_eigs[1],
        min_eig_q: q_eigs[0],
        pb_norm,
        mu,
        level_set_bound: mu * (p_eigs[1] / p_eigs[0]).sqrt(),
    })
}

/// The bound of the whole diagonal system (46), e.g. 6-DOF with Γ = diag(γᵢ), Υ = diag(υᵢ)
/// and Q = I. Because Γ and Υ are diagonal the state splits into independent (e₁ᵢ, e₂ᵢ) pairs:
/// P is block diagonal (after reordering) with the per-axis P of [`bbsc_ultimate_bound`], the
/// columns of PB are orthogonal, and ‖PB‖₂ = maxᵢ ‖PᵢB‖. So with ‖ω(t)‖ ≤ δ (Euclidean norm
/// over the axes), μ = 2 maxᵢ‖PᵢB‖ δ.
#[derive(Debug, Clone, PartialEq)]
pub struct BbscDiagonalBound {
    /// One entry per axis, each computed with the same δ.
    pub axes: Vec<BbscBound>,
    /// ‖PB‖₂ of the full system.
    pub pb_norm: f64,
    /// μ of eq. (54) for the full system.
    pub mu: f64,
}

/// [`BbscDiagonalBound`] for the gains `gammas[i]`, `upsilons[i]` (same length, e.g. 6) and a
/// disturbance bound ‖ω‖ ≤ `delta`.
pub fn bbsc_ultimate_bound_diagonal(
    gammas: &[f64],
    upsilons: &[f64],
    delta: f64,
) -> Result<BbscDiagonalBound, GainsError> {
    if gammas.len() != upsilons.len() || gammas.is_empty() {
        return Err(GainsError::OutOfRange {
            name: "number of axes",
            expected: "the same non-zero count of gamma and upsilon values",
            value: gammas.len() as f64,
        });
    }
    let axes = gammas
        .iter()
        .zip(upsilons)
        .map(|(&g, &u)| bbsc_ultimate_bound(g, u, delta))
        .collect::<Result<Vec<_>, _>>()?;
    let pb_norm = axes.iter().map(|axis| axis.pb_norm).fold(0.0, f64::max);
    Ok(BbscDiagonalBound {
        mu: 2.0 * pb_norm * delta,
        pb_norm,
        axes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Hand computation for Q = I. With P = [[a, b], [b, c]], AᵀP + PA = −I reads
    /// −2γa + 2b = −1, −2b − 2υc = −1, c − a − (γ + υ)b = 0, so
    /// b = (γ − υ)/(2(γ + υ)(1 + γυ)), a = (1 + 2b)/(2γ), c = (1 − 2b)/(2υ).
    /// Table 2's depth gains γ = 5, υ = 4: b = 1/378, a = 38/378, c = 47/378,
    /// ‖PB‖ = √(b² + c²) = √2210/378, μ = 2√2210/378·δ.
    #[test]
    fn mu_matches_the_hand_computed_depth_axis_of_table_2() {
        let bound = bbsc_ultimate_bound(5.0, 4.0, 0.3).expect("Hurwitz");
        assert_relative_eq!(bound.p[(0, 0)], 38.0 / 378.0, epsilon = 1e-14);
        assert_relative_eq!(bound.p[(0, 1)], 1.0 / 378.0, epsilon = 1e-14);
        assert_relative_eq!(bound.p[(1, 1)], 47.0 / 378.0, epsilon = 1e-14);
        assert_relative_eq!(bound.pb_norm, 2210f64.sqrt() / 378.0, epsilon = 1e-14);
        assert_relative_eq!(
            bound.mu,
            2.0 * 2210f64.sqrt() / 378.0 * 0.3,
            epsilon = 1e-14
        );
        assert!((bound.mu - 0.074_620).abs() < 1e-6, "mu = {}", bound.mu);
        assert!(bound.level_set_bound >= bound.mu);
        // Eigenvalues −4.5 ± i√0.75.
        assert_relative_eq!(bound.eigenvalues[0].re, -4.5, epsilon = 1e-12);
        assert_relative_eq!(bound.eigenvalues[0].im, 0.75f64.sqrt(), epsilon = 1e-12);
        assert_relative_eq!(bound.eigenvalues[1].im, -(0.75f64.sqrt()), epsilon = 1e-12);
    }

    #[test]
    fn lyapunov_residual_is_zero_and_p_is_positive_definite() {
        for (g, u) in [
            (7.0, 2.0),
            (10.0, 2.0),
            (8.0, 4.0),
            (0.1, 30.0),
            (-0.5, 1.0),
        ] {
            let bound = bbsc_ultimate_bound(g, u, 1.0).expect("Hurwitz");
            let residual = bound.a.transpose() * bound.p + bound.p * bound.a + bound.q;
            assert!(residual.norm() < 1e-12, "γ={g} υ={u}: residual {residual}");
            assert_relative_eq!(bound.lyapunov_residual, residual.norm(), epsilon = 1e-15);
            assert!(bound.min_eig_p > 0.0, "γ={g} υ={u}: P = {}", bound.p);
        }
    }

    #[test]
    fn equal_gains_give_the_closed_form() {
        // γ = υ = g: A = −gI + skew, so P = I/(2g) and μ = δ/g.
        let bound = bbsc_ultimate_bound(4.0, 4.0, 2.0).expect("Hurwitz");
        assert_relative_eq!(bound.p, Matrix2::identity() / 8.0, epsilon = 1e-14);
        assert_relative_eq!(bound.mu, 0.5, epsilon = 1e-14);
        assert_relative_eq!(bound.level_set_bound, 0.5, epsilon = 1e-12);
    }

    #[test]
    fn q_diag_gamma_upsilon_gives_the_papers_own_lyapunov_function() {
        // Q = diag(γ, υ) ⇒ P = ½I (eq. 42) and μ = δ/min(γ, υ).
        let bound = bbsc_ultimate_bound_with_q(5.0, 4.0, 1.0, &Matrix2::new(5.0, 0.0, 0.0, 4.0))
            .expect("Hurwitz");
        assert_relative_eq!(bound.p, Matrix2::identity() * 0.5, epsilon = 1e-14);
        assert_relative_eq!(bound.mu, 0.25, epsilon = 1e-14);
    }

    #[test]
    fn larger_gains_lower_the_bound() {
        let low = bbsc_ultimate_bound(2.0, 2.0, 1.0).expect("Hurwitz").mu;
        let high = bbsc_ultimate_bound(8.0, 8.0, 1.0).expect("Hurwitz").mu;
        assert!(high < low, "{high} >= {low}");
        assert_eq!(bbsc_ultimate_bound(5.0, 4.0, 0.0).expect("Hurwitz").mu, 0.0);
    }

    #[test]
    fn non_hurwitz_gains_and_bad_input_are_rejected() {
        // tr A = −(γ + υ) = 0.5 > 0.
        let err = bbsc_ultimate_bound(-1.0, 0.5, 1.0).expect_err("not Hurwitz");
        assert!(matches!(err, GainsError::NotHurwitz { .. }), "{err}");
        assert!(err.to_string().contains("eq. (46)"));
        // γ = υ = 0: eigenvalues ±i, a centre, not Hurwitz.
        assert!(matches!(
            bbsc_ultimate_bound(0.0, 0.0, 1.0),
            Err(GainsError::NotHurwitz { .. })
        ));
        assert!(matches!(
            bbsc_ultimate_bound(5.0, 4.0, -1.0),
            Err(GainsError::OutOfRange { name: "delta", .. })
        ));
        assert!(matches!(
            bbsc_ultimate_bound(f64::NAN, 4.0, 1.0),
            Err(GainsError::NotFinite { name: "gamma", .. })
        ));
        assert!(matches!(
            bbsc_ultimate_bound_with_q(5.0, 4.0, 1.0, &Matrix2::new(1.0, 0.0, 0.0, -1.0)),
            Err(GainsError::OutOfRange { name: "Q", .. })
        ));
    }

    /// The 6-DOF gains of Table 1 (Γ = diag(7,7,7,10,10,10), Υ = 2I): the per-axis shortcut
    /// must agree with the full 12-state Lyapunov equation of eq. (46).
    #[test]
    fn diagonal_case_matches_the_full_12_state_system() {
        let gammas = [7.0, 7.0, 7.0, 10.0, 10.0, 10.0];
        let upsilons = [2.0; 6];
        let delta = 0.5;
        let diagonal = bbsc_ultimate_bound_diagonal(&gammas, &upsilons, delta).expect("Hurwitz");
        let n = gammas.len();
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        let mut b = DMatrix::zeros(2 * n, n);
        for i in 0..n {
            a[(i, i)] = -gammas[i];
            a[(i, n + i)] = -1.0;
            a[(n + i, i)] = 1.0;
            a[(n + i, n + i)] = -upsilons[i];
            b[(n + i, i)] = 1.0;
        }
        let q = DMatrix::identity(2 * n, 2 * n);
        let p = solve_lyapunov(&a, &q).expect("regular");
        let residual = a.transpose() * &p + &p * &a + &q;
        assert!(residual.norm() < 1e-12);
        let pb_norm = (&p * &b).singular_values().max();
        assert_relative_eq!(diagonal.pb_norm, pb_norm, epsilon = 1e-12);
        assert_relative_eq!(diagonal.mu, 2.0 * pb_norm * delta, epsilon = 1e-12);
        assert_eq!(diagonal.axes.len(), 6);
        assert!(bbsc_ultimate_bound_diagonal(&gammas, &upsilons[..5], delta).is_err());
    }
}

//! GSTA gain design from the LMI (32) of the paper, solved with clarabel.
//!
//! # The problem
//!
//! Find P ≻ 0 and Y = PK₀ with W(P, Y) ⪯ 0 (eq. 32, see [`gsta_lmi_w`]); the gains are
//! K₀ = P⁻¹Y = (k₁, k₂) (eq. 33). The LMI alone has a whole region of solutions and what a
//! solver returns depends on the objective: minimising tr P drives P towards singular and
//! K₀ = P⁻¹Y into the thousands. Large gains cost actuator effort and chattering (the sgn term
//! of φ₂ is multiplied by k₂), so we ask for the *smallest* gains the LMI admits:
//!
//! > minimise ‖K₀‖₂ = ‖P⁻¹Y‖₂ subject to P ≻ 0, W(P, Y) ⪯ −εI.
//!
//! The constraint is an exact LMI in (P, Y); only the objective is not convex. The strict
//! margin ε ([`GstaLmiOptions::w_margin`], by default [`auto_w_margin`]) keeps the returned
//! point feasible after rounding, so that the independent check below passes.
//!
//! # How it is solved (each step is one clarabel SDP)
//!
//! 1. **Normalised start.** Because K₀ = P⁻¹Y, a lower bound P ⪰ μI gives ‖K₀‖ ≤ ‖Y‖/μ; for
//!    fixed μ, minimising ‖Y‖₂ (a second-order cone) over the LMI is convex. W is *not*
//!    homogeneous in (P, Y) (its L² and −1 entries do not scale), so the level μ matters: too
//!    small and P is nearly singular (huge K₀), too large and P's entries grow like μ² until
//!    the solver loses accuracy. We solve on a geometric grid of μ and keep the verified point
//!    with the smallest ‖K₀‖. On its own this lands 2–50 % above the minimum.
//! 2. **Trust-region refinement of ‖K₀‖ itself.** From (P₀, K₀⁰), linearise
//!    P⁻¹Y ≈ P₀⁻¹(Y − (P − P₀)K₀⁰) (first order in P − P₀), and minimise its norm over the
//!    *exact* LMI within the trust region ‖R⁻¹(P − P₀)R⁻ᵀ‖_F ≤ ρ < 1 (P₀ = RRᵀ; this metric
//!    bounds the linearisation error of P⁻¹ and keeps P ≻ 0). A step is accepted only if the
//!    true ‖P⁻¹Y‖ decreases and the point passes the check; ρ then doubles, else it shrinks.
//!    Every iterate is LMI-feasible, so stopping early is always safe.
//!
//! Every candidate is checked independently of the solver with nalgebra: K₀ = P⁻¹Y, W rebuilt
//! from (P, PK₀) by the matrix formula of eq. (32), λ_min(P) > 0, λ_max(W) ≤ 0, A(K₀) Hurwitz
//! ([`GstaLmiPoint::check`]). "≤ 0" is meant for certain: the computed eigenvalues must clear a
//! bound on their own rounding error ([`GstaLmiPoint::w_rounding`]), which matters for large L,
//! where W₁₁ is the difference of two numbers of order L². Only a point that passes is reported
//! feasible.
//!
//! How good is it? W ⪯ 0 is, by the Schur complement on W₃₃ = −1 and the bounded-real lemma,
//! equivalent to A + ᾱ/2·I Hurwitz and |q(jω)| ≥ L for all ω, with q the characteristic
//! polynomial of A + ᾱ/2·I. That gives the exact minimum of ‖K₀‖ in closed form, which the
//! tests use as an oracle. Measured (release build, 25–150 ms and 50–225 SDPs per design):
//! for L ∈ [0.1, 10⁴], ᾱ ∈ [0.01, 20] the design lands within 0.7 % of the exact minimum,
//! within 0.01 % for most of that range, and within 2 % up to L = 10⁵. For example L = 10,
//! ᾱ = 1 gives k₁ ≈ 5.079, k₂ ≈ 12.459, ‖K₀‖ = 13.4548 against the exact 13.4548; L = 1, ᾱ = 1
//! gives (2.000, 2.000). At L = 0 the infimum (ᾱ, ᾱ²/4) is not attained (it needs P singular)
//! and the margin ε keeps the gains 1–2 % above it (more when ᾱ² is comparable to ε).
//!
//! ‖K₀‖₂ weighs k₁ and k₂ equally in the units the caller uses (SI in shoal); the LMI's
//! feasible set itself does not depend on that choice, only which of its points is "smallest".
//!
//! # Feasibility
//!
//! In exact arithmetic the LMI is feasible for every finite L ≥ 0 and ᾱ > 0 (take p₂₂ small,
//! p₁₂ = −(ᾱp₂₂ + p₂₂²), then p₁₁ and y₁ large). It is reported infeasible when the margins make
//! it so (ε ≥ 1 contradicts W₃₃ = −1, and clarabel certifies it), and at the numerical limits:
//! from L ≈ 10⁵ (L² ≈ 10¹⁰ against the fixed −1 entry; ᾱ = 5 already fails at 10⁵, ᾱ ≤ 1
//! passes) clarabel returns infeasibility certificates at every level μ, or points that fail
//! the check. Those are artefacts of floating point, not properties of the LMI, but they are
//! reported as what the solver said, never turned into gains.

use clarabel::solver::SolverStatus;
use nalgebra::{Complex, DMatrix, DVector, Matrix2, Matrix3, Vector2};

use crate::GainsError;
use crate::conic::ConicProgram;
use crate::error::{finite, non_negative, positive};
use crate::gsta::{gsta_lmi_w, gsta_matrix};
use crate::linalg::{eigenvalues_2x2, is_hurwitz, symmetric_eigenvalues};

/// Tuning of [`gsta_gains_lmi_with`]. The defaults suit L from 0 to about 10⁵.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GstaLmiOptions {
    /// ε in W ⪯ −εI, a strict margin so the returned point survives rounding. Dimensionless:
    /// W₃₃ = −1 fixes the scale, and ε ≥ 1 makes the LMI infeasible. `None` (the default)
    /// picks [`auto_w_margin`]: 10⁻⁶, raised for large L to stay clear of the rounding in W.
    pub w_margin: Option<f64>,
    /// Smallest normalisation level μ (P ⪰ μI) of the starting grid.
    pub mu_min: f64,
    /// Largest normalisation level μ of the starting grid.
    pub mu_max: f64,
    /// Ratio between consecutive grid levels (> 1).
    pub mu_grid_ratio: f64,
    /// Most trust-region refinement SDPs; 0 keeps the best grid point.
    pub refine_iterations: usize,
}

impl Default for GstaLmiOptions {
    fn default() -> Self {
        Self {
            w_margin: None,
            mu_min: 1e-4,
            mu_max: 1e3,
            mu_grid_ratio: 2.0,
            refine_iterations: 200,
        }
    }
}

impl GstaLmiOptions {
    fn validate(&self) -> Result<(), GainsError> {
        if let Some(margin) = self.w_margin {
            non_negative("w_margin", margin)?;
        }
        positive("mu_min", self.mu_min)?;
        positive("mu_max", self.mu_max)?;
        if self.mu_max < self.mu_min {
            return Err(GainsError::OutOfRange {
                name: "mu_max",
                expected: ">= mu_min",
                value: self.mu_max,
            });
        }
        if finite("mu_grid_ratio", self.mu_grid_ratio)? <= 1.0 {
            return Err(GainsError::OutOfRange {
                name: "mu_grid_ratio",
                expected: "> 1",
                value: self.mu_grid_ratio,
            });
        }
        Ok(())
    }
}

/// How the LMI design ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LmiStatus {
    /// Clarabel solved it and the point passed the independent nalgebra check.
    Verified,
    /// No level gave a solution and clarabel certified primal infeasibility at one or more of
    /// them (see [`GstaLmiSolution::solver_summary`] for the rest).
    PrimalInfeasible,
    /// No level gave a solution and clarabel certified dual infeasibility (an unbounded
    /// objective) at one or more of them.
    DualInfeasible,
    /// Clarabel returned points but none passed the independent check (P ≻ 0, W ⪯ 0, A Hurwitz).
    VerificationFailed,
    /// Clarabel stopped without a solution or a certificate (e.g. `MaxIterations`), or could not
    /// be set up; the text says which.
    SolverFailed(String),
}

impl std::fmt::Display for LmiStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Verified => f.write_str("verified"),
            Self::PrimalInfeasible => f.write_str("primal infeasible"),
            Self::DualInfeasible => f.write_str("dual infeasible"),
            Self::VerificationFailed => f.write_str("verification failed"),
            Self::SolverFailed(why) => write!(f, "solver failed ({why})"),
        }
    }
}

/// One point of the LMI (32) with its independent check.
#[derive(Debug, Clone, PartialEq)]
pub struct GstaLmiPoint {
    /// k₁ of eq. (17), the gain on φ₁(σ) in the GSTA law.
    pub k1: f64,
    /// k₂ of eq. (17), the gain on ∫φ₂(σ).
    pub k2: f64,
    /// The Lyapunov matrix P of eq. (18).
    pub p: Matrix2<f64>,
    /// Y = PK₀ (eq. 31) as the solver returned it.
    pub y: Vector2<f64>,
    /// λ_min(P), recomputed by nalgebra.
    pub min_eig_p: f64,
    /// λ_max(W(P, Y = PK₀)), recomputed by nalgebra from P and K₀; ≤ 0 when verified.
    pub max_eig_w: f64,
    /// A bound on the floating-point error of `max_eig_w`: 16·ε_mach times the Frobenius norm
    /// of the entrywise sum of |terms| that make up W (including |P||K₀| for Y = PK₀), which
    /// covers forming W and the symmetric eigensolver. Verified means
    /// `max_eig_w ≤ −w_rounding`: W ⪯ 0 holds for certain, not by a rounding accident.
    pub w_rounding: f64,
    /// The same for `min_eig_p`: 16·ε_mach·‖P‖_F. Verified means `min_eig_p > p_rounding`.
    pub p_rounding: f64,
    /// Eigenvalues of A(K₀) of eq. (17).
    pub eigenvalues_a: [Complex<f64>; 2],
}

impl GstaLmiPoint {
    /// Checks a point independently of any solver: K₀ = P⁻¹Y, then W is rebuilt from
    /// (P, PK₀) and the eigenvalues of P, W and A(K₀) are computed by nalgebra.
    /// `None` when P is singular or K₀ is not finite (nothing to check).
    pub fn check(p: &Matrix2<f64>, y: &Vector2<f64>, lipschitz_l: f64, alpha: f64) -> Option<Self> {
        let k0 = p.try_inverse()? * y;
        if !(k0[0].is_finite() && k0[1].is_finite()) {
            return None;
        }
        let w = gsta_lmi_w(p, &(p * k0), lipschitz_l, alpha);
        let w_eigs = symmetric_eigenvalues(&DMatrix::from_column_slice(3, 3, w.as_slice()));
        let p_eigs = symmetric_eigenvalues(&DMatrix::from_column_slice(2, 2, p.as_slice()));
        // |terms| of W: with |P| and |K₀| entrywise, |Y| ≤ |P||K₀|, and the −1.
        let p_abs = p.abs();
        let y_abs = p_abs * k0.abs();
        let mut terms = gsta_lmi_w_terms(&p_abs, &y_abs, lipschitz_l, alpha);
        terms[(2, 2)] = 1.0;
        Some(Self {
            k1: k0[0],
            k2: k0[1],
            p: *p,
            y: *y,
            min_eig_p: p_eigs[0],
            max_eig_w: w_eigs[w_eigs.len() - 1],
            w_rounding: 16.0 * f64::EPSILON * terms.norm(),
            p_rounding: 16.0 * f64::EPSILON * p.norm(),
            eigenvalues_a: eigenvalues_2x2(&gsta_matrix(k0[0], k0[1])),
        })
    }

    /// True when the point satisfies the LMI: P ≻ 0, W ⪯ 0, A Hurwitz, everything finite.
    pub fn is_verified(&self) -> bool {
        self.p.iter().all(|v| v.is_finite())
            && self.min_eig_p.is_finite()
            && self.max_eig_w.is_finite()
            && self.min_eig_p > self.p_rounding
            && self.max_eig_w <= -self.w_rounding
            && is_hurwitz(&self.eigenvalues_a)
    }

    /// ‖K₀‖₂, the quantity the design minimises.
    pub fn gain_norm(&self) -> f64 {
        self.k1.hypot(self.k2)
    }

    fn k0(&self) -> Vector2<f64> {
        Vector2::new(self.k1, self.k2)
    }
}

/// Result of the GSTA gain design. Infeasibility is an outcome, not an error.
#[derive(Debug, Clone, PartialEq)]
pub struct GstaLmiSolution {
    /// L of eq. (25) the design was made for.
    pub lipschitz_l: f64,
    /// ᾱ of eqs. (28)–(30).
    pub alpha: f64,
    /// True iff `status == LmiStatus::Verified`; then `point` holds the gains.
    pub feasible: bool,
    /// How the design ended.
    pub status: LmiStatus,
    /// The verified point when feasible; otherwise the candidate closest to feasibility (smallest
    /// λ_max(W)) if the solver returned any, for diagnosis.
    pub point: Option<GstaLmiPoint>,
    /// How many SDPs were solved.
    pub sdp_solves: usize,
    /// Clarabel's statuses over all solves, e.g. "23× Solved, 1× MaxIterations".
    pub solver_summary: String,
}

impl GstaLmiSolution {
    /// The verified point, if any.
    pub fn verified(&self) -> Option<&GstaLmiPoint> {
        self.point.as_ref().filter(|_| self.feasible)
    }
}

/// Designs the GSTA gains (k₁, k₂) from the LMI (32) with default options; see the module docs
/// for the objective. `lipschitz_l` is L ≥ 0 of the sector condition (25) (the bound of the
/// transformed perturbation, |ρ| ≤ L|φ₁(s₁)|); `alpha` is the chosen ᾱ > 0 of eqs. (28)–(30),
/// the decay rate the Lyapunov function V = χᵀPχ is asked to have.
pub fn gsta_gains_lmi(lipschitz_l: f64, alpha: f64) -> Result<GstaLmiSolution, GainsError> {
    gsta_gains_lmi_with(lipschitz_l, alpha, &GstaLmiOptions::default())
}

/// [`gsta_gains_lmi`] with explicit options.
pub fn gsta_gains_lmi_with(
    lipschitz_l: f64,
    alpha: f64,
    options: &GstaLmiOptions,
) -> Result<GstaLmiSolution, GainsError> {
    non_negative("L (lipschitz)", lipschitz_l)?;
    positive("alpha", alpha)?;
    if !(lipschitz_l * lipschitz_l).is_finite() {
        return Err(GainsError::OutOfRange {
            name: "L (lipschitz)",
            expected: "small enough that L² is finite",
            value: lipschitz_l,
        });
    }
    options.validate()?;
    let w_margin = options
        .w_margin
        .unwrap_or_else(|| auto_w_margin(lipschitz_l));
    let mut design = Design::new(lipschitz_l, alpha, w_margin);
    for mu in geometric_grid(options.mu_min, options.mu_max, options.mu_grid_ratio) {
        design.normalised_start(mu);
    }
    design.refine(options.refine_iterations);
    Ok(design.finish())
}

/// The default margin ε of W ⪯ −εI for a given L: max(10⁻⁶, 10⁻¹²·L²), at most ½.
///
/// W has entries of order L² (and y₁ ≈ L²/2 cancels L² in W₁₁), so its computed largest
/// eigenvalue carries a rounding error of roughly 10⁻¹⁴·L² (see
/// [`GstaLmiPoint::w_rounding`]). A fixed ε would drown in it from L ≈ 10⁴ on; 10⁻¹²·L² keeps
/// a factor of about 100 above it. The cap ½ < 1 keeps the LMI feasible (W₃₃ = −1), so beyond
/// L ≈ 7·10⁵ the check fails and the design says so.
pub fn auto_w_margin(lipschitz_l: f64) -> f64 {
    (1e-12 * lipschitz_l * lipschitz_l).clamp(1e-6, 0.5)
}

/// Bookkeeping of one design run: every SDP goes through here.
struct Design {
    lipschitz_l: f64,
    alpha: f64,
    w_margin: f64,
    best_verified: Option<GstaLmiPoint>,
    best_candidate: Option<GstaLmiPoint>,
    statuses: Vec<SolverStatus>,
    setup_error: Option<String>,
}

impl Design {
    fn new(lipschitz_l: f64, alpha: f64, w_margin: f64) -> Self {
        Self {
            lipschitz_l,
            alpha,
            w_margin,
            best_verified: None,
            best_candidate: None,
            statuses: Vec::new(),
            setup_error: None,
        }
    }

    /// `program` with the LMI itself, −W(P, Y) − εI ⪰ 0, in the variables
    /// x = [p₁₁, p₁₂, p₂₂, y₁, y₂, t], objective t.
    fn lmi_program(&self) -> ConicProgram {
        let (l, alpha, eps) = (self.lipschitz_l, self.alpha, self.w_margin);
        let mut program = ConicProgram::minimise(vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        program.psd(3, move |x| {
            let slack = -gsta_lmi_w(&p_of(x), &y_of(x), l, alpha) - eps * Matrix3::identity();
            DMatrix::from_column_slice(3, 3, slack.as_slice())
        });
        program
    }

    /// Solves `program`, checks the point, records everything. Returns the checked point.
    fn solve(&mut self, program: &ConicProgram) -> Option<GstaLmiPoint> {
        let outcome = match program.solve() {
            Ok(outcome) => outcome,
            Err(why) => {
                self.setup_error = Some(why);
                return None;
            }
        };
        self.statuses.push(outcome.status);
        if !matches!(
            outcome.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            return None;
        }
        let point = GstaLmiPoint::check(
            &p_of(&outcome.x),
            &y_of(&outcome.x),
            self.lipschitz_l,
            self.alpha,
        )?;
        if point.is_verified() {
            if self
                .best_verified
                .as_ref()
                .is_none_or(|best| point.gain_norm() < best.gain_norm())
            {
                self.best_verified = Some(point.clone());
            }
        } else if point.max_eig_w.is_finite()
            && self
                .best_candidate
                .as_ref()
                .is_none_or(|best| point.max_eig_w < best.max_eig_w)
        {
            self.best_candidate = Some(point.clone());
        }
        Some(point)
    }

    /// Step 1 at level μ: minimise t ≥ ‖Y‖₂ subject to the LMI and P − μI ⪰ 0.
    fn normalised_start(&mut self, mu: f64) {
        let mut program = self.lmi_program();
        program.psd(2, move |x| {
            let shifted = p_of(x) - mu * Matrix2::identity();
            DMatrix::from_column_slice(2, 2, shifted.as_slice())
        });
        program.second_order(3, |x| DVector::from_vec(vec![x[5], x[3], x[4]]));
        self.solve(&program);
    }

    /// Step 2: trust-region refinement of ‖P⁻¹Y‖ from the best verified point.
    fn refine(&mut self, max_iterations: usize) {
        const RHO_MAX: f64 = 0.9;
        const RHO_MIN: f64 = 1e-6;
        let mut rho = 0.5;
        for _ in 0..max_iterations {
            let Some(current) = self.best_verified.clone() else {
                return;
            };
            let Some(program) = self.trust_region_program(&current, rho) else {
                return;
            };
            let improved = self
                .solve(&program)
                .filter(|p| p.is_verified() && p.gain_norm() < current.gain_norm());
            match improved {
                Some(point) => {
                    // `solve` already made it the best verified point.
                    if current.gain_norm() - point.gain_norm() < 1e-9 * current.gain_norm() {
                        return;
                    }
                    rho = (2.0 * rho).min(RHO_MAX);
                }
                None => {
                    rho *= 0.25;
                    if rho < RHO_MIN {
                        return;
                    }
                }
            }
        }
    }

    /// minimise t ≥ ‖P₀⁻¹(Y − (P − P₀)K₀)‖₂ subject to the LMI and
    /// ‖R⁻¹(P − P₀)R⁻ᵀ‖_F ≤ ρ, P₀ = RRᵀ (so P = R(I + Δ)Rᵀ ≻ 0 for ρ < 1).
    fn trust_region_program(&self, current: &GstaLmiPoint, rho: f64) -> Option<ConicProgram> {
        let p0 = current.p;
        let p0_inv = p0.try_inverse()?;
        let r_inv = p0.cholesky()?.l().try_inverse()?;
        let k0 = current.k0();
        let mut program = self.lmi_program();
        program.second_order(3, move |x| {
            let linearised = p0_inv * (y_of(x) - (p_of(x) - p0) * k0);
            DVector::from_vec(vec![x[5], linearised[0], linearised[1]])
        });
        program.second_order(4, move |x| {
            let delta = r_inv * (p_of(x) - p0) * r_inv.transpose();
            DVector::from_vec(vec![
                rho,
                delta[(0, 0)],
                std::f64::consts::SQRT_2 * delta[(0, 1)],
                delta[(1, 1)],
            ])
        });
        Some(program)
    }

    fn finish(self) -> GstaLmiSolution {
        let solver_summary = summarise(&self.statuses);
        let any = |wanted: &[SolverStatus]| self.statuses.iter().any(|s| wanted.contains(s));
        let (status, point) = if let Some(point) = self.best_verified {
            (LmiStatus::Verified, Some(point))
        } else if self.best_candidate.is_some() {
            (LmiStatus::VerificationFailed, self.best_candidate)
        } else if let Some(why) = self.setup_error {
            (LmiStatus::SolverFailed(why), None)
        } else if any(&[
            SolverStatus::PrimalInfeasible,
            SolverStatus::AlmostPrimalInfeasible,
        ]) {
            (LmiStatus::PrimalInfeasible, None)
        } else if any(&[
            SolverStatus::DualInfeasible,
            SolverStatus::AlmostDualInfeasible,
        ]) {
            (LmiStatus::DualInfeasible, None)
        } else {
            (LmiStatus::SolverFailed(solver_summary.clone()), None)
        };
        GstaLmiSolution {
            lipschitz_l: self.lipschitz_l,
            alpha: self.alpha,
            feasible: status == LmiStatus::Verified,
            status,
            point,
            sdp_solves: self.statuses.len(),
            solver_summary,
        }
    }
}

/// Entrywise sum of the magnitudes of the terms of W (eq. 32) for non-negative P and Y:
/// the scale against which rounding in W is measured.
fn gsta_lmi_w_terms(
    p_abs: &Matrix2<f64>,
    y_abs: &Vector2<f64>,
    lipschitz_l: f64,
    alpha: f64,
) -> Matrix3<f64> {
    // gsta_lmi_w is affine; with every input non-negative, evaluating it with the signs of the
    // Y terms flipped (−Y → +Y) and the −1 dropped adds up |terms| entry by entry.
    let mut w = gsta_lmi_w(p_abs, &(-y_abs), lipschitz_l, alpha);
    w[(2, 2)] = 0.0;
    w
}

/// Decision variables of every SDP here: x = [p₁₁, p₁₂, p₂₂, y₁, y₂, t].
fn p_of(x: &[f64]) -> Matrix2<f64> {
    Matrix2::new(x[0], x[1], x[1], x[2])
}

fn y_of(x: &[f64]) -> Vector2<f64> {
    Vector2::new(x[3], x[4])
}

/// "23× Solved, 1× MaxIterations"-style summary, in order of first appearance.
fn summarise(statuses: &[SolverStatus]) -> String {
    let mut counts: Vec<(SolverStatus, usize)> = Vec::new();
    for status in statuses {
        match counts.iter_mut().find(|(s, _)| s == status) {
            Some((_, count)) => *count += 1,
            None => counts.push((*status, 1)),
        }
    }
    if counts.is_empty() {
        return "no solve".to_owned();
    }
    counts
        .iter()
        .map(|(status, count)| format!("{count}× {status:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// μ_min, μ_min·r, μ_min·r², … up to μ_max (at least μ_min).
fn geometric_grid(mu_min: f64, mu_max: f64, ratio: f64) -> Vec<f64> {
    let mut grid = vec![mu_min];
    while let Some(&last) = grid.last() {
        let next = last * ratio;
        if next > mu_max * (1.0 + 1e-12) {
            break;
        }
        grid.push(next);
    }
    grid
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gsta::check_gsta_hurwitz;
    use approx::assert_relative_eq;

    /// Exact oracle, independent of any SDP. By the Schur complement on W₃₃ = −1, W ⪯ 0 iff
    /// (A + ᾱ/2·I)ᵀP + P(A + ᾱ/2·I) + L²CᵀC + PBBᵀP ⪯ 0, and by the bounded-real lemma such a
    /// P ≻ 0 exists iff A + ᾱ/2·I is Hurwitz and |q(jω)| ≥ L for all ω, where
    /// q(s) = s² + b s + c is its characteristic polynomial: b = k₁ − ᾱ, c = k₂ − k₁ᾱ/2 + ᾱ²/4
    /// (C(sI − A)⁻¹B = 1/(s² + k₁s + k₂)). min_ω |q(jω)|² is c² when c ≤ b²/2 and b²c − b⁴/4
    /// otherwise; solving for c gives the smallest admissible k₂ for each k₁ > ᾱ.
    fn exact_min_k2(k1: f64, l: f64, alpha: f64) -> Option<f64> {
        let b = k1 - alpha;
        if b <= 0.0 {
            return None;
        }
        let c = if l <= b * b / 2.0 {
            l
        } else {
            l * l / (b * b) + b * b / 4.0
        };
        Some(c + k1 * alpha / 2.0 - alpha * alpha / 4.0)
    }

    /// Smallest ‖(k₁, k₂)‖ over the exact feasible set, by a fine scan of k₁ (the feasible set
    /// is convex, k₂ ≥ exact_min_k2(k₁), so the scan is reliable).
    fn exact_min_norm(l: f64, alpha: f64) -> f64 {
        let top = alpha + 4.0 * (2.0 * l).sqrt() + 10.0;
        let steps = 200_000;
        (1..=steps)
            .filter_map(|i| {
                let k1 = alpha + (top - alpha) * f64::from(i) / f64::from(steps);
                exact_min_k2(k1, l, alpha).map(|k2| k1.hypot(k2))
            })
            .fold(f64::INFINITY, f64::min)
    }

    fn assert_exactly_feasible(point: &GstaLmiPoint, l: f64, alpha: f64) {
        let k2_min = exact_min_k2(point.k1, l, alpha)
            .unwrap_or_else(|| panic!("k1 = {} <= alpha = {alpha}", point.k1));
        assert!(
            point.k2 >= k2_min * (1.0 - 1e-7),
            "L={l} alpha={alpha}: k2 = {} below the exact bound {k2_min}",
            point.k2
        );
    }

    #[test]
    fn l10_alpha1_is_verified_and_at_the_smallest_gains() {
        let solution = gsta_gains_lmi(10.0, 1.0).expect("valid input");
        assert!(solution.feasible, "{solution:?}");
        assert_eq!(solution.status, LmiStatus::Verified);
        let point = solution.verified().expect("verified point");
        // Redo the check here from the reported numbers only.
        let p_eigs = symmetric_eigenvalues(&DMatrix::from_column_slice(2, 2, point.p.as_slice()));
        assert!(p_eigs[0] > 0.0, "P eigenvalues {p_eigs}");
        let w = gsta_lmi_w(&point.p, &(point.p * point.k0()), 10.0, 1.0);
        let w_eigs = symmetric_eigenvalues(&DMatrix::from_column_slice(3, 3, w.as_slice()));
        assert!(w_eigs[2] <= 0.0, "W eigenvalues {w_eigs}");
        assert_relative_eq!(w_eigs[2], point.max_eig_w, epsilon = 1e-9);
        assert_relative_eq!(point.p * point.k0(), point.y, max_relative = 1e-9);
        check_gsta_hurwitz(point.k1, point.k2).expect("Hurwitz");
        // Feasible by the exact criterion too, and at its minimum norm.
        assert_exactly_feasible(point, 10.0, 1.0);
        let min_norm = exact_min_norm(10.0, 1.0);
        assert!(
            point.gain_norm() <= 1.001 * min_norm,
            "|K0| {} vs exact minimum {min_norm}",
            point.gain_norm()
        );
        assert!(point.k1 > 4.0 && point.k1 < 6.0, "k1 = {}", point.k1);
        assert!(point.k2 > 12.0 && point.k2 < 13.0, "k2 = {}", point.k2);
    }

    #[test]
    fn gains_grow_with_l() {
        let mut previous: Option<GstaLmiPoint> = None;
        for l in [0.5, 2.0, 10.0, 50.0, 200.0] {
            let solution = gsta_gains_lmi(l, 1.0).expect("valid input");
            let point = solution
                .verified()
                .unwrap_or_else(|| panic!("L={l}: {solution:?}"));
            if let Some(prev) = &previous {
                assert!(
                    point.k1 > prev.k1,
                    "k1 {} at L={l} vs {}",
                    point.k1,
                    prev.k1
                );
                assert!(
                    point.k2 > prev.k2,
                    "k2 {} at L={l} vs {}",
                    point.k2,
                    prev.k2
                );
            }
            // The sector condition needs k₂ ≥ L at least (c ≥ L in exact_min_k2).
            assert!(point.k2 >= l, "L={l}: k2 = {}", point.k2);
            previous = Some(point.clone());
        }
    }

    #[test]
    fn near_the_exact_minimum_over_a_grid_of_l_and_alpha() {
        for l in [0.1, 1.0, 10.0, 100.0, 1000.0] {
            for alpha in [0.1, 1.0, 5.0, 20.0] {
                let solution = gsta_gains_lmi(l, alpha).expect("valid input");
                let point = solution
                    .verified()
                    .unwrap_or_else(|| panic!("L={l} alpha={alpha}: {solution:?}"));
                assert_exactly_feasible(point, l, alpha);
                let exact = exact_min_norm(l, alpha);
                assert!(
                    point.gain_norm() <= 1.01 * exact,
                    "L={l} alpha={alpha}: |K0| {} vs exact {exact}",
                    point.gain_norm()
                );
            }
        }
    }

    /// L = 0 (no perturbation) is the limit where the infimum, (k₁, k₂) → (ᾱ, ᾱ²/4), is not
    /// attained: it needs A + ᾱ/2·I marginally stable and P → singular, which the margin ε
    /// forbids. The design stays verified and close to it unless ᾱ² is comparable to ε.
    #[test]
    fn no_perturbation_approaches_the_unattained_infimum() {
        for (alpha, tolerance) in [(1.0, 1.02), (5.0, 1.01), (20.0, 1.01), (0.01, 3.0)] {
            let solution = gsta_gains_lmi(0.0, alpha).expect("valid input");
            let point = solution
                .verified()
                .unwrap_or_else(|| panic!("alpha={alpha}: {solution:?}"));
            assert!(point.k1 > alpha, "k1 = {} must exceed alpha", point.k1);
            let infimum = alpha.hypot(alpha * alpha / 4.0);
            assert!(
                point.gain_norm() <= tolerance * infimum,
                "alpha={alpha}: |K0| {} vs infimum {infimum}",
                point.gain_norm()
            );
        }
    }

    #[test]
    fn refinement_only_lowers_the_gains() {
        let start_only = GstaLmiOptions {
            refine_iterations: 0,
            ..GstaLmiOptions::default()
        };
        for (l, alpha) in [(10.0, 5.0), (1000.0, 0.1)] {
            let coarse = gsta_gains_lmi_with(l, alpha, &start_only).expect("valid input");
            let fine = gsta_gains_lmi(l, alpha).expect("valid input");
            let (coarse, fine) = (
                coarse.verified().expect("start"),
                fine.verified().expect("fine"),
            );
            assert!(
                fine.gain_norm() < coarse.gain_norm(),
                "L={l} alpha={alpha}: {} vs {}",
                fine.gain_norm(),
                coarse.gain_norm()
            );
        }
    }

    #[test]
    fn large_l_is_still_verified_and_near_the_minimum() {
        // W₁₁ = −2y₁ + ᾱp₁₁ + L² cancels numbers of order 10¹⁰ here: the margin grows with L²
        // and the check accounts for rounding, so the result is verified and still modest.
        let solution = gsta_gains_lmi(1e5, 1.0).expect("valid input");
        let point = solution
            .verified()
            .unwrap_or_else(|| panic!("{solution:?}"));
        assert!(point.max_eig_w <= -point.w_rounding);
        assert!(
            point.w_rounding > 1e-9,
            "rounding bound {}",
            point.w_rounding
        );
        assert_exactly_feasible(point, 1e5, 1.0);
        let exact = exact_min_norm(1e5, 1.0);
        assert!(
            point.gain_norm() <= 1.03 * exact,
            "|K0| {} vs exact {exact}",
            point.gain_norm()
        );
    }

    #[test]
    fn the_default_margin_grows_with_l_squared_and_stays_below_one() {
        assert_eq!(auto_w_margin(0.0), 1e-6);
        assert_eq!(auto_w_margin(10.0), 1e-6);
        assert_relative_eq!(auto_w_margin(1e5), 1e-2, max_relative = 1e-12);
        assert_eq!(auto_w_margin(1e8), 0.5);
    }

    #[test]
    fn an_eigenvalue_inside_its_rounding_error_is_not_verified() {
        let solution = gsta_gains_lmi(10.0, 1.0).expect("valid input");
        let mut point = solution.verified().expect("verified").clone();
        assert!(
            point.w_rounding < 1e-9,
            "rounding bound {}",
            point.w_rounding
        );
        point.max_eig_w = -0.5 * point.w_rounding;
        assert!(!point.is_verified(), "max_eig_w < 0 only by rounding");
        point.max_eig_w = -2.0 * point.w_rounding;
        assert!(point.is_verified());
    }

    #[test]
    fn a_margin_of_one_or_more_is_certified_infeasible() {
        // W₃₃ = −1, so W ⪯ −εI is impossible for ε > 1: clarabel must certify it.
        let options = GstaLmiOptions {
            w_margin: Some(1.5),
            ..GstaLmiOptions::default()
        };
        let solution = gsta_gains_lmi_with(10.0, 1.0, &options).expect("valid input");
        assert!(!solution.feasible);
        assert_eq!(solution.status, LmiStatus::PrimalInfeasible);
        assert!(solution.point.is_none());
        assert!(solution.verified().is_none());
        assert!(
            solution.solver_summary.contains("PrimalInfeasible"),
            "{}",
            solution.solver_summary
        );
    }

    #[test]
    fn huge_l_is_reported_not_garbage() {
        // L = 1e9 (L² = 1e18) is beyond what the solver resolves at any tried level of P: the
        // design must say so rather than return unverified numbers as gains.
        let solution = gsta_gains_lmi(1e9, 1.0).expect("valid input");
        assert!(!solution.feasible, "{solution:?}");
        assert_ne!(solution.status, LmiStatus::Verified);
        if let Some(point) = &solution.point {
            assert!(!point.is_verified());
        }
    }

    #[test]
    fn a_point_that_violates_w_fails_the_check() {
        // Tiny gains cannot dominate L = 10: W has a positive eigenvalue.
        let p = Matrix2::new(2.0, -0.5, -0.5, 1.0);
        let k0 = Vector2::new(0.5, 0.5);
        let point = GstaLmiPoint::check(&p, &(p * k0), 10.0, 1.0).expect("P invertible");
        assert_relative_eq!(point.k1, 0.5, epsilon = 1e-12);
        assert!(point.max_eig_w > 0.0);
        assert!(!point.is_verified());
        // A singular P has nothing to check.
        assert!(GstaLmiPoint::check(&Matrix2::zeros(), &k0, 10.0, 1.0).is_none());
    }

    #[test]
    fn invalid_inputs_are_errors() {
        assert!(matches!(
            gsta_gains_lmi(f64::NAN, 1.0),
            Err(GainsError::NotFinite { .. })
        ));
        assert!(matches!(
            gsta_gains_lmi(-1.0, 1.0),
            Err(GainsError::OutOfRange { .. })
        ));
        assert!(matches!(
            gsta_gains_lmi(10.0, 0.0),
            Err(GainsError::OutOfRange { name: "alpha", .. })
        ));
        assert!(matches!(
            gsta_gains_lmi(10.0, -1.0),
            Err(GainsError::OutOfRange { name: "alpha", .. })
        ));
        assert!(matches!(
            gsta_gains_lmi(10.0, f64::INFINITY),
            Err(GainsError::NotFinite { name: "alpha", .. })
        ));
        assert!(matches!(
            gsta_gains_lmi(1e200, 1.0),
            Err(GainsError::OutOfRange { .. })
        ));
        let bad_ratio = GstaLmiOptions {
            mu_grid_ratio: 1.0,
            ..GstaLmiOptions::default()
        };
        assert!(gsta_gains_lmi_with(1.0, 1.0, &bad_ratio).is_err());
        let bad_range = GstaLmiOptions {
            mu_min: 10.0,
            mu_max: 1.0,
            ..GstaLmiOptions::default()
        };
        assert!(gsta_gains_lmi_with(1.0, 1.0, &bad_range).is_err());
    }

    #[test]
    fn grid_and_summary_helpers() {
        let grid = geometric_grid(1.0, 8.0, 2.0);
        assert_eq!(grid, vec![1.0, 2.0, 4.0, 8.0]);
        assert_eq!(
            summarise(&[
                SolverStatus::Solved,
                SolverStatus::MaxIterations,
                SolverStatus::Solved
            ]),
            "2× Solved, 1× MaxIterations"
        );
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]
        #[test]
        fn random_l_is_verified_or_reported_never_nan(l in 0.0f64..500.0, alpha in 0.05f64..5.0) {
            let solution = gsta_gains_lmi(l, alpha).expect("valid input");
            match solution.verified() {
                Some(point) => {
                    proptest::prop_assert!(point.k1.is_finite() && point.k2.is_finite());
                    proptest::prop_assert!(point.p.iter().all(|v| v.is_finite()));
                    proptest::prop_assert!(point.max_eig_w <= 0.0);
                    proptest::prop_assert!(point.min_eig_p > 0.0);
                    proptest::prop_assert!(check_gsta_hurwitz(point.k1, point.k2).is_ok());
                    let k2_min = exact_min_k2(point.k1, l, alpha);
                    proptest::prop_assert!(k2_min.is_some_and(|m| point.k2 >= m * (1.0 - 1e-7)));
                }
                None => {
                    proptest::prop_assert!(!solution.feasible);
                    proptest::prop_assert_ne!(&solution.status, &LmiStatus::Verified);
                }
            }
        }
    }
}

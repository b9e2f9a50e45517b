//! A thin layer over clarabel: affine matrix/vector constraints in, a conic program out.
//!
//! Clarabel solves `min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K`. For a constraint "F(x) ⪰ 0" with
//! F affine, F(x) = F₀ + Σᵢ xᵢ Fᵢ, the slack is s = svec(F(x)) = b − Ax with b = svec(F₀) and
//! column i of A equal to −svec(Fᵢ). The coefficients Fᵢ are read off by evaluating F at 0 and
//! at the unit vectors, so a constraint is written once, as the formula it is, and the rows can
//! never drift from it.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

/// `svec` as clarabel's `PSDTriangleConeT(n)` expects it: the upper triangle, column by column
/// ((1,1), (1,2), (2,2), (1,3), …), off-diagonal entries scaled by √2 so that
/// ⟨svec X, svec Y⟩ = tr(XY).
pub(crate) fn svec(m: &DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut out = Vec::with_capacity(n * (n + 1) / 2);
    for j in 0..n {
        for i in 0..=j {
            let scale = if i == j {
                1.0
            } else {
                std::f64::consts::SQRT_2
            };
            // Symmetrise so that an asymmetric rounding in F cannot bias the cone.
            out.push(scale * 0.5 * (m[(i, j)] + m[(j, i)]));
        }
    }
    out
}

/// What clarabel returned.
#[derive(Debug, Clone)]
pub(crate) struct ConicOutcome {
    pub status: SolverStatus,
    pub x: Vec<f64>,
}

/// A linear conic program under construction.
#[derive(Debug, Clone)]
pub(crate) struct ConicProgram {
    n_vars: usize,
    objective: Vec<f64>,
    rows_i: Vec<usize>,
    rows_j: Vec<usize>,
    rows_v: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

impl ConicProgram {
    /// A program in `n_vars` variables with objective `minimise objectiveᵀx`.
    pub(crate) fn minimise(objective: Vec<f64>) -> Self {
        Self {
            n_vars: objective.len(),
            objective,
            rows_i: Vec::new(),
            rows_j: Vec::new(),
            rows_v: Vec::new(),
            b: Vec::new(),
            cones: Vec::new(),
        }
    }

    /// Adds the constraint `vector(x) ∈ K` where `vector` is affine and produces one slack vector;
    /// the caller names the cone it lies in.
    fn affine_block(&mut self, vector: impl Fn(&[f64]) -> Vec<f64>, cone: SupportedConeT<f64>) {
        let zero = vec![0.0; self.n_vars];
        let offset = vector(&zero);
        let first_row = self.b.len();
        for j in 0..self.n_vars {
            let mut unit = zero.clone();
            unit[j] = 1.0;
            let column: Vec<f64> = vector(&unit)
                .iter()
                .zip(&offset)
                .map(|(v, v0)| v - v0)
                .collect();
            for (i, v) in column.iter().enumerate() {
                if *v != 0.0 {
                    self.rows_i.push(first_row + i);
                    self.rows_j.push(j);
                    self.rows_v.push(-v);
                }
            }
        }
        self.b.extend(offset);
        self.cones.push(cone);
    }

    /// Adds `matrix(x) ⪰ 0` for an affine, symmetric-valued `matrix` (clarabel `PSDTriangleConeT`).
    pub(crate) fn psd(&mut self, dim: usize, matrix: impl Fn(&[f64]) -> DMatrix<f64>) {
        self.affine_block(|x| svec(&matrix(x)), SupportedConeT::PSDTriangleConeT(dim));
    }

    /// Adds `v₀(x) ≥ ‖(v₁(x), …)‖₂` for an affine `vector` (clarabel `SecondOrderConeT`).
    pub(crate) fn second_order(&mut self, dim: usize, vector: impl Fn(&[f64]) -> DVector<f64>) {
        self.affine_block(
            |x| vector(x).iter().copied().collect(),
            SupportedConeT::SecondOrderConeT(dim),
        );
    }

    /// Runs clarabel (quietly: it must never print, the CLI's stdout carries JSON).
    pub(crate) fn solve(&self) -> Result<ConicOutcome, String> {
        let m = self.b.len();
        let a = CscMatrix::new_from_triplets(
            m,
            self.n_vars,
            self.rows_i.clone(),
            self.rows_j.clone(),
            self.rows_v.clone(),
        );
        let quadratic = CscMatrix::zeros((self.n_vars, self.n_vars));
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .map_err(|e| e.to_string())?;
        let mut solver = DefaultSolver::new(
            &quadratic,
            &self.objective,
            &a,
            &self.b,
            &self.cones,
            settings,
        )
        .map_err(|e| e.to_string())?;
        solver.solve();
        Ok(ConicOutcome {
            status: solver.solution.status,
            x: solver.solution.x.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svec_is_clarabels_column_wise_upper_triangle_with_sqrt2() {
        let m = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 4.0, 2.0, 3.0, 5.0, 4.0, 5.0, 6.0]);
        let r2 = std::f64::consts::SQRT_2;
        assert_eq!(svec(&m), vec![1.0, 2.0 * r2, 3.0, 4.0 * r2, 5.0 * r2, 6.0]);
    }

    /// A tiny SDP with a known answer: the smallest t with [[t, 1], [1, t]] ⪰ 0 is t = 1
    /// (eigenvalues t ± 1).
    #[test]
    fn solves_a_known_sdp() {
        let mut program = ConicProgram::minimise(vec![1.0]);
        program.psd(2, |x| {
            DMatrix::from_row_slice(2, 2, &[x[0], 1.0, 1.0, x[0]])
        });
        let outcome = program.solve().expect("clarabel runs");
        assert_eq!(outcome.status, SolverStatus::Solved);
        assert!((outcome.x[0] - 1.0).abs() < 1e-6, "t = {}", outcome.x[0]);
    }

    /// [[−1, x], [x, −1]] ⪰ 0 has no solution: clarabel must certify it.
    #[test]
    fn certifies_an_infeasible_sdp() {
        let mut program = ConicProgram::minimise(vec![0.0]);
        program.psd(2, |x| {
            DMatrix::from_row_slice(2, 2, &[-1.0, x[0], x[0], -1.0])
        });
        let outcome = program.solve().expect("clarabel runs");
        assert_eq!(outcome.status, SolverStatus::PrimalInfeasible);
    }
}

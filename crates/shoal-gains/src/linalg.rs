//! Small dense linear algebra the gain design needs, on top of nalgebra.

use nalgebra::{Complex, DMatrix, DVector, Matrix2};

use crate::GainsError;

/// Eigenvalues of a real 2×2 matrix, in closed form from its trace and determinant:
/// λ = tr/2 ± √(tr²/4 − det). The first has the larger real part (or, for a complex pair, the
/// positive imaginary part).
pub fn eigenvalues_2x2(m: &Matrix2<f64>) -> [Complex<f64>; 2] {
    let half_trace = 0.5 * m.trace();
    let det = m.determinant();
    let disc = half_trace * half_trace - det;
    if disc >= 0.0 {
        let root = disc.sqrt();
        // Avoid cancellation: compute the larger-magnitude root first, the other from det.
        let big = if half_trace >= 0.0 {
            half_trace + root
        } else {
            half_trace - root
        };
        let small = if big != 0.0 { det / big } else { 0.0 };
        let (hi, lo) = if big >= small {
            (big, small)
        } else {
            (small, big)
        };
        [Complex::new(hi, 0.0), Complex::new(lo, 0.0)]
    } else {
        let im = (-disc).sqrt();
        [Complex::new(half_trace, im), Complex::new(half_trace, -im)]
    }
}

/// True when every eigenvalue has a strictly negative real part. For 2×2 this is exactly
/// tr < 0 and det > 0; we test the eigenvalues so the criterion reads as its definition.
pub fn is_hurwitz(eigenvalues: &[Complex<f64>]) -> bool {
    eigenvalues.iter().all(|z| z.re < 0.0)
}

/// Eigenvalues of a symmetric matrix, ascending. Only the lower triangle's symmetric part matters;
/// the matrix is symmetrised first so that rounding in its construction cannot leak in.
pub fn symmetric_eigenvalues(m: &DMatrix<f64>) -> DVector<f64> {
    let sym = 0.5 * (m + m.transpose());
    let mut values: Vec<f64> = sym.symmetric_eigenvalues().iter().copied().collect();
    values.sort_by(f64::total_cmp);
    DVector::from_vec(values)
}

/// Solves the continuous Lyapunov equation AᵀP + PA = −Q for P by vectorisation:
/// with column-major vec, vec(AᵀP + PA) = (I ⊗ Aᵀ + Aᵀ ⊗ I) vec(P), a linear system of size n².
/// It is regular exactly when no two eigenvalues of A sum to zero (so always when A is Hurwitz).
/// The result is symmetrised (it is symmetric up to rounding when Q is).
pub fn solve_lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, GainsError> {
    let n = a.nrows();
    let identity = DMatrix::<f64>::identity(n, n);
    let at = a.transpose();
    let kron = identity.kronecker(&at) + at.kronecker(&identity);
    let rhs = -DVector::from_column_slice(q.as_slice());
    let vec_p = kron.lu().solve(&rhs).ok_or(GainsError::Singular {
        what: "Lyapunov equation AᵀP + PA = −Q",
    })?;
    let p = DMatrix::from_column_slice(n, n, vec_p.as_slice());
    Ok(0.5 * (&p + p.transpose()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn closed_form_eigenvalues_match_nalgebra_schur() {
        let cases = [
            Matrix2::new(-3.0, 1.0, -2.0, 0.0),
            Matrix2::new(-5.0, -1.0, 1.0, -4.0),
            Matrix2::new(1.0, 2.0, 3.0, 4.0),
            Matrix2::new(0.0, 1.0, -1.0, 0.0),
        ];
        for m in cases {
            let mine = eigenvalues_2x2(&m);
            let mut theirs: Vec<Complex<f64>> = m.complex_eigenvalues().iter().copied().collect();
            theirs.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
            for (x, y) in mine.iter().zip(&theirs) {
                assert_relative_eq!(x.re, y.re, epsilon = 1e-12);
                assert_relative_eq!(x.im, y.im, epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn hurwitz_is_all_real_parts_negative() {
        assert!(is_hurwitz(&eigenvalues_2x2(&Matrix2::new(
            -1.0, 1.0, -1.0, 0.0
        ))));
        assert!(!is_hurwitz(&eigenvalues_2x2(&Matrix2::new(
            1.0, 1.0, -1.0, 0.0
        ))));
        // A centre (purely imaginary pair) is not Hurwitz.
        assert!(!is_hurwitz(&eigenvalues_2x2(&Matrix2::new(
            0.0, 1.0, -1.0, 0.0
        ))));
    }

    #[test]
    fn lyapunov_solution_has_zero_residual_for_a_3x3_hurwitz_matrix() {
        let a = DMatrix::from_row_slice(3, 3, &[-2.0, 1.0, 0.0, -1.0, -3.0, 0.5, 0.0, 0.2, -1.0]);
        let q = DMatrix::from_row_slice(3, 3, &[2.0, 0.3, 0.0, 0.3, 1.0, 0.1, 0.0, 0.1, 1.5]);
        let p = solve_lyapunov(&a, &q).expect("regular");
        let residual = a.transpose() * &p + &p * &a + &q;
        assert!(residual.norm() < 1e-12, "residual {residual}");
        assert!(symmetric_eigenvalues(&p)[0] > 0.0);
    }

    #[test]
    fn lyapunov_reports_a_singular_equation() {
        // Eigenvalues +1 and −1 sum to zero: the Lyapunov operator is singular.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let q = DMatrix::identity(2, 2);
        assert!(matches!(
            solve_lyapunov(&a, &q),
            Err(GainsError::Singular { .. })
        ));
    }
}

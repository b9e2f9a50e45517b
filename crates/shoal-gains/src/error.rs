//! The one error type of this crate.

use nalgebra::Complex;

/// What went wrong in a gain design. Infeasibility of the GSTA LMI is *not* an error (it is a
/// [`crate::GstaLmiSolution`] with `feasible == false`); these are the cases where there is
/// nothing meaningful to compute.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GainsError {
    /// A parameter is NaN or infinite.
    #[error("{name} must be a finite number, got {value:?}")]
    NotFinite {
        /// Parameter name, in the paper's terms.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter is outside its admissible range.
    #[error("{name} must be {expected}, got {value:?}")]
    OutOfRange {
        /// Parameter name, in the paper's terms.
        name: &'static str,
        /// What was expected, e.g. "> 0".
        expected: &'static str,
        /// The value given.
        value: f64,
    },
    /// A closed-loop matrix is not Hurwitz, so the requested stability statement does not hold.
    #[error("{what} is not Hurwitz: eigenvalues {}", format_eigenvalues(.eigenvalues))]
    NotHurwitz {
        /// Which matrix, e.g. "GSTA A (eq. 17)".
        what: &'static str,
        /// Its eigenvalues.
        eigenvalues: Vec<Complex<f64>>,
    },
    /// A linear system that should be regular was singular (numerically).
    #[error("{what} is singular")]
    Singular {
        /// Which system.
        what: &'static str,
    },
}

fn format_eigenvalues(eigenvalues: &[Complex<f64>]) -> String {
    eigenvalues
        .iter()
        .map(|z| format!("{:.6}{:+.6}i", z.re, z.im))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Checks that `value` is finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, GainsError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(GainsError::NotFinite { name, value })
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, GainsError> {
    if finite(name, value)? > 0.0 {
        Ok(value)
    } else {
        Err(GainsError::OutOfRange {
            name,
            expected: "> 0",
            value,
        })
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, GainsError> {
    if finite(name, value)? >= 0.0 {
        Ok(value)
    } else {
        Err(GainsError::OutOfRange {
            name,
            expected: ">= 0",
            value,
        })
    }
}

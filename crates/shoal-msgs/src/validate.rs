//! Field-level validation: every number finite, every range and invariant checked, with the
//! path of the offending field (`body.axes.z.knots[2].t_s`).
//!
//! Paths are built on the stack as a linked list of segments and only rendered into a string
//! when something is wrong, so validating a valid message allocates nothing.

use std::fmt;

/// Where in a message a value sits.
#[derive(Clone, Copy)]
pub struct At<'a> {
    parent: Option<&'a At<'a>>,
    seg: Seg<'a>,
}

#[derive(Clone, Copy)]
enum Seg<'a> {
    Root(&'static str),
    Field(&'a str),
    Index(usize),
}

impl<'a> At<'a> {
    /// The root of a path, e.g. `At::root("body")`.
    pub const fn root(name: &'static str) -> At<'static> {
        At {
            parent: None,
            seg: Seg::Root(name),
        }
    }

    /// A named field below this one.
    pub fn field<'b>(&'b self, name: &'b str) -> At<'b> {
        At {
            parent: Some(self),
            seg: Seg::Field(name),
        }
    }

    /// An element of a list below this one.
    pub fn index(&'a self, i: usize) -> At<'a> {
        At {
            parent: Some(self),
            seg: Seg::Index(i),
        }
    }

    /// Fails unless `value` is finite.
    pub fn finite(&self, value: f64) -> Result<(), Violation> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(Violation::NonFinite {
                field: self.to_string(),
                value,
            })
        }
    }

    /// Fails unless `value` is finite and `> 0`.
    pub fn positive(&self, value: f64) -> Result<(), Violation> {
        self.finite(value)?;
        if value > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(format!("must be > 0, got {value}")))
        }
    }

    /// Fails unless `value` is finite and `>= 0`.
    pub fn non_negative(&self, value: f64) -> Result<(), Violation> {
        self.finite(value)?;
        if value >= 0.0 {
            Ok(())
        } else {
            Err(self.invalid(format!("must be >= 0, got {value}")))
        }
    }

    /// Fails unless every element is finite.
    pub fn all_finite(&self, values: &[f64]) -> Result<(), Violation> {
        for (i, v) in values.iter().enumerate() {
            self.index(i).finite(*v)?;
        }
        Ok(())
    }

    /// Fails if `value` is present and not finite.
    pub fn finite_opt(&self, value: Option<f64>) -> Result<(), Violation> {
        value.map_or(Ok(()), |v| self.finite(v))
    }

    /// Fails unless `len <= max`.
    pub fn max_len(&self, len: usize, max: usize) -> Result<(), Violation> {
        if len <= max {
            Ok(())
        } else {
            Err(self.invalid(format!("has {len} elements, at most {max} allowed")))
        }
    }

    /// A violation at this path.
    pub fn invalid(&self, problem: impl Into<String>) -> Violation {
        Violation::Invalid {
            field: self.to_string(),
            problem: problem.into(),
        }
    }
}

impl fmt::Display for At<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = self.parent {
            p.fmt(f)?;
        }
        match self.seg {
            Seg::Root(name) => f.write_str(name),
            Seg::Field(name) => write!(f, ".{name}"),
            Seg::Index(i) => write!(f, "[{i}]"),
        }
    }
}

/// What is wrong with a field; turned into [`crate::Error`] together with the message kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Violation {
    NonFinite { field: String, value: f64 },
    Invalid { field: String, problem: String },
}

/// A value that can check itself. Implemented by every message body and every type inside one.
pub trait Validate {
    /// Checks this value, which sits at `at` in its message.
    fn validate(&self, at: At<'_>) -> Result<(), Violation>;
}

impl Validate for f64 {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.finite(*self)
    }
}

impl<T: Validate> Validate for Option<T> {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        self.as_ref().map_or(Ok(()), |v| v.validate(at))
    }
}

impl<const N: usize> Validate for [f64; N] {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.all_finite(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_render() {
        let root = At::root("body");
        let axes = root.field("axes");
        let z = axes.field("z");
        let knots = z.field("knots");
        let k2 = knots.index(2);
        let t = k2.field("t_s");
        assert_eq!(t.to_string(), "body.axes.z.knots[2].t_s");
        match t.finite(f64::NAN) {
            Err(Violation::NonFinite { field, value }) => {
                assert_eq!(field, "body.axes.z.knots[2].t_s");
                assert!(value.is_nan());
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn checks() {
        let at = At::root("x");
        assert!(at.finite(1.0).is_ok());
        assert!(at.finite(f64::INFINITY).is_err());
        assert!(at.positive(0.0).is_err());
        assert!(at.positive(-0.0).is_err());
        assert!(at.non_negative(-0.0).is_ok());
        assert!(at.non_negative(-1e-300).is_err());
        assert!(at.all_finite(&[1.0, f64::NAN]).is_err());
        assert!(at.max_len(3, 2).is_err());
    }
}

//! The wire form of a time-parameterised reference x_d(τ) for one axis.
//!
//! It mirrors `shoal_control::reference::Reference` variant for variant and field for field,
//! with the same JSON shape (internally tagged by `kind`, kebab-case), so a path converts 1:1
//! into what the controllers track and a scenario file's `[path.z]` table reads the same as a
//! path assignment's `"z"` object:
//!
//! ```json
//! {"kind": "sine", "offset": 2.0, "amplitude": 0.5, "period_s": 20.0, "phase_rad": 0.0}
//! ```
//!
//! τ is the time since the path's start epoch, in seconds. Values are in the axis unit:
//! metres for `x`, `y`, `z` (NED: north, east, down, so `z` is depth), radians for `roll`,
//! `pitch`, `yaw`. Validation here is structural (finite numbers, sorted knots, positive
//! periods, bounded sizes); checking a path against a vehicle's limits is the agent's job.

use serde::{Deserialize, Serialize};

use crate::validate::{At, Validate, Violation};

/// Most knots one reference may carry.
pub const MAX_KNOTS: usize = 4096;

/// A tracked degree of freedom, in the earth frame (NED positions, Euler angles).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// North, m.
    X,
    /// East, m.
    Y,
    /// Down (depth), m.
    Z,
    /// Roll φ, rad.
    Roll,
    /// Pitch θ, rad.
    Pitch,
    /// Yaw ψ, rad.
    Yaw,
}

impl Axis {
    pub const ALL: [Axis; 6] = [
        Axis::X,
        Axis::Y,
        Axis::Z,
        Axis::Roll,
        Axis::Pitch,
        Axis::Yaw,
    ];

    /// Index into η = (x, y, z, φ, θ, ψ), ν and the wrench τ (and `shoal_control`'s
    /// `reference::axis` constants).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The wire name (`"z"`, `"yaw"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
            Axis::Roll => "roll",
            Axis::Pitch => "pitch",
            Axis::Yaw => "yaw",
        }
    }

    /// True for roll, pitch and yaw (radians), false for x, y, z (metres).
    pub fn is_angle(self) -> bool {
        matches!(self, Axis::Roll | Axis::Pitch | Axis::Yaw)
    }

    /// `"m"` or `"rad"`.
    pub fn unit(self) -> &'static str {
        if self.is_angle() { "rad" } else { "m" }
    }
}

impl std::fmt::Display for Axis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// End conditions of a cubic spline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SplineBoundary {
    /// Zero velocity at both ends; the path holds its end values outside the knots.
    #[default]
    Clamped,
    /// Zero second derivative at both ends; linear extrapolation outside the knots.
    Natural,
}

/// x_d(τ) for one axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Reference {
    /// x_d = `value`.
    Constant { value: f64 },
    /// x_d = `value_at_zero` + `slope_per_s` · τ.
    Ramp {
        value_at_zero: f64,
        slope_per_s: f64,
    },
    /// x_d = `offset` + `amplitude` · sin(2π τ / `period_s` + `phase_rad`).
    Sine {
        offset: f64,
        amplitude: f64,
        period_s: f64,
        #[serde(default)]
        phase_rad: f64,
    },
    /// Linear between `[t_s, value]` knots with strictly increasing `t_s`; holds the first and
    /// last value outside them. ẋ_d is piecewise constant and ẍ_d = 0 between knots (the slope
    /// changes step-wise at a knot, as in the paper's depth profile, eq. 59).
    PiecewiseLinear { knots: Vec<[f64; 2]> },
    /// A C² cubic spline through timed waypoints `[t_s, value]` (at least two, strictly
    /// increasing `t_s`), with `boundary` `"clamped"` (default) or `"natural"`.
    Spline {
        knots: Vec<[f64; 2]>,
        #[serde(default)]
        boundary: SplineBoundary,
    },
}

impl Reference {
    /// The wire name of the variant (`"sine"`, `"piecewise-linear"`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            Reference::Constant { .. } => "constant",
            Reference::Ramp { .. } => "ramp",
            Reference::Sine { .. } => "sine",
            Reference::PiecewiseLinear { .. } => "piecewise-linear",
            Reference::Spline { .. } => "spline",
        }
    }
}

fn validate_knots(knots: &[[f64; 2]], min: usize, at: At<'_>) -> Result<(), Violation> {
    if knots.len() < min {
        return Err(at.invalid(format!("needs at least {min} knot(s), got {}", knots.len())));
    }
    at.max_len(knots.len(), MAX_KNOTS)?;
    for (i, k) in knots.iter().enumerate() {
        at.index(i).all_finite(k)?;
        if i > 0 && k[0] <= knots[i - 1][0] {
            return Err(at.index(i).index(0).invalid(format!(
                "knot times must strictly increase, but {} follows {} (an unbounded derivative)",
                k[0],
                knots[i - 1][0]
            )));
        }
    }
    // Slopes must be finite too: Δvalue / Δt overflows for huge values over tiny Δt.
    for (i, w) in knots.windows(2).enumerate() {
        let dt = w[1][0] - w[0][0];
        let slope = (w[1][1] - w[0][1]) / dt;
        if !dt.is_finite() || !slope.is_finite() || !(slope / dt).is_finite() {
            return Err(at
                .index(i + 1)
                .invalid("the step from the previous knot has an unbounded derivative"));
        }
    }
    Ok(())
}

impl Validate for Reference {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        match self {
            Reference::Constant { value } => at.field("value").finite(*value),
            Reference::Ramp {
                value_at_zero,
                slope_per_s,
            } => {
                at.field("value_at_zero").finite(*value_at_zero)?;
                at.field("slope_per_s").finite(*slope_per_s)
            }
            Reference::Sine {
                offset,
                amplitude,
                period_s,
                phase_rad,
            } => {
                at.field("offset").finite(*offset)?;
                at.field("amplitude").finite(*amplitude)?;
                at.field("period_s").positive(*period_s)?;
                at.field("phase_rad").finite(*phase_rad)?;
                let w = std::f64::consts::TAU / period_s;
                if !(offset.abs() + amplitude.abs()).is_finite() || !(amplitude * w * w).is_finite()
                {
                    return Err(at.invalid("amplitude and period give unbounded values"));
                }
                Ok(())
            }
            Reference::PiecewiseLinear { knots } => validate_knots(knots, 1, at.field("knots")),
            Reference::Spline { knots, .. } => validate_knots(knots, 2, at.field("knots")),
        }
    }
}

/// One reference per earth-frame axis, as `shoal_control::reference::ReferenceSet`; an axis
/// left out is not tracked by the path.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathAxes {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<Reference>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<Reference>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<Reference>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll: Option<Reference>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch: Option<Reference>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw: Option<Reference>,
}

impl PathAxes {
    /// The axes in the order of η = (x, y, z, φ, θ, ψ).
    pub fn get(&self, axis: Axis) -> Option<&Reference> {
        match axis {
            Axis::X => self.x.as_ref(),
            Axis::Y => self.y.as_ref(),
            Axis::Z => self.z.as_ref(),
            Axis::Roll => self.roll.as_ref(),
            Axis::Pitch => self.pitch.as_ref(),
            Axis::Yaw => self.yaw.as_ref(),
        }
    }

    /// The axes present, with their reference.
    pub fn iter(&self) -> impl Iterator<Item = (Axis, &Reference)> {
        Axis::ALL
            .into_iter()
            .filter_map(|a| self.get(a).map(|r| (a, r)))
    }

    pub fn is_empty(&self) -> bool {
        self.iter().next().is_none()
    }
}

impl Validate for PathAxes {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        if self.is_empty() {
            return Err(at.invalid("a path needs at least one axis"));
        }
        for (axis, r) in self.iter() {
            r.validate(at.field(axis.name()))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_form_matches_shoal_control() {
        let r = Reference::Sine {
            offset: 2.0,
            amplitude: 0.5,
            period_s: 20.0,
            phase_rad: 0.0,
        };
        let json = serde_json::to_string(&r).unwrap();
        assert_eq!(
            json,
            r#"{"kind":"sine","offset":2.0,"amplitude":0.5,"period_s":20.0,"phase_rad":0.0}"#
        );
        // phase_rad may be left out, integers are accepted for floats.
        let back: Reference =
            serde_json::from_str(r#"{"kind":"sine","offset":2,"amplitude":0.5,"period_s":20}"#)
                .unwrap();
        assert_eq!(back, r);
        let s: Reference =
            serde_json::from_str(r#"{"kind":"spline","knots":[[0,0],[10,2]]}"#).unwrap();
        assert_eq!(
            s,
            Reference::Spline {
                knots: vec![[0.0, 0.0], [10.0, 2.0]],
                boundary: SplineBoundary::Clamped
            }
        );
        let p: Reference =
            serde_json::from_str(r#"{"kind":"piecewise-linear","knots":[[0,0],[60,4]]}"#).unwrap();
        assert_eq!(p.kind(), "piecewise-linear");
        for bad in [
            r#"{"kind":"constant","value":1,"valu":2}"#,
            r#"{"kind":"spiral"}"#,
            r#"{"value":1}"#,
            r#"{"kind":"ramp","value_at_zero":0}"#,
        ] {
            assert!(serde_json::from_str::<Reference>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn path_axes_are_an_object_keyed_by_axis() {
        let axes = PathAxes {
            z: Some(Reference::Constant { value: 2.0 }),
            ..PathAxes::default()
        };
        assert_eq!(
            serde_json::to_string(&axes).unwrap(),
            r#"{"z":{"kind":"constant","value":2.0}}"#
        );
        assert!(
            serde_json::from_str::<PathAxes>(r#"{"depth":{"kind":"constant","value":2}}"#).is_err()
        );
        assert!(PathAxes::default().validate(At::root("axes")).is_err());
        assert_eq!(axes.iter().map(|(a, _)| a).collect::<Vec<_>>(), [Axis::Z]);
    }

    #[test]
    fn refuses_unbounded_or_empty_paths() {
        let pl = |k: &[[f64; 2]]| Reference::PiecewiseLinear { knots: k.to_vec() };
        let bad = [
            (pl(&[[0.0, 0.0], [0.0, 1.0]]), "knots[1][0]"),
            (pl(&[[1.0, 0.0], [0.5, 1.0]]), "knots[1][0]"),
            (pl(&[]), "knots"),
            (pl(&[[f64::NAN, 0.0]]), "knots[0][0]"),
            (pl(&[[0.0, -1e308], [1e-300, 1e308]]), "knots[1]"),
            (
                Reference::Spline {
                    knots: vec![[0.0, 1.0]],
                    boundary: SplineBoundary::Natural,
                },
                "knots",
            ),
            (
                Reference::Sine {
                    offset: 0.0,
                    amplitude: 1.0,
                    period_s: 0.0,
                    phase_rad: 0.0,
                },
                "period_s",
            ),
            (
                Reference::Sine {
                    offset: 0.0,
                    amplitude: 1e300,
                    period_s: 1e-300,
                    phase_rad: 0.0,
                },
                "r",
            ),
            (
                Reference::Ramp {
                    value_at_zero: 0.0,
                    slope_per_s: f64::INFINITY,
                },
                "slope_per_s",
            ),
            (Reference::Constant { value: f64::NAN }, "value"),
        ];
        for (r, field) in bad {
            let err = r.validate(At::root("r")).unwrap_err();
            let f = match &err {
                Violation::NonFinite { field, .. } | Violation::Invalid { field, .. } => field,
            };
            assert!(f.contains(field), "{r:?}: {err:?}");
        }
        pl(&[[0.0, 0.0], [60.0, 4.0], [70.0, 4.0]])
            .validate(At::root("r"))
            .unwrap();
    }
}

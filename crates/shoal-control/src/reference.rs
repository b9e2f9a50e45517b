//! Time-parameterized references x_d(t) with their exact first and second derivatives, one scalar
//! axis at a time (the paper's Assumption 1 asks that ẋ_d and ẍ_d be bounded; [`Reference::validate`]
//! reports those bounds).
//!
//! Every reference is a serde enum tagged by `kind`, so scenario files can name them:
//!
//! ```toml
//! [path.z]
//! kind = "sine"
//! offset = 2.0
//! amplitude = 0.5
//! period_s = 20.0
//! ```
//!
//! Units are SI (m, rad, s); angles are radians.

use std::f64::consts::{FRAC_PI_2, TAU};

use serde::{Deserialize, Serialize};

pub use shoal_dynamics::wrap_angle;

/// A reference evaluated at one instant: x_d, ẋ_d, ẍ_d.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RefSample {
    pub value: f64,
    pub rate: f64,
    pub accel: f64,
}

impl RefSample {
    /// A constant set-point.
    pub const fn hold(value: f64) -> Self {
        Self {
            value,
            rate: 0.0,
            accel: 0.0,
        }
    }

    pub fn is_finite(&self) -> bool {
        self.value.is_finite() && self.rate.is_finite() && self.accel.is_finite()
    }
}

/// The angular tracking error e = wrap(x_d − x) in (−π, π]: the short way round.
pub fn angle_error(desired_rad: f64, actual_rad: f64) -> f64 {
    wrap_angle(desired_rad - actual_rad)
}

/// Why a reference was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    #[error("field `{field}` must be finite, got {value}")]
    NonFinite { field: String, value: f64 },
    #[error("field `{field}` must be > 0, got {value}")]
    NotPositive { field: String, value: f64 },
    #[error("`knots` needs at least {min} knots, got {got}")]
    TooFewKnots { min: usize, got: usize },
    #[error(
        "`knots` times must be strictly increasing: knot {index} at t = {t_s} s follows t = {prev_s} s"
    )]
    UnsortedKnots { index: usize, t_s: f64, prev_s: f64 },
}

/// Bounds of a reference over all t (Assumption 1 of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceBounds {
    /// sup |x_d| (infinite for a ramp).
    pub max_abs_value: f64,
    /// sup |ẋ_d|.
    pub max_abs_rate: f64,
    /// sup |ẍ_d| where it exists.
    pub max_abs_accel: f64,
    /// False when ẋ_d jumps (piecewise-linear knots): ẍ_d is then a Dirac there and the paper's
    /// Assumption 1 holds only piecewise. The controllers see a bounded step in ẋ_d.
    pub rate_continuous: bool,
}

/// End conditions of a cubic spline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SplineBoundary {
    /// Zero velocity at both ends; the path holds its end values outside the knots (C¹ there).
    #[default]
    Clamped,
    /// Zero second derivative at both ends; linear extrapolation outside the knots.
    Natural,
}

/// What a spline is written as in a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplineSpec {
    /// Timed waypoints `[t_s, value]`, strictly increasing in time.
    pub knots: Vec<[f64; 2]>,
    #[serde(default)]
    pub boundary: SplineBoundary,
}

/// A C² cubic spline through timed waypoints; built (and validated) from a [`SplineSpec`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SplineSpec", into = "SplineSpec")]
pub struct Spline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
    boundary: SplineBoundary,
}

impl From<Spline> for SplineSpec {
    fn from(s: Spline) -> Self {
        Self {
            knots: s.t.iter().zip(&s.y).map(|(&t, &y)| [t, y]).collect(),
            boundary: s.boundary,
        }
    }
}

impl TryFrom<SplineSpec> for Spline {
    type Error = ReferenceError;
    fn try_from(spec: SplineSpec) -> Result<Self, ReferenceError> {
        Spline::new(&spec.knots, spec.boundary)
    }
}

fn check_knots(knots: &[[f64; 2]], min: usize) -> Result<(), ReferenceError> {
    if knots.len() < min {
        return Err(ReferenceError::TooFewKnots {
            min,
            got: knots.len(),
        });
    }
    for (i, k) in knots.iter().enumerate() {
        for (j, name) in ["t_s", "value"].iter().enumerate() {
            if !k[j].is_finite() {
                return Err(ReferenceError::NonFinite {
                    field: format!("knots[{i}].{name}"),
                    value: k[j],
                });
            }
        }
        if i > 0 && k[0] <= knots[i - 1][0] {
            return Err(ReferenceError::UnsortedKnots {
                index: i,
                t_s: k[0],
                prev_s: knots[i - 1][0],
            });
        }
    }
    Ok(())
}

impl Spline {
    /// Builds the spline (solves the tridiagonal system for the knot curvatures).
    pub fn new(knots: &[[f64; 2]], boundary: SplineBoundary) -> Result<Self, ReferenceError> {
        check_knots(knots, 2)?;
        let n = knots.len();
        let t: Vec<f64> = knots.iter().map(|k| k[0]).collect();
        let y: Vec<f64> = knots.iter().map(|k| k[1]).collect();
        let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let slope = |i: usize| (y[i + 1] - y[i]) / h[i];
        // Tridiagonal system: sub[i] m[i-1] + diag[i] m[i] + sup[i] m[i+1] = rhs[i].
        let mut sub = vec![0.0; n];
        let mut diag = vec![1.0; n];
        let mut sup = vec![0.0; n];
        let mut rhs = vec![0.0; n];
        for i in 1..n - 1 {
            sub[i] = h[i - 1];
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            sup[i] = h[i];
            rhs[i] = 6.0 * (slope(i) - slope(i - 1));
        }
        match boundary {
            SplineBoundary::Natural => {} // m[0] = m[n-1] = 0 (diag 1, rhs 0)
            SplineBoundary::Clamped => {
                diag[0] = 2.0 * h[0];
                sup[0] = h[0];
                rhs[0] = 6.0 * slope(0);
                sub[n - 1] = h[n - 2];
                diag[n - 1] = 2.0 * h[n - 2];
                rhs[n - 1] = -6.0 * slope(n - 2);
            }
        }
        // Thomas algorithm (the matrix is strictly diagonally dominant).
        for i in 1..n {
            let w = sub[i] / diag[i - 1];
            diag[i] -= w * sup[i - 1];
            rhs[i] -= w * rhs[i - 1];
        }
        let mut m = vec![0.0; n];
        m[n - 1] = rhs[n - 1] / diag[n - 1];
        for i in (0..n - 1).rev() {
            m[i] = (rhs[i] - sup[i] * m[i + 1]) / diag[i];
        }
        Ok(Self { t, y, m, boundary })
    }

    pub fn knots(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.t.iter().copied().zip(self.y.iter().copied())
    }

    fn end_slope(&self, last: bool) -> f64 {
        let n = self.t.len();
        match self.boundary {
            SplineBoundary::Clamped => 0.0,
            SplineBoundary::Natural => {
                let (i, b) = if last { (n - 2, 1.0) } else { (0, 0.0) };
                self.piece(i, b).1
            }
        }
    }

    /// Value, rate, accel on piece i at normalised position b ∈ [0, 1].
    fn piece(&self, i: usize, b: f64) -> (f64, f64, f64) {
        let h = self.t[i + 1] - self.t[i];
        let a = 1.0 - b;
        let (mi, mj) = (self.m[i], self.m[i + 1]);
        let v = a * self.y[i]
            + b * self.y[i + 1]
            + ((a * a * a - a) * mi + (b * b * b - b) * mj) * h * h / 6.0;
        let r = (self.y[i + 1] - self.y[i]) / h - (3.0 * a * a - 1.0) / 6.0 * h * mi
            + (3.0 * b * b - 1.0) / 6.0 * h * mj;
        let acc = a * mi + b * mj;
        (v, r, acc)
    }

    pub fn sample(&self, t_s: f64) -> RefSample {
        let n = self.t.len();
        if t_s < self.t[0] {
            let s = self.end_slope(false);
            return RefSample {
                value: self.y[0] + s * (t_s - self.t[0]),
                rate: s,
                accel: 0.0,
            };
        }
        if t_s > self.t[n - 1] {
            let s = self.end_slope(true);
            return RefSample {
                value: self.y[n - 1] + s * (t_s - self.t[n - 1]),
                rate: s,
                accel: 0.0,
            };
        }
        let i = (self.t.partition_point(|&k| k <= t_s) - 1).min(n - 2);
        let b = (t_s - self.t[i]) / (self.t[i + 1] - self.t[i]);
        let (value, rate, accel) = self.piece(i, b);
        RefSample { value, rate, accel }
    }

    fn bounds(&self) -> ReferenceBounds {
        let mut bv = 0.0f64;
        let mut br = 0.0f64;
        let mut ba = 0.0f64;
        for i in 0..self.t.len() - 1 {
            let (mi, mj) = (self.m[i], self.m[i + 1]);
            let mut cands = [0.0, 1.0, -1.0];
            // The rate is extremal where the accel a·m_i + b·m_j vanishes.
            if (mi - mj).abs() > 0.0 {
                let b = mi / (mi - mj);
                if (0.0..=1.0).contains(&b) {
                    cands[2] = b;
                }
            }
            for &b in cands.iter().filter(|b| **b >= 0.0) {
                let (v, r, a) = self.piece(i, b);
                bv = bv.max(v.abs());
                br = br.max(r.abs());
                ba = ba.max(a.abs());
            }
            // Value extrema: sample densely enough for a bound (cubic pieces).
            for k in 1..32 {
                bv = bv.max(self.piece(i, k as f64 / 32.0).0.abs());
            }
        }
        if self.boundary == SplineBoundary::Natural {
            bv = f64::INFINITY;
        }
        ReferenceBounds {
            max_abs_value: bv,
            max_abs_rate: br,
            max_abs_accel: ba,
            rate_continuous: true,
        }
    }
}

/// One axis of a time-parameterized reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Reference {
    /// x_d = value.
    Constant { value: f64 },
    /// x_d = value_at_zero + slope_per_s · t (the spiral's z = t).
    Ramp {
        value_at_zero: f64,
        slope_per_s: f64,
    },
    /// x_d = offset + amplitude · sin(2π t / period_s + phase_rad).
    Sine {
        offset: f64,
        amplitude: f64,
        period_s: f64,
        #[serde(default)]
        phase_rad: f64,
    },
    /// Linear between `[t_s, value]` knots; holds the end values outside them. ẋ_d is piecewise
    /// constant, ẍ_d = 0 (the Dirac at each knot is not represented).
    PiecewiseLinear { knots: Vec<[f64; 2]> },
    /// A C² cubic spline through timed waypoints (`knots`, `boundary` = "clamped" | "natural").
    Spline(Spline),
}

impl Reference {
    /// x_d, ẋ_d, ẍ_d at `t_s`. Allocation-free.
    pub fn sample(&self, t_s: f64) -> RefSample {
        match self {
            Reference::Constant { value } => RefSample::hold(*value),
            Reference::Ramp {
                value_at_zero,
                slope_per_s,
            } => RefSample {
                value: value_at_zero + slope_per_s * t_s,
                rate: *slope_per_s,
                accel: 0.0,
            },
            Reference::Sine {
                offset,
                amplitude,
                period_s,
                phase_rad,
            } => {
                let w = TAU / period_s;
                let (s, c) = (w * t_s + phase_rad).sin_cos();
                RefSample {
                    value: offset + amplitude * s,
                    rate: amplitude * w * c,
                    accel: -amplitude * w * w * s,
                }
            }
            Reference::PiecewiseLinear { knots } => piecewise_linear(knots, t_s),
            Reference::Spline(s) => s.sample(t_s),
        }
    }

    /// Rejects non-finite numbers, unsorted or too few knots and non-positive periods, and
    /// reports the bounds of x_d and its derivatives (Assumption 1).
    pub fn validate(&self) -> Result<ReferenceBounds, ReferenceError> {
        let finite = |field: &str, value: f64| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(ReferenceError::NonFinite {
                    field: field.to_owned(),
                    value,
                })
            }
        };
        match self {
            Reference::Constant { value } => {
                finite("value", *value)?;
                Ok(ReferenceBounds {
                    max_abs_value: value.abs(),
                    max_abs_rate: 0.0,
                    max_abs_accel: 0.0,
                    rate_continuous: true,
                })
            }
            Reference::Ramp {
                value_at_zero,
                slope_per_s,
            } => {
                finite("value_at_zero", *value_at_zero)?;
                finite("slope_per_s", *slope_per_s)?;
                Ok(ReferenceBounds {
                    max_abs_value: if *slope_per_s == 0.0 {
                        value_at_zero.abs()
                    } else {
                        f64::INFINITY
                    },
                    max_abs_rate: slope_per_s.abs(),
                    max_abs_accel: 0.0,
                    rate_continuous: true,
                })
            }
            Reference::Sine {
                offset,
                amplitude,
                period_s,
                phase_rad,
            } => {
                finite("offset", *offset)?;
                finite("amplitude", *amplitude)?;
                finite("period_s", *period_s)?;
                finite("phase_rad", *phase_rad)?;
                if *period_s <= 0.0 {
                    return Err(ReferenceError::NotPositive {
                        field: "period_s".into(),
                        value: *period_s,
                    });
                }
                let w = TAU / period_s;
                let a = amplitude.abs();
                Ok(ReferenceBounds {
                    max_abs_value: offset.abs() + a,
                    max_abs_rate: a * w,
                    max_abs_accel: a * w * w,
                    rate_continuous: true,
                })
            }
            Reference::PiecewiseLinear { knots } => {
                check_knots(knots, 1)?;
                let mut br = 0.0f64;
                for w in knots.windows(2) {
                    br = br.max(((w[1][1] - w[0][1]) / (w[1][0] - w[0][0])).abs());
                }
                Ok(ReferenceBounds {
                    max_abs_value: knots.iter().map(|k| k[1].abs()).fold(0.0, f64::max),
                    max_abs_rate: br,
                    max_abs_accel: 0.0,
                    rate_continuous: br == 0.0,
                })
            }
            // A spline is validated when it is built.
            Reference::Spline(s) => Ok(s.bounds()),
        }
    }

    /// A C² cubic spline with zero end velocity through `[t_s, value]` waypoints.
    pub fn spline(knots: &[[f64; 2]]) -> Result<Self, ReferenceError> {
        Spline::new(knots, SplineBoundary::Clamped).map(Reference::Spline)
    }
}

fn piecewise_linear(knots: &[[f64; 2]], t_s: f64) -> RefSample {
    let (Some(first), Some(last)) = (knots.first(), knots.last()) else {
        return RefSample::default();
    };
    if t_s < first[0] {
        return RefSample::hold(first[1]);
    }
    if t_s >= last[0] {
        return RefSample::hold(last[1]);
    }
    let i = knots.partition_point(|k| k[0] <= t_s) - 1;
    let (a, b) = (knots[i], knots[i + 1]);
    let slope = (b[1] - a[1]) / (b[0] - a[0]);
    RefSample {
        value: a[1] + slope * (t_s - a[0]),
        rate: slope,
        accel: 0.0,
    }
}

/// The paper's depth profile, eq. (59), in metres: t/15 down to 4 m at 60 s, hold to 70 s, up at
/// 3/40 m/s to 2.5 m (90 s), hold to 100 s, up to 1 m (120 s), hold to 130 s, then back to the
/// surface at 150 s. The last piece is garbled in the paper ("(1(3/20)(t−150)"); it is rebuilt
/// from continuity as (150 − t)/20, and z_d = 0 after 150 s.
pub fn paper_depth_profile() -> Reference {
    Reference::PiecewiseLinear {
        knots: vec![
            [0.0, 0.0],
            [60.0, 4.0],
            [70.0, 4.0],
            [90.0, 2.5],
            [100.0, 2.5],
            [120.0, 1.0],
            [130.0, 1.0],
            [150.0, 0.0],
        ],
    }
}

/// The paper's yaw reference (§5): ψ_d = 100° + 50° sin(2π t / 20 s), in radians.
pub fn paper_yaw_sine() -> Reference {
    Reference::Sine {
        offset: 100f64.to_radians(),
        amplitude: 50f64.to_radians(),
        period_s: 20.0,
        phase_rad: 0.0,
    }
}

/// The paper's depth sine (§5): z_d = 2 + 0.5 sin(2π t / 20 s) m.
pub fn paper_depth_sine() -> Reference {
    Reference::Sine {
        offset: 2.0,
        amplitude: 0.5,
        period_s: 20.0,
        phase_rad: 0.0,
    }
}

/// The paper's 3-D spiral (§4): (x, y, z) = (sin 2t, cos 2t − 1, t) m.
pub fn paper_spiral() -> [Reference; 3] {
    let period_s = TAU / 2.0;
    [
        Reference::Sine {
            offset: 0.0,
            amplitude: 1.0,
            period_s,
            phase_rad: 0.0,
        },
        Reference::Sine {
            offset: -1.0,
            amplitude: 1.0,
            period_s,
            phase_rad: FRAC_PI_2,
        },
        Reference::Ramp {
            value_at_zero: 0.0,
            slope_per_s: 1.0,
        },
    ]
}

/// The paper's 6-DOF orientation references (§4), rad: φ_d = 0.2 sin 2πt, θ_d = 0.5 sin 2πt,
/// ψ_d = 0.1 sin 2πt.
pub fn paper_orientation_sines() -> [Reference; 3] {
    [0.2, 0.5, 0.1].map(|amplitude| Reference::Sine {
        offset: 0.0,
        amplitude,
        period_s: 1.0,
        phase_rad: 0.0,
    })
}

/// Axis indices in η = (x, y, z, φ, θ, ψ): [`shoal_msgs::Axis::index`] as constants, for
/// indexing η, ν and τ in the laws.
pub mod axis {
    use shoal_msgs::Axis;

    pub const X: usize = Axis::X.index();
    pub const Y: usize = Axis::Y.index();
    pub const Z: usize = Axis::Z.index();
    pub const ROLL: usize = Axis::Roll.index();
    pub const PITCH: usize = Axis::Pitch.index();
    pub const YAW: usize = Axis::Yaw.index();
    /// Axes 3..6 are angles (errors wrap).
    pub const fn is_angle(i: usize) -> bool {
        i >= 3
    }
    pub const NAMES: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];
}

/// x_d, ẋ_d, ẍ_d for all six earth-frame axes η = (x, y, z, φ, θ, ψ) at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Targets {
    pub axes: [RefSample; 6],
}

impl Targets {
    /// Depth and yaw targets (the reduced mode); the other axes are zero.
    pub fn depth_yaw(depth: RefSample, yaw: RefSample) -> Self {
        let mut axes = [RefSample::default(); 6];
        axes[axis::Z] = depth;
        axes[axis::YAW] = yaw;
        Self { axes }
    }

    /// Values as an η vector.
    pub fn values(&self) -> nalgebra::Vector6<f64> {
        nalgebra::Vector6::from_fn(|i, _| self.axes[i].value)
    }
}

/// A reference per earth-frame axis; an axis left out is held at zero (and ignored by the
/// depth/yaw mode unless it is `z` or `yaw`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSet {
    #[serde(default)]
    pub x: Option<Reference>,
    #[serde(default)]
    pub y: Option<Reference>,
    #[serde(default)]
    pub z: Option<Reference>,
    #[serde(default)]
    pub roll: Option<Reference>,
    #[serde(default)]
    pub pitch: Option<Reference>,
    #[serde(default)]
    pub yaw: Option<Reference>,
}

impl ReferenceSet {
    pub fn axes(&self) -> [Option<&Reference>; 6] {
        [
            self.x.as_ref(),
            self.y.as_ref(),
            self.z.as_ref(),
            self.roll.as_ref(),
            self.pitch.as_ref(),
            self.yaw.as_ref(),
        ]
    }

    /// Samples every axis. Allocation-free.
    pub fn sample(&self, t_s: f64) -> Targets {
        let mut out = Targets::default();
        for (slot, r) in out.axes.iter_mut().zip(self.axes()) {
            if let Some(r) = r {
                *slot = r.sample(t_s);
            }
        }
        out
    }

    /// Validates every axis; errors name the axis.
    pub fn validate(&self) -> Result<[Option<ReferenceBounds>; 6], (String, ReferenceError)> {
        let mut out = [None; 6];
        for (i, r) in self.axes().into_iter().enumerate() {
            if let Some(r) = r {
                out[i] = Some(r.validate().map_err(|e| (axis::NAMES[i].to_owned(), e))?);
            }
        }
        Ok(out)
    }

    /// The paper's spiral on x, y, z with level attitude.
    pub fn paper_spiral() -> Self {
        let [x, y, z] = paper_spiral();
        Self {
            x: Some(x),
            y: Some(y),
            z: Some(z),
            ..Self::default()
        }
    }

    /// The paper's orientation sines, holding the position at `depth_m`.
    pub fn paper_orientation(depth_m: f64) -> Self {
        let [roll, pitch, yaw] = paper_orientation_sines();
        Self {
            z: Some(Reference::Constant { value: depth_m }),
            roll: Some(roll),
            pitch: Some(pitch),
            yaw: Some(yaw),
            ..Self::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Central differences of value and rate agree with the analytic rate and accel.
    fn check_derivatives(r: &Reference, ts: &[f64], tol: f64) {
        let h = 1e-5;
        for &t in ts {
            let s = r.sample(t);
            let (a, b) = (r.sample(t - h), r.sample(t + h));
            assert_relative_eq!((b.value - a.value) / (2.0 * h), s.rate, epsilon = tol);
            assert_relative_eq!((b.rate - a.rate) / (2.0 * h), s.accel, epsilon = tol);
        }
    }

    #[test]
    fn sine_derivatives_are_exact() {
        let r = paper_yaw_sine();
        check_derivatives(&r, &[0.0, 1.3, 7.7, 15.0], 1e-6);
        let b = r.validate().unwrap();
        assert_relative_eq!(b.max_abs_rate, 50f64.to_radians() * TAU / 20.0);
        assert_relative_eq!(r.sample(5.0).value, 150f64.to_radians(), epsilon = 1e-12);
    }

    #[test]
    fn spiral_is_the_papers() {
        let [x, y, z] = paper_spiral();
        for t in [0.0, 0.4, 2.0, 5.5] {
            assert_relative_eq!(x.sample(t).value, (2.0 * t).sin(), epsilon = 1e-12);
            assert_relative_eq!(y.sample(t).value, (2.0 * t).cos() - 1.0, epsilon = 1e-12);
            assert_relative_eq!(y.sample(t).rate, -2.0 * (2.0 * t).sin(), epsilon = 1e-12);
            assert_relative_eq!(z.sample(t).value, t);
        }
    }

    #[test]
    fn depth_profile_matches_eq_59() {
        let r = paper_depth_profile();
        let cases = [
            (30.0, 2.0, 1.0 / 15.0),
            (65.0, 4.0, 0.0),
            (80.0, -(3.0 / 40.0) * 10.0 + 4.0, -3.0 / 40.0),
            (95.0, 2.5, 0.0),
            (110.0, -(3.0 / 40.0) * 10.0 + 2.5, -3.0 / 40.0),
            (125.0, 1.0, 0.0),
            (140.0, 0.5, -1.0 / 20.0),
            (200.0, 0.0, 0.0),
        ];
        for (t, v, rate) in cases {
            let s = r.sample(t);
            assert_relative_eq!(s.value, v, epsilon = 1e-12);
            assert_relative_eq!(s.rate, rate, epsilon = 1e-12);
            assert_eq!(s.accel, 0.0);
        }
        let b = r.validate().unwrap();
        assert_relative_eq!(b.max_abs_rate, 3.0 / 40.0);
        assert!(!b.rate_continuous);
    }

    #[test]
    fn clamped_spline_passes_waypoints_with_zero_end_velocity_and_is_c2() {
        let knots = [[0.0, 0.0], [10.0, 3.0], [25.0, 1.0], [40.0, 4.0]];
        let r = Reference::spline(&knots).unwrap();
        for k in knots {
            assert_relative_eq!(r.sample(k[0]).value, k[1], epsilon = 1e-12);
        }
        assert_relative_eq!(r.sample(0.0).rate, 0.0, epsilon = 1e-12);
        assert_relative_eq!(r.sample(40.0).rate, 0.0, epsilon = 1e-12);
        assert_eq!(r.sample(50.0).value, 4.0);
        check_derivatives(&r, &[3.0, 12.0, 30.0], 1e-5);
        // C²: the second derivative is continuous across interior knots.
        for t in [10.0, 25.0] {
            let (a, b) = (r.sample(t - 1e-9), r.sample(t + 1e-9));
            assert_relative_eq!(a.accel, b.accel, epsilon = 1e-6);
            assert_relative_eq!(a.rate, b.rate, epsilon = 1e-6);
        }
        let bounds = r.validate().unwrap();
        let mut br = 0.0f64;
        let mut ba = 0.0f64;
        for k in 0..=4000 {
            let s = r.sample(k as f64 * 0.01);
            br = br.max(s.rate.abs());
            ba = ba.max(s.accel.abs());
        }
        assert!(bounds.max_abs_rate >= br - 1e-9 && bounds.max_abs_rate < br * 1.001);
        assert!(bounds.max_abs_accel >= ba - 1e-9 && bounds.max_abs_accel < ba * 1.001);
    }

    #[test]
    fn natural_spline_has_zero_end_curvature() {
        let s = Spline::new(
            &[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 2.0]],
            SplineBoundary::Natural,
        )
        .unwrap();
        assert_relative_eq!(s.sample(0.0).accel, 0.0, epsilon = 1e-12);
        assert_relative_eq!(s.sample(3.0 - 1e-12).accel, 0.0, epsilon = 1e-9);
        let end = s.sample(3.0);
        assert_relative_eq!(s.sample(4.0).value, end.value + end.rate, epsilon = 1e-12);
    }

    #[test]
    fn validation_rejects_bad_references() {
        let bad = [
            Reference::Sine {
                offset: 0.0,
                amplitude: 1.0,
                period_s: 0.0,
                phase_rad: 0.0,
            },
            Reference::Constant { value: f64::NAN },
            Reference::PiecewiseLinear {
                knots: vec![[0.0, 1.0], [5.0, 2.0], [4.0, 0.0]],
            },
            Reference::PiecewiseLinear { knots: vec![] },
            Reference::Ramp {
                value_at_zero: 0.0,
                slope_per_s: f64::INFINITY,
            },
        ];
        for r in bad {
            assert!(r.validate().is_err(), "{r:?} accepted");
        }
        assert!(matches!(
            Spline::new(&[[0.0, 0.0], [0.0, 1.0]], SplineBoundary::Clamped),
            Err(ReferenceError::UnsortedKnots { index: 1, .. })
        ));
    }

    #[test]
    fn references_deserialize_from_toml_by_kind() {
        #[derive(Deserialize)]
        struct File {
            path: ReferenceSet,
        }
        let text = r#"
            [path.z]
            kind = "sine"
            offset = 2.0
            amplitude = 0.5
            period_s = 20.0

            [path.yaw]
            kind = "spline"
            knots = [[0.0, 0.0], [10.0, 1.0], [20.0, 0.5]]

            [path.x]
            kind = "piecewise-linear"
            knots = [[0.0, 0.0], [60.0, 4.0]]
        "#;
        let f: File = toml::from_str(text).unwrap();
        assert_eq!(f.path.z, Some(paper_depth_sine()));
        assert!(matches!(f.path.yaw, Some(Reference::Spline(_))));
        assert_relative_eq!(f.path.sample(10.0).axes[axis::YAW].value, 1.0);
        f.path.validate().unwrap();

        for bad in [
            "kind = \"sine\"\noffset = 0.0\namplitude = 1.0\nperiod_s = 2.0\nfreq = 1.0",
            "kind = \"spline\"\nknots = [[0.0, 0.0], [1.0, 1.0]]\nextra = 1",
            "kind = \"spline\"\nknots = [[1.0, 0.0], [0.0, 1.0]]",
            "kind = \"helix\"",
        ] {
            assert!(toml::from_str::<Reference>(bad).is_err(), "accepted: {bad}");
        }
        // Round trip through JSON keeps a spline.
        let s = Reference::spline(&[[0.0, 1.0], [2.0, 3.0]]).unwrap();
        let back: Reference = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn angle_error_takes_the_short_way() {
        assert_relative_eq!(
            angle_error(170f64.to_radians(), (-170f64).to_radians()),
            (-20f64).to_radians(),
            epsilon = 1e-12
        );
    }
}

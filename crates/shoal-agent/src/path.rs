//! The domain ↔ wire boundary of paths: what the controllers track
//! ([`shoal_control::Reference`], [`ReferenceSet`]) to and from the wire
//! ([`shoal_msgs::Reference`], [`PathAxes`]), and the bounds of a reference over a path's
//! duration.
//!
//! The wire form mirrors shoal-control's enum variant for variant, so the conversion is 1:1
//! and bit-exact both ways; a test below checks that the two JSON forms are interchangeable.

use shoal_control::reference::{
    ReferenceError, Spline, SplineBoundary as CtrlBoundary, SplineSpec,
};
use shoal_control::{Reference as CtrlRef, ReferenceSet};
use shoal_msgs::{Axis, PathAxes, Reference as WireRef, SplineBoundary};

/// The controller-side reference for a wire reference (builds a spline's curvatures).
pub fn to_control(r: &WireRef) -> Result<CtrlRef, ReferenceError> {
    Ok(match r {
        WireRef::Constant { value } => CtrlRef::Constant { value: *value },
        WireRef::Ramp {
            value_at_zero,
            slope_per_s,
        } => CtrlRef::Ramp {
            value_at_zero: *value_at_zero,
            slope_per_s: *slope_per_s,
        },
        WireRef::Sine {
            offset,
            amplitude,
            period_s,
            phase_rad,
        } => CtrlRef::Sine {
            offset: *offset,
            amplitude: *amplitude,
            period_s: *period_s,
            phase_rad: *phase_rad,
        },
        WireRef::PiecewiseLinear { knots } => CtrlRef::PiecewiseLinear {
            knots: knots.clone(),
        },
        WireRef::Spline { knots, boundary } => CtrlRef::Spline(Spline::new(
            knots,
            match boundary {
                SplineBoundary::Clamped => CtrlBoundary::Clamped,
                SplineBoundary::Natural => CtrlBoundary::Natural,
            },
        )?),
    })
}

/// The controller-side reference set of a path's axes; errors name the axis.
pub fn to_reference_set(axes: &PathAxes) -> Result<ReferenceSet, (Axis, ReferenceError)> {
    let conv = |a: Axis| axes.get(a).map(to_control).transpose().map_err(|e| (a, e));
    Ok(ReferenceSet {
        x: conv(Axis::X)?,
        y: conv(Axis::Y)?,
        z: conv(Axis::Z)?,
        roll: conv(Axis::Roll)?,
        pitch: conv(Axis::Pitch)?,
        yaw: conv(Axis::Yaw)?,
    })
}

/// The wire form of a controller reference (the same numbers). A spline's knots go out as
/// they are; only its computed curvatures stay behind.
pub fn to_wire(r: &CtrlRef) -> WireRef {
    match r {
        CtrlRef::Constant { value } => WireRef::Constant { value: *value },
        CtrlRef::Ramp {
            value_at_zero,
            slope_per_s,
        } => WireRef::Ramp {
            value_at_zero: *value_at_zero,
            slope_per_s: *slope_per_s,
        },
        CtrlRef::Sine {
            offset,
            amplitude,
            period_s,
            phase_rad,
        } => WireRef::Sine {
            offset: *offset,
            amplitude: *amplitude,
            period_s: *period_s,
            phase_rad: *phase_rad,
        },
        CtrlRef::PiecewiseLinear { knots } => WireRef::PiecewiseLinear {
            knots: knots.clone(),
        },
        CtrlRef::Spline(s) => {
            let spec = SplineSpec::from(s.clone());
            WireRef::Spline {
                knots: spec.knots,
                boundary: match spec.boundary {
                    CtrlBoundary::Clamped => SplineBoundary::Clamped,
                    CtrlBoundary::Natural => SplineBoundary::Natural,
                },
            }
        }
    }
}

/// The wire axes of a reference set.
pub fn to_path_axes(set: &ReferenceSet) -> PathAxes {
    let w = |r: &Option<CtrlRef>| r.as_ref().map(to_wire);
    PathAxes {
        x: w(&set.x),
        y: w(&set.y),
        z: w(&set.z),
        roll: w(&set.roll),
        pitch: w(&set.pitch),
        yaw: w(&set.yaw),
    }
}

/// Range of x_d over τ ∈ [0, duration], and suprema of |ẋ_d|, |ẍ_d|.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min_value: f64,
    pub max_value: f64,
    pub max_rate: f64,
    /// Away from the knots of a piecewise-linear reference, where ẍ_d is a Dirac.
    pub max_accel: f64,
}

/// Grid points over the duration for references whose extrema lie between samples.
const GRID: usize = 2048;

/// Bounds of `r` over τ ∈ [0, `duration_s`]. The derivative bounds are shoal-control's (over
/// all τ, so conservative). The value range is exact for constants, ramps, sines and
/// piecewise-linear references (extrema at the window's ends, at knots or at the sine's
/// crests inside the window); for splines it is the range over a grid of [`GRID`] steps
/// widened by sup|ẋ_d| · h / 2, which encloses the true range.
pub fn bounds(r: &CtrlRef, duration_s: f64) -> Result<Bounds, ReferenceError> {
    let b = r.validate()?;
    let mut range = (f64::INFINITY, f64::NEG_INFINITY);
    let mut value = |v: f64| range = (range.0.min(v), range.1.max(v));
    let at = |t: f64| r.sample(t).value;
    value(at(0.0));
    value(at(duration_s));
    let in_window = |t: &f64| (0.0..=duration_s).contains(t);
    let mut widen = 0.0;
    match r {
        CtrlRef::Constant { .. } | CtrlRef::Ramp { .. } => {}
        CtrlRef::PiecewiseLinear { knots } => {
            knots
                .iter()
                .map(|k| k[0])
                .filter(in_window)
                .for_each(|t| value(at(t)));
        }
        CtrlRef::Sine {
            offset,
            amplitude,
            period_s,
            phase_rad,
        } => {
            // Crests and troughs sit at phase π/2 + kπ, where the value is offset ± amplitude.
            let (pi, half) = (std::f64::consts::PI, std::f64::consts::FRAC_PI_2);
            let w = std::f64::consts::TAU / period_s;
            let k_lo = ((phase_rad - half) / pi).ceil();
            let k_hi = ((w * duration_s + phase_rad - half) / pi).floor();
            let mut k = k_lo;
            while k <= k_hi.min(k_lo + 1.0) {
                let sign = if k.rem_euclid(2.0) == 0.0 { 1.0 } else { -1.0 };
                value(offset + amplitude * sign);
                k += 1.0;
            }
        }
        CtrlRef::Spline(s) => {
            s.knots()
                .map(|k| k.0)
                .filter(in_window)
                .for_each(|t| value(at(t)));
            let h = duration_s / GRID as f64;
            (1..GRID).for_each(|k| value(at(k as f64 * h)));
            widen = b.max_abs_rate * h / 2.0;
        }
    }
    Ok(Bounds {
        min_value: range.0 - widen,
        max_value: range.1 + widen,
        max_rate: b.max_abs_rate,
        max_accel: b.max_abs_accel,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wire_examples() -> Vec<WireRef> {
        vec![
            WireRef::Constant { value: 2.0 },
            WireRef::Ramp {
                value_at_zero: 0.5,
                slope_per_s: -0.1,
            },
            WireRef::Sine {
                offset: 2.0,
                amplitude: 0.5,
                period_s: 20.0,
                phase_rad: 0.3,
            },
            WireRef::PiecewiseLinear {
                knots: vec![[0.0, 0.0], [60.0, 4.0], [70.0, 4.0], [90.0, 2.5]],
            },
            WireRef::Spline {
                knots: vec![[0.0, 0.0], [10.0, 3.0], [25.0, 1.0], [40.0, 4.0]],
                boundary: SplineBoundary::Clamped,
            },
            WireRef::Spline {
                knots: vec![[0.0, 0.0], [1.0, 1.0], [3.0, -1.0]],
                boundary: SplineBoundary::Natural,
            },
        ]
    }

    /// The wire JSON of each variant parses as shoal-control's reference and back, and the
    /// conversion evaluates identically.
    #[test]
    fn wire_and_control_forms_are_one() {
        for w in wire_examples() {
            let json = serde_json::to_string(&w).unwrap();
            let from_json: CtrlRef =
                serde_json::from_str(&json).unwrap_or_else(|e| panic!("{json}: {e}"));
            let converted = to_control(&w).unwrap();
            assert_eq!(from_json, converted, "{json}");
            let back: WireRef =
                serde_json::from_str(&serde_json::to_string(&converted).unwrap()).unwrap();
            assert_eq!(back, w);
            for t in [0.0, 3.3, 17.0, 55.5] {
                assert_eq!(from_json.sample(t), converted.sample(t));
            }
        }
    }

    #[test]
    fn reference_sets_keep_their_axes() {
        let axes = PathAxes {
            z: Some(WireRef::Constant { value: 2.0 }),
            yaw: Some(WireRef::Constant { value: 1.0 }),
            ..PathAxes::default()
        };
        let set = to_reference_set(&axes).unwrap();
        let t = set.sample(0.0);
        assert_eq!(t.axes[Axis::Z.index()].value, 2.0);
        assert_eq!(t.axes[Axis::Yaw.index()].value, 1.0);
        assert!(set.x.is_none());
    }

    #[test]
    fn value_ranges_over_the_window() {
        let b = |w: WireRef, d: f64| bounds(&to_control(&w).unwrap(), d).unwrap();
        let r = b(
            WireRef::Ramp {
                value_at_zero: 1.0,
                slope_per_s: -0.1,
            },
            30.0,
        );
        assert!((r.min_value + 2.0).abs() < 1e-12 && r.max_value == 1.0 && r.max_rate == 0.1);
        let p = b(
            WireRef::PiecewiseLinear {
                knots: vec![[0.0, 0.0], [60.0, 4.0], [70.0, 4.0], [90.0, 9.0]],
            },
            70.0,
        );
        assert_eq!((p.min_value, p.max_value), (0.0, 4.0));
        let s = b(
            WireRef::Sine {
                offset: 2.0,
                amplitude: 0.5,
                period_s: 20.0,
                phase_rad: 0.0,
            },
            100.0,
        );
        assert_eq!((s.min_value, s.max_value), (1.5, 2.5));
        // A sine over a quarter period only rises to its peak.
        let q = b(
            WireRef::Sine {
                offset: 0.0,
                amplitude: 1.0,
                period_s: 40.0,
                phase_rad: 0.0,
            },
            10.0,
        );
        assert_eq!((q.min_value, q.max_value), (0.0, 1.0));
        // A negative amplitude over half a period only falls.
        let n = b(
            WireRef::Sine {
                offset: 0.0,
                amplitude: -1.0,
                period_s: 40.0,
                phase_rad: 0.0,
            },
            20.0,
        );
        assert!(n.min_value == -1.0 && n.max_value.abs() < 1e-15, "{n:?}");
        let sp = b(
            WireRef::Spline {
                knots: vec![[0.0, 0.0], [10.0, 3.0], [25.0, 1.0], [40.0, 4.0]],
                boundary: SplineBoundary::Clamped,
            },
            40.0,
        );
        assert!(
            sp.min_value <= 0.0 && sp.max_value >= 4.0 && sp.max_value < 4.1,
            "{sp:?}"
        );
    }
}

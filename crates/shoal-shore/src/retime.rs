//! Re-timing a path: the rest of a path from a later start epoch.
//!
//! A vehicle that rejoins a mission (or is assigned late) cannot be given a start epoch in the
//! past: agents refuse one beyond their tolerance (`start_in_past`). It gets instead the same
//! path advanced by `offset_s`: x'_d(τ) = x_d(τ + offset_s), from the epoch
//! `start + offset_s`, for `duration − offset_s`. At every fleet time t after the new epoch,
//! x'_d(t − start − offset_s) = x_d(t − start): the vehicle is asked to be exactly where the
//! original plan had it, so the deconfliction of the original plan still holds.
//!
//! Every reference kind shifts exactly: a sine by its phase, a ramp by its value at zero, knots
//! by their times (a cubic spline through shifted knots is the shifted spline).

use std::f64::consts::TAU;

use shoal_msgs::{PathAxes, Reference};

/// x_d(τ + offset_s) as a reference of τ.
pub fn advance(r: &Reference, offset_s: f64) -> Reference {
    let shift = |knots: &[[f64; 2]]| knots.iter().map(|k| [k[0] - offset_s, k[1]]).collect();
    match r {
        Reference::Constant { value } => Reference::Constant { value: *value },
        Reference::Ramp {
            value_at_zero,
            slope_per_s,
        } => Reference::Ramp {
            value_at_zero: value_at_zero + slope_per_s * offset_s,
            slope_per_s: *slope_per_s,
        },
        Reference::Sine {
            offset,
            amplitude,
            period_s,
            phase_rad,
        } => Reference::Sine {
            offset: *offset,
            amplitude: *amplitude,
            period_s: *period_s,
            phase_rad: (phase_rad + TAU * offset_s / period_s).rem_euclid(TAU),
        },
        Reference::PiecewiseLinear { knots } => Reference::PiecewiseLinear {
            knots: shift(knots),
        },
        Reference::Spline { knots, boundary } => Reference::Spline {
            knots: shift(knots),
            boundary: *boundary,
        },
    }
}

/// Every axis advanced by `offset_s`.
pub fn advance_axes(axes: &PathAxes, offset_s: f64) -> PathAxes {
    let f = |r: &Option<Reference>| r.as_ref().map(|r| advance(r, offset_s));
    PathAxes {
        x: f(&axes.x),
        y: f(&axes.y),
        z: f(&axes.z),
        roll: f(&axes.roll),
        pitch: f(&axes.pitch),
        yaw: f(&axes.yaw),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_agent::path::to_control;
    use shoal_msgs::SplineBoundary;

    #[test]
    fn advanced_references_are_the_same_curve() {
        let refs = [
            Reference::Constant { value: 2.0 },
            Reference::Ramp {
                value_at_zero: 0.5,
                slope_per_s: -0.1,
            },
            Reference::Sine {
                offset: 2.0,
                amplitude: 0.5,
                period_s: 20.0,
                phase_rad: 0.3,
            },
            Reference::PiecewiseLinear {
                knots: vec![[0.0, 0.0], [60.0, 4.0], [70.0, 4.0], [90.0, 2.5]],
            },
            Reference::Spline {
                knots: vec![[0.0, 0.0], [10.0, 3.0], [25.0, 1.0], [40.0, 4.0]],
                boundary: SplineBoundary::Clamped,
            },
            Reference::Spline {
                knots: vec![[0.0, 0.0], [1.0, 1.0], [3.0, -1.0]],
                boundary: SplineBoundary::Natural,
            },
        ];
        for r in &refs {
            let orig = to_control(r).unwrap();
            for offset in [0.0, 0.7, 13.0, 65.0] {
                let adv = to_control(&advance(r, offset)).unwrap();
                for tau in [0.0, 1.3, 7.9, 22.0, 41.0] {
                    let (a, b) = (adv.sample(tau), orig.sample(tau + offset));
                    for (x, y) in [(a.value, b.value), (a.rate, b.rate), (a.accel, b.accel)] {
                        assert!(
                            (x - y).abs() < 1e-9,
                            "{r:?} +{offset} at {tau}: {a:?} vs {b:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn axes_advance_together() {
        let axes = PathAxes {
            z: Some(Reference::Ramp {
                value_at_zero: 1.0,
                slope_per_s: 0.1,
            }),
            ..PathAxes::default()
        };
        let a = advance_axes(&axes, 5.0);
        assert_eq!(
            a.z,
            Some(Reference::Ramp {
                value_at_zero: 1.5,
                slope_per_s: 0.1
            })
        );
        assert!(a.yaw.is_none());
    }
}

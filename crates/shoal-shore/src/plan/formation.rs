//! Formations: a follower flies its leader's path translated by a fixed offset in the earth
//! frame, optionally later by `delay_s` (in trail). A translation in space and time changes no
//! speed and no acceleration, and keeps the distance to the leader at |offset| at every instant
//! when `delay_s` is 0 (deconfliction still checks every pair).

use serde::{Deserialize, Serialize};
use shoal_msgs::{PathAxes, Reference};

use crate::retime::advance;

/// `pattern = { kind = "formation", leader = "rov1", offset_ned_m = [0.0, 2.0, 0.0] }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Formation {
    /// The vehicle whose path this one follows (itself planned any way, a formation too).
    pub leader: String,
    /// (north, east, down) from the leader, m.
    pub offset_ned_m: [f64; 3],
    /// How much later than the leader, s (>= 0).
    #[serde(default)]
    pub delay_s: f64,
}

/// `r` + `by` (every value moved, no derivative changed).
pub fn offset(r: &Reference, by: f64) -> Reference {
    let knots = |k: &[[f64; 2]]| k.iter().map(|k| [k[0], k[1] + by]).collect();
    match r {
        Reference::Constant { value } => Reference::Constant { value: value + by },
        Reference::Ramp {
            value_at_zero,
            slope_per_s,
        } => Reference::Ramp {
            value_at_zero: value_at_zero + by,
            slope_per_s: *slope_per_s,
        },
        Reference::Sine {
            offset,
            amplitude,
            period_s,
            phase_rad,
        } => Reference::Sine {
            offset: offset + by,
            amplitude: *amplitude,
            period_s: *period_s,
            phase_rad: *phase_rad,
        },
        Reference::PiecewiseLinear { knots: k } => Reference::PiecewiseLinear { knots: knots(k) },
        Reference::Spline { knots: k, boundary } => Reference::Spline {
            knots: knots(k),
            boundary: *boundary,
        },
    }
}

/// The follower's axes: the leader's, moved by `offset_ned_m` on x, y, z and `delay_s` later
/// (x_f(τ) = x_l(τ − delay) + offset); attitude axes as the leader's, delayed.
pub fn follow(leader: &PathAxes, f: &Formation) -> PathAxes {
    let move_by =
        |r: &Option<Reference>, by: f64| r.as_ref().map(|r| offset(&advance(r, -f.delay_s), by));
    PathAxes {
        x: move_by(&leader.x, f.offset_ned_m[0]),
        y: move_by(&leader.y, f.offset_ned_m[1]),
        z: move_by(&leader.z, f.offset_ned_m[2]),
        roll: move_by(&leader.roll, 0.0),
        pitch: move_by(&leader.pitch, 0.0),
        yaw: move_by(&leader.yaw, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_agent::path::to_reference_set;
    use shoal_msgs::SplineBoundary;

    #[test]
    fn a_follower_is_its_leader_moved_in_space_and_time() {
        let leader = PathAxes {
            x: Some(Reference::Spline {
                knots: vec![[0.0, 0.0], [10.0, 3.0], [20.0, 1.0]],
                boundary: SplineBoundary::Clamped,
            }),
            y: Some(Reference::Sine {
                offset: 0.0,
                amplitude: 1.0,
                period_s: 20.0,
                phase_rad: 0.0,
            }),
            z: Some(Reference::Constant { value: 1.0 }),
            yaw: Some(Reference::Ramp {
                value_at_zero: 0.0,
                slope_per_s: 0.1,
            }),
            ..PathAxes::default()
        };
        let f = Formation {
            leader: "l".into(),
            offset_ned_m: [-2.0, 1.0, 0.5],
            delay_s: 3.0,
        };
        let (l, w) = (
            to_reference_set(&leader).unwrap(),
            to_reference_set(&follow(&leader, &f)).unwrap(),
        );
        for tau in [3.0, 5.5, 12.0, 22.9] {
            let (a, b) = (l.sample(tau - 3.0), w.sample(tau));
            for i in 0..6 {
                let by = if i < 3 { f.offset_ned_m[i] } else { 0.0 };
                assert!((b.axes[i].value - a.axes[i].value - by).abs() < 1e-9);
                assert!((b.axes[i].rate - a.axes[i].rate).abs() < 1e-9);
            }
        }
    }
}

//! A transit through timed waypoints (`pattern = { kind = "transit", ... }`): on each of
//! north, east and down, the clamped cubic spline through the waypoints — C², at rest at the
//! first and the last waypoint, passing every waypoint at its time. That spline is the wire's
//! own `spline` reference, so the vehicle tracks exactly the curve whose speed and
//! acceleration the shore measured ([`super::kinematics`]) and checked against the vehicle's
//! limits ([`crate::limits`]); a transit that asks too much is refused with the leg, the time
//! and what it would take.

use serde::{Deserialize, Serialize};
use shoal_msgs::reference::MAX_KNOTS;
use shoal_msgs::{PathAxes, Reference, SplineBoundary};

use super::{Start, finite};
use crate::mission::Problem;

/// Timed waypoints `[t_s, north_m, east_m, down_m]`, t from the path's start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transit {
    pub waypoints: Vec<[f64; 4]>,
    /// A fixed heading, rad (default: the path does not drive yaw).
    #[serde(default)]
    pub heading_rad: Option<f64>,
}

impl Transit {
    /// The axes, and the waypoint times (for messages). A vehicle with a start is at its
    /// start at t = 0: a first waypoint after t = 0 is preceded by the start; one at t = 0 must
    /// be the start.
    pub fn axes(&self, start: &Start) -> Result<(PathAxes, Vec<f64>), Problem> {
        let mut wps = self.waypoints.clone();
        for (i, w) in wps.iter().enumerate() {
            finite(&format!("waypoints[{i}]"), w)?;
            if w[3] < 0.0 {
                return Err(Problem::new(
                    format!("waypoints[{i}][3]"),
                    format!("depth {} m is above the surface", w[3]),
                ));
            }
        }
        if wps.len() < 2 {
            return Err(Problem::new(
                "waypoints",
                format!("needs at least 2 waypoints, got {}", wps.len()),
            ));
        }
        if wps[0][0] < 0.0 {
            return Err(Problem::new(
                "waypoints[0][0]",
                format!(
                    "the first waypoint's time must be >= 0 s, got {}",
                    wps[0][0]
                ),
            ));
        }
        for i in 1..wps.len() {
            if wps[i][0] <= wps[i - 1][0] {
                return Err(Problem::new(
                    format!("waypoints[{i}][0]"),
                    format!(
                        "waypoint times must increase: {} s follows {} s",
                        wps[i][0],
                        wps[i - 1][0]
                    ),
                ));
            }
        }
        if let Some(h) = self.heading_rad {
            finite("heading_rad", &[h])?;
        }
        if let Some(p) = start.ned_m {
            if wps[0][0] > 0.0 {
                wps.insert(0, [0.0, p[0], p[1], p[2]]);
            } else if super::route::distance(p, [wps[0][1], wps[0][2], wps[0][3]]) > 1e-6 {
                return Err(Problem::new(
                    "waypoints[0]",
                    format!(
                        "the vehicle starts at start_ned_m = {p:?}: a waypoint at t = 0 must be there (or give the first one a later time)"
                    ),
                ));
            }
        }
        if wps.len() > MAX_KNOTS {
            return Err(Problem::new(
                "waypoints",
                format!("at most {MAX_KNOTS} waypoints, got {}", wps.len()),
            ));
        }
        let axis = |i: usize| -> Reference {
            let v0 = wps[0][i];
            if wps.iter().all(|w| w[i] == v0) {
                Reference::Constant { value: v0 }
            } else {
                Reference::Spline {
                    knots: wps.iter().map(|w| [w[0], w[i]]).collect(),
                    boundary: SplineBoundary::Clamped,
                }
            }
        };
        let axes = PathAxes {
            x: Some(axis(1)),
            y: Some(axis(2)),
            z: Some(axis(3)),
            yaw: self.heading_rad.map(|value| Reference::Constant { value }),
            ..PathAxes::default()
        };
        Ok((axes, wps.iter().map(|w| w[0]).collect()))
    }
}

/// Which leg of `times` holds path time `t_s`: "between waypoints i and i+1 (t = a–b s)".
pub fn leg(times: &[f64], t_s: f64) -> String {
    let i = times
        .partition_point(|&t| t <= t_s)
        .saturating_sub(1)
        .min(times.len().saturating_sub(2));
    match (times.get(i), times.get(i + 1)) {
        (Some(a), Some(b)) => format!("between waypoints {i} and {} (t = {a}–{b} s)", i + 1),
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::kinematics::kinematics;
    use shoal_agent::path::to_reference_set;

    #[test]
    fn waypoints_are_passed_at_their_times_and_the_ends_are_at_rest() {
        let t = Transit {
            waypoints: vec![
                [0.0, 0.0, 0.0, 1.0],
                [20.0, 4.0, 0.0, 1.0],
                [40.0, 4.0, 3.0, 2.0],
                [60.0, 0.0, 3.0, 1.0],
            ],
            heading_rad: Some(0.0),
        };
        let (axes, times) = t.axes(&Start::default()).unwrap();
        assert_eq!(times, [0.0, 20.0, 40.0, 60.0]);
        let set = to_reference_set(&axes).unwrap();
        for w in &t.waypoints {
            let s = set.sample(w[0]);
            for i in 0..3 {
                assert!((s.axes[i].value - w[i + 1]).abs() < 1e-12);
            }
        }
        for t in [0.0, 60.0] {
            let s = set.sample(t);
            assert!((0..3).all(|i| s.axes[i].rate.abs() < 1e-12));
        }
        let k = kinematics(&set, 60.0);
        assert!(k.speed.value > 0.2 && k.speed.value < 0.5, "{k:?}");
        assert!(leg(&times, 45.0).contains("between waypoints 2 and 3"));
    }

    #[test]
    fn bad_waypoints_name_the_field() {
        let bad = |wps: Vec<[f64; 4]>| {
            Transit {
                waypoints: wps,
                heading_rad: None,
            }
            .axes(&Start::default())
            .unwrap_err()
            .field
        };
        assert_eq!(bad(vec![[0.0, 0.0, 0.0, 1.0]]), "waypoints");
        assert_eq!(
            bad(vec![[0.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]]),
            "waypoints[1][0]"
        );
        assert_eq!(
            bad(vec![[0.0, 0.0, 0.0, 1.0], [5.0, 1.0, 0.0, -1.0]]),
            "waypoints[1][3]"
        );
        let start = Start {
            ned_m: Some([1.0, 1.0, 1.0]),
            yaw_rad: None,
        };
        let t = Transit {
            waypoints: vec![[0.0, 0.0, 0.0, 1.0], [5.0, 1.0, 0.0, 1.0]],
            heading_rad: None,
        };
        assert_eq!(t.axes(&start).unwrap_err().field, "waypoints[0]");
        let t = Transit {
            waypoints: vec![[10.0, 0.0, 0.0, 1.0], [20.0, 1.0, 0.0, 1.0]],
            heading_rad: None,
        };
        let (_, times) = t.axes(&start).unwrap();
        assert_eq!(times, [0.0, 10.0, 20.0]);
    }
}

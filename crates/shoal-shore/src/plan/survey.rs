//! The lawnmower survey of a rectangle at a depth.
//!
//! Lanes run along north (or east) across the rectangle, evenly spaced at most `spacing_m`
//! apart, each centred in its own swath: n = ⌈W / spacing⌉ lanes of width W / n. A lane runs
//! from `turn_radius_m` inside one edge to `turn_radius_m` inside the other, and a U-turn of
//! that radius joins it to the next (a half circle when the lanes are 2r apart; else a quarter
//! circle, a straight line across and a quarter circle), so the whole route stays inside the
//! rectangle. Lanes alternate direction; the first runs from the south (west) edge.
//!
//! The route is one track, from rest to rest at `speed_m_s` with ramps of `accel_m_s2`
//! (default V²/r, the acceleration the turns already ask), after a straight approach from the
//! vehicle's start if it has one. Heading along the track by default, turning in place at V/r
//! (the turns' own rate) where the approach and the first lane differ.

use std::f64::consts::{FRAC_PI_2, PI};

use serde::{Deserialize, Serialize};

use super::route::{Heading, Move, Profile, Route, distance};
use super::{Motion, Start, positive};
use crate::mission::Problem;

/// The axis the lanes run along.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LaneAxis {
    #[default]
    North,
    East,
}

/// A lawnmower survey (a vehicle's `pattern = { kind = "lawnmower", ... }`, or a
/// `[[surveys]]` entry's `lawnmower`, split among its vehicles).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lawnmower {
    /// [min, max] north of the rectangle, m.
    pub north_m: [f64; 2],
    /// [min, max] east, m.
    pub east_m: [f64; 2],
    pub depth_m: f64,
    /// Largest distance between two lanes, m.
    pub spacing_m: f64,
    /// Cruise speed along the lanes, m/s.
    pub speed_m_s: f64,
    /// Radius of the turns between lanes, m (at most half the lane spacing).
    pub turn_radius_m: f64,
    /// `north` (default) or `east`.
    #[serde(default)]
    pub lanes_along: LaneAxis,
    /// Acceleration of the ramps at the start and the end, m/s² (default speed² / radius).
    #[serde(default)]
    pub accel_m_s2: Option<f64>,
    /// A fixed heading, rad (default: along the track).
    #[serde(default)]
    pub heading_rad: Option<f64>,
    /// Largest time between two knots of the path, s (default 1 s).
    #[serde(default)]
    pub knot_interval_s: Option<f64>,
}

/// The lanes: their cross-track positions (east for lanes along north) and their spacing.
#[derive(Debug, Clone, PartialEq)]
pub struct Lanes {
    pub cross_m: Vec<f64>,
    pub spacing_m: f64,
}

impl Lawnmower {
    /// Checks the numbers; errors name the field (relative to this table).
    pub fn validate(&self) -> Result<(), Problem> {
        for (f, r) in [("north_m", self.north_m), ("east_m", self.east_m)] {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                return Err(Problem::new(
                    f,
                    format!("must be [min, max] with min < max, got {r:?}"),
                ));
            }
        }
        if !(self.depth_m.is_finite() && self.depth_m >= 0.0) {
            return Err(Problem::new(
                "depth_m",
                format!("must be a finite depth >= 0 m, got {}", self.depth_m),
            ));
        }
        positive("spacing_m", self.spacing_m)?;
        positive("speed_m_s", self.speed_m_s)?;
        positive("turn_radius_m", self.turn_radius_m)?;
        if let Some(a) = self.accel_m_s2 {
            positive("accel_m_s2", a)?;
        }
        if let Some(h) = self.heading_rad
            && !h.is_finite()
        {
            return Err(Problem::new("heading_rad", "must be finite"));
        }
        if let Some(k) = self.knot_interval_s {
            positive("knot_interval_s", k)?;
        }
        let (along, _) = self.extents();
        let r = self.turn_radius_m;
        if along[1] - along[0] <= 2.0 * r {
            return Err(Problem::new(
                "turn_radius_m",
                format!(
                    "the lanes are {} m long: turns of {r} m at both ends leave no lane (the route stays inside the rectangle)",
                    along[1] - along[0]
                ),
            ));
        }
        Ok(())
    }

    /// ([min, max] along the lanes, [min, max] across them).
    fn extents(&self) -> ([f64; 2], [f64; 2]) {
        match self.lanes_along {
            LaneAxis::North => (self.north_m, self.east_m),
            LaneAxis::East => (self.east_m, self.north_m),
        }
    }

    /// Every lane of the rectangle.
    pub fn lanes(&self) -> Lanes {
        let (_, cross) = self.extents();
        let w = cross[1] - cross[0];
        let n = ((w / self.spacing_m) - 1e-9).ceil().max(1.0) as usize;
        let d = w / n as f64;
        Lanes {
            cross_m: (0..n).map(|k| cross[0] + (k as f64 + 0.5) * d).collect(),
            spacing_m: d,
        }
    }

    /// (north, east, down) of a point `along` the lanes at `cross`.
    fn point(&self, along: f64, cross: f64) -> [f64; 3] {
        match self.lanes_along {
            LaneAxis::North => [along, cross, self.depth_m],
            LaneAxis::East => [cross, along, self.depth_m],
        }
    }

    /// Heading of travel along the lanes, forwards (+) or back.
    fn lane_heading(&self, forwards: bool) -> f64 {
        match (self.lanes_along, forwards) {
            (LaneAxis::North, true) => 0.0,
            (LaneAxis::North, false) => PI,
            (LaneAxis::East, true) => FRAC_PI_2,
            (LaneAxis::East, false) => -FRAC_PI_2,
        }
    }

    pub fn motion(&self) -> Motion {
        let v = self.speed_m_s;
        let r = self.turn_radius_m;
        let a = self.accel_m_s2.unwrap_or(v * v / r);
        Motion {
            speed_m_s: v,
            accel_m_s2: a,
            heading: Heading {
                fixed_rad: self.heading_rad,
                rate_rad_s: v / r,
                accel_rad_s2: a / r,
            },
            knot_interval_s: self.knot_interval_s.unwrap_or(1.0),
        }
    }

    /// The route over `lanes` (all of [`Lawnmower::lanes`], or a vehicle's share of them),
    /// from `start` if the vehicle has one. `lanes` holds at least one lane.
    pub fn route(&self, lanes: &Lanes, start: &Start) -> Result<Route, Problem> {
        let r = self.turn_radius_m;
        if lanes.cross_m.len() > 1 && lanes.spacing_m < 2.0 * r - 1e-9 {
            return Err(Problem::new(
                "turn_radius_m",
                format!(
                    "a U-turn of radius {r} m joins lanes at least {} m apart; these are {:.3} m apart (spacing_m)",
                    2.0 * r,
                    lanes.spacing_m
                ),
            ));
        }
        let m = self.motion();
        let (along, _) = self.extents();
        let (a0, a1) = (along[0] + r, along[1] - r);
        let first = self.point(a0, lanes.cross_m[0]);
        let mut b = start.builder(first, self.lane_heading(true), m.heading);
        if distance(b.position(), first) > 0.0 {
            b.line(first).run(m.speed_m_s, m.accel_m_s2);
        }
        for (k, &c) in lanes.cross_m.iter().enumerate() {
            let forwards = k % 2 == 0;
            let to = if forwards { a1 } else { a0 };
            b.line(self.point(to, c));
            let Some(&next) = lanes.cross_m.get(k + 1) else {
                break;
            };
            // Turn towards the next lane: to starboard if it lies to starboard.
            let psi = self.lane_heading(forwards);
            let across = self.point(to, next);
            let here = self.point(to, c);
            let (dn, de) = (across[0] - here[0], across[1] - here[1]);
            let sigma = (-psi.sin() * dn + psi.cos() * de).signum();
            let gap = (next - c).abs();
            if gap - 2.0 * r <= 1e-9 {
                b.arc(psi, r, sigma * PI);
            } else {
                b.arc(psi, r, sigma * FRAC_PI_2);
                let p = b.position();
                let dir = psi + sigma * FRAC_PI_2;
                let l = gap - 2.0 * r;
                b.line([p[0] + l * dir.cos(), p[1] + l * dir.sin(), p[2]]);
                b.arc(dir, r, sigma * FRAC_PI_2);
            }
        }
        b.run(m.speed_m_s, m.accel_m_s2);
        Ok(b.finish())
    }
}

impl Lawnmower {
    /// Route time at which each lane of `lanes` ends, on [`Lawnmower::route`] from `start`:
    /// the route over the first k + 1 lanes is the same track up to the end of lane k, so its
    /// length is where lane k ends along the whole route's track, and the whole track's
    /// profile gives the time it gets there.
    pub fn lane_end_times_s(&self, lanes: &Lanes, start: &Start) -> Result<Vec<f64>, Problem> {
        let track = |r: &Route| match r.moves.last() {
            Some((t0, Move::Track { profile, .. })) => Some((*t0, *profile)),
            _ => None,
        };
        let whole = self.route(lanes, start)?;
        let (t0, profile) = track(&whole).expect("a lawnmower route ends with its lanes' track");
        (1..=lanes.cross_m.len())
            .map(|n| {
                let prefix = Lanes {
                    cross_m: lanes.cross_m[..n].to_vec(),
                    spacing_m: lanes.spacing_m,
                };
                let (_, p) = track(&self.route(&prefix, start)?).expect("a lanes' track");
                Ok(t0 + time_at_length(&profile, p.length))
            })
            .collect()
    }
}

/// The time a profile reaches `length` (bisection: distance grows with time).
fn time_at_length(p: &Profile, length: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, p.duration_s);
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if p.at(mid) < length {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn tank_survey() -> Lawnmower {
        Lawnmower {
            north_m: [-4.0, 4.0],
            east_m: [-2.0, 2.0],
            depth_m: 1.5,
            spacing_m: 1.0,
            speed_m_s: 0.25,
            turn_radius_m: 0.5,
            lanes_along: LaneAxis::North,
            accel_m_s2: None,
            heading_rad: None,
            knot_interval_s: None,
        }
    }

    #[test]
    fn lanes_cover_the_rectangle_evenly() {
        let s = tank_survey();
        let l = s.lanes();
        assert_eq!(l.cross_m, [-1.5, -0.5, 0.5, 1.5]);
        assert_eq!(l.spacing_m, 1.0);
        let s = Lawnmower {
            spacing_m: 1.5,
            ..tank_survey()
        };
        // 4 m at most 1.5 m apart: 3 lanes 4/3 m apart.
        let l = s.lanes();
        assert_eq!(l.cross_m.len(), 3);
        assert!((l.spacing_m - 4.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn the_route_stays_inside_and_visits_every_lane() {
        for along in [LaneAxis::North, LaneAxis::East] {
            let s = Lawnmower {
                lanes_along: along,
                spacing_m: 1.5,
                ..tank_survey()
            };
            let lanes = s.lanes();
            let r = s.route(&lanes, &Start::default()).unwrap();
            let n = 4000;
            let mut visited = vec![false; lanes.cross_m.len()];
            for k in 0..=n {
                let p = r.at(r.duration_s() * k as f64 / n as f64);
                assert!(
                    (-4.0 - 1e-9..=4.0 + 1e-9).contains(&p[0]),
                    "{along:?} {p:?}"
                );
                assert!(
                    (-2.0 - 1e-9..=2.0 + 1e-9).contains(&p[1]),
                    "{along:?} {p:?}"
                );
                assert_eq!(p[2], 1.5);
                let cross = if along == LaneAxis::North { p[1] } else { p[0] };
                for (i, c) in lanes.cross_m.iter().enumerate() {
                    if (cross - c).abs() < 1e-9 {
                        visited[i] = true;
                    }
                }
            }
            assert!(visited.iter().all(|v| *v), "{along:?}: {visited:?}");
            // Headings continuous: no jump between samples beyond what V/r allows.
            let dt = r.duration_s() / n as f64;
            for k in 0..n {
                let (a, b) = (r.at(k as f64 * dt), r.at((k + 1) as f64 * dt));
                assert!((b[3] - a[3]).abs() <= 0.25 / 0.5 * dt * 1.001 + 1e-9);
            }
        }
    }

    #[test]
    fn a_turn_wider_than_the_lanes_is_refused_with_the_reason() {
        let s = Lawnmower {
            turn_radius_m: 0.8,
            ..tank_survey()
        };
        let e = s.route(&s.lanes(), &Start::default()).unwrap_err();
        assert_eq!(e.field, "turn_radius_m");
        assert!(e.message.contains("at least 1.6 m apart"), "{}", e.message);
        let s = Lawnmower {
            turn_radius_m: 4.0,
            ..tank_survey()
        };
        assert_eq!(s.validate().unwrap_err().field, "turn_radius_m");
    }

    #[test]
    fn a_start_elsewhere_is_joined_by_an_approach() {
        let s = tank_survey();
        let start = Start {
            ned_m: Some([-5.0, -1.5, 0.2]),
            yaw_rad: Some(0.0),
        };
        let r = s.route(&s.lanes(), &start).unwrap();
        assert_eq!(r.at(0.0)[..3], [-5.0, -1.5, 0.2]);
        // The approach runs north, straight to the first lane's start at depth.
        let direct = s.route(&s.lanes(), &Start::default()).unwrap();
        assert!(r.duration_s() > direct.duration_s());
        let end = r.end();
        assert!((end[0] - direct.end()[0]).abs() < 1e-9);
    }

    #[test]
    fn lane_end_times_fall_where_the_route_reaches_each_lane_end() {
        let lm = tank_survey();
        let lanes = lm.lanes();
        let start = Start {
            ned_m: Some([-5.0, -1.5, 0.5]),
            yaw_rad: Some(0.0),
        };
        let route = lm.route(&lanes, &start).unwrap();
        let ends = lm.lane_end_times_s(&lanes, &start).unwrap();
        assert_eq!(ends.len(), lanes.cross_m.len());
        assert!(ends.windows(2).all(|w| w[0] < w[1]), "{ends:?}");
        // At rest the distance to go is below f64's resolution for the last ~0.1 ms.
        assert!((ends.last().unwrap() - route.duration_s()).abs() < 1e-3);
        let r = lm.turn_radius_m;
        for (k, (&t, &c)) in ends.iter().zip(&lanes.cross_m).enumerate() {
            let along = if k % 2 == 0 {
                lm.north_m[1] - r
            } else {
                lm.north_m[0] + r
            };
            let p = route.at(t);
            let miss = (p[0] - along).hypot(p[1] - c);
            assert!(
                miss < 1e-6,
                "lane {k} ends {miss} m from its end at t = {t}"
            );
        }
    }
}

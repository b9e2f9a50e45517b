//! Routes: what a planned vehicle does, as geometry and timing, before it becomes a path.
//!
//! A route is a sequence of **moves**, each from rest to rest:
//!
//! - a *track* of straight lines and circular arcs joined with a common tangent, run along its
//!   length with a cruise speed V and cosine ramps at both ends:
//!   v(t) = V (1 − cos(π t / T_r)) / 2 over T_r = π V / (2 a), so the along-track acceleration
//!   is at most a and is zero at rest (a move shorter than the two ramps peaks at
//!   V' = √(2 a L / π)); on an arc of radius r the vehicle also turns at V²/r;
//! - a *turn* in place, yaw from ψ₀ to ψ₁ with the same profile in angle;
//! - a *hold* at a pose.
//!
//! The heading is either fixed or along the track (the tangent's direction, unwrapped, so the
//! yaw reference is continuous; a vertical line keeps the heading it had). Where a track starts
//! with another heading than the vehicle has, [`RouteBuilder`] turns in place first.
//!
//! [`Route::knots`] samples the route every knot interval (each move on its own grid, so a stop
//! is a knot), and [`to_axes`] makes each axis a clamped cubic spline through those samples:
//! C², at rest at both ends, exactly what the agents evaluate. What the spline asks of a vehicle
//! is then measured on the spline itself ([`super::kinematics`]), not assumed from the design.

use std::f64::consts::PI;

use shoal_control::reference::wrap_angle;
use shoal_msgs::reference::MAX_KNOTS;
use shoal_msgs::{PathAxes, Reference, SplineBoundary};

/// One piece of a track: geometry only (the heading is the move's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Segment {
    /// A straight line (north, east, down), m.
    Line { from: [f64; 3], to: [f64; 3] },
    /// A horizontal arc at `depth_m`, entered travelling along `along_rad`, turning the
    /// direction of travel by `turn_rad` (> 0: to starboard, clockwise seen from above).
    Arc {
        center_ne_m: [f64; 2],
        radius_m: f64,
        along_rad: f64,
        turn_rad: f64,
        depth_m: f64,
    },
}

impl Segment {
    pub fn length_m(&self) -> f64 {
        match *self {
            Segment::Line { from, to } => distance(from, to),
            Segment::Arc {
                radius_m, turn_rad, ..
            } => radius_m * turn_rad.abs(),
        }
    }

    /// Position at distance `s` from the start, and how much the direction of travel has
    /// turned by then, rad.
    fn at(&self, s: f64) -> ([f64; 3], f64) {
        match *self {
            Segment::Line { from, to } => {
                let l = distance(from, to);
                let f = if l > 0.0 {
                    (s / l).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                ([0, 1, 2].map(|i| from[i] + f * (to[i] - from[i])), 0.0)
            }
            Segment::Arc {
                center_ne_m,
                radius_m,
                along_rad,
                turn_rad,
                depth_m,
            } => {
                let sigma = turn_rad.signum();
                let turned = sigma * s.clamp(0.0, self.length_m()) / radius_m;
                let psi = along_rad + turned;
                // From the centre, the vehicle sits at σ·r·(sin ψ, −cos ψ): to port of its
                // centre in a starboard turn.
                (
                    [
                        center_ne_m[0] + sigma * radius_m * psi.sin(),
                        center_ne_m[1] - sigma * radius_m * psi.cos(),
                        depth_m,
                    ],
                    turned,
                )
            }
        }
    }

    /// The direction of travel at the start, if it has a horizontal one.
    pub fn direction(&self) -> Option<f64> {
        match *self {
            Segment::Line { from, to } => {
                let (dn, de) = (to[0] - from[0], to[1] - from[1]);
                (dn.hypot(de) > 1e-9).then(|| de.atan2(dn))
            }
            Segment::Arc { along_rad, .. } => Some(along_rad),
        }
    }

    fn turn_rad(&self) -> f64 {
        match *self {
            Segment::Line { .. } => 0.0,
            Segment::Arc { turn_rad, .. } => turn_rad,
        }
    }
}

pub fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Rest-to-rest timing of a length `length` with cruise `cruise` and ramp acceleration `accel`
/// (cosine ramps, see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    pub length: f64,
    /// The speed reached (the cruise, or less on a short move).
    pub peak: f64,
    pub ramp_s: f64,
    pub duration_s: f64,
}

impl Profile {
    pub fn new(length: f64, cruise: f64, accel: f64) -> Self {
        let ramp = |v: f64| PI * v / (2.0 * accel);
        let (peak, ramp_s) = if length >= cruise * ramp(cruise) {
            (cruise, ramp(cruise))
        } else {
            let v = (2.0 * accel * length / PI).sqrt();
            (v, ramp(v))
        };
        let cruise_s = if peak > 0.0 {
            (length - peak * ramp_s).max(0.0) / peak
        } else {
            0.0
        };
        Self {
            length,
            peak,
            ramp_s,
            duration_s: 2.0 * ramp_s + cruise_s,
        }
    }

    /// Distance covered at time `t` (0 ≤ t ≤ duration).
    pub fn at(&self, t: f64) -> f64 {
        if self.duration_s <= 0.0 {
            return 0.0;
        }
        let (v, tr) = (self.peak, self.ramp_s);
        // ∫ v (1 − cos(π τ / T_r)) / 2 dτ.
        let ramp = |t: f64| v / 2.0 * (t - tr / PI * (PI * t / tr).sin());
        let t = t.clamp(0.0, self.duration_s);
        if t <= tr {
            ramp(t)
        } else if t >= self.duration_s - tr {
            self.length - ramp(self.duration_s - t)
        } else {
            ramp(tr) + v * (t - tr)
        }
    }
}

/// One move of a route.
#[derive(Debug, Clone, PartialEq)]
pub enum Move {
    /// Segments joined with a common tangent; the yaw is `yaw_in_rad` plus what the track has
    /// turned (along the track), or `yaw_in_rad` throughout (`fixed`).
    Track {
        segments: Vec<Segment>,
        profile: Profile,
        yaw_in_rad: f64,
        fixed: bool,
    },
    Turn {
        at: [f64; 3],
        from_rad: f64,
        to_rad: f64,
        profile: Profile,
    },
    Hold {
        at: [f64; 3],
        yaw_rad: f64,
        duration_s: f64,
    },
}

impl Move {
    pub fn duration_s(&self) -> f64 {
        match self {
            Move::Track { profile, .. } | Move::Turn { profile, .. } => profile.duration_s,
            Move::Hold { duration_s, .. } => *duration_s,
        }
    }

    /// (north, east, down, yaw) at time `t` into the move.
    fn at(&self, t: f64) -> [f64; 4] {
        match self {
            Move::Track {
                segments,
                profile,
                yaw_in_rad,
                fixed,
            } => {
                let mut s = profile.at(t);
                let mut turned = 0.0;
                for (i, seg) in segments.iter().enumerate() {
                    let l = seg.length_m();
                    if s <= l || i == segments.len() - 1 {
                        let (p, more) = seg.at(s);
                        let yaw = if *fixed {
                            *yaw_in_rad
                        } else {
                            yaw_in_rad + turned + more
                        };
                        return [p[0], p[1], p[2], yaw];
                    }
                    turned += seg.turn_rad();
                    s -= l;
                }
                [0.0, 0.0, 0.0, *yaw_in_rad]
            }
            Move::Turn {
                at,
                from_rad,
                to_rad,
                profile,
            } => {
                let f = if profile.length > 0.0 {
                    profile.at(t) / profile.length
                } else {
                    1.0
                };
                [at[0], at[1], at[2], from_rad + f * (to_rad - from_rad)]
            }
            Move::Hold { at, yaw_rad, .. } => [at[0], at[1], at[2], *yaw_rad],
        }
    }
}

/// How the heading is planned: fixed, or along the track; turns in place (between tracks whose
/// directions differ, or to a fixed heading from another start yaw) at `rate_rad_s` with
/// `accel_rad_s2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading {
    pub fixed_rad: Option<f64>,
    pub rate_rad_s: f64,
    pub accel_rad_s2: f64,
}

/// A route: moves one after the other from τ = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// Each move with its start time, s.
    pub moves: Vec<(f64, Move)>,
    /// The pose before the first move.
    pub start: [f64; 4],
}

impl Route {
    /// When the last move ends, s.
    pub fn duration_s(&self) -> f64 {
        self.moves.last().map_or(0.0, |(t0, m)| t0 + m.duration_s())
    }

    /// The design: (north, east, down, yaw) at route time `t`.
    pub fn at(&self, t: f64) -> [f64; 4] {
        let i = self.moves.partition_point(|(t0, _)| *t0 <= t);
        if i == 0 {
            return self.start;
        }
        let (t0, m) = &self.moves[i - 1];
        m.at(t - t0)
    }

    /// The end pose.
    pub fn end(&self) -> [f64; 4] {
        self.at(self.duration_s())
    }

    /// Samples at every move's start and end and at most `interval_s` apart within each, but
    /// never more than [`MAX_KNOTS`] in all (the interval grows to fit; the interval used is
    /// returned). Times are rounded to the microsecond and values to the micrometre (µrad),
    /// which keeps a path's JSON short.
    pub fn knots(&self, interval_s: f64) -> (Vec<[f64; 5]>, f64) {
        let moves: Vec<&(f64, Move)> = self
            .moves
            .iter()
            .filter(|(_, m)| m.duration_s() > 0.0)
            .collect();
        let total: f64 = moves.iter().map(|(_, m)| m.duration_s()).sum();
        let budget = (MAX_KNOTS - 1).saturating_sub(moves.len()).max(1);
        let dt = interval_s.max(total / budget as f64);
        let mut out: Vec<[f64; 5]> = Vec::new();
        let push = |t: f64, p: [f64; 4], out: &mut Vec<[f64; 5]>| {
            let k = [t, p[0], p[1], p[2], p[3]].map(round6);
            if out.last().is_none_or(|l| k[0] > l[0]) {
                out.push(k);
            }
        };
        push(0.0, self.at(0.0), &mut out);
        for (t0, m) in moves {
            let d = m.duration_s();
            let n = (d / dt).ceil().max(1.0) as usize;
            for k in 1..=n {
                let t = t0 + d * k as f64 / n as f64;
                // The end of a move is its own (the next one starts there at rest).
                let p = if k == n { m.at(d) } else { m.at(t - t0) };
                push(t, p, &mut out);
            }
        }
        (out, dt)
    }
}

/// Rounded to 1e-6 (µs, µm, µrad).
pub fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// The wire axes of knots `[t, north, east, down, yaw]`: each axis a clamped spline, or a
/// constant where every knot has the same value; `yaw` only if `with_yaw`.
pub fn to_axes(knots: &[[f64; 5]], with_yaw: bool) -> PathAxes {
    let axis = |i: usize| -> Reference {
        let first = knots[0][i];
        if knots.len() < 2 || knots.iter().all(|k| k[i] == first) {
            Reference::Constant { value: first }
        } else {
            Reference::Spline {
                knots: knots.iter().map(|k| [k[0], k[i]]).collect(),
                boundary: SplineBoundary::Clamped,
            }
        }
    };
    PathAxes {
        x: Some(axis(1)),
        y: Some(axis(2)),
        z: Some(axis(3)),
        yaw: with_yaw.then(|| axis(4)),
        ..PathAxes::default()
    }
}

/// Builds a route move by move from a start pose, tracking position and (unwrapped) yaw.
///
/// Segments added between two [`RouteBuilder::run`]s form one track and must join with a
/// common tangent (an arc's entry direction is the travel direction at its start); every
/// pattern here builds them so.
#[derive(Debug, Clone)]
pub struct RouteBuilder {
    heading: Heading,
    pos: [f64; 3],
    yaw: f64,
    start: [f64; 4],
    t: f64,
    moves: Vec<(f64, Move)>,
    pending: Vec<Segment>,
}

impl RouteBuilder {
    /// Starting at rest at `pos` with yaw `yaw_rad`.
    pub fn new(pos: [f64; 3], yaw_rad: f64, heading: Heading) -> Self {
        Self {
            heading,
            pos,
            yaw: yaw_rad,
            start: [pos[0], pos[1], pos[2], yaw_rad],
            t: 0.0,
            moves: Vec::new(),
            pending: Vec::new(),
        }
    }

    pub fn position(&self) -> [f64; 3] {
        self.pos
    }

    /// A straight line to `to`, part of the pending track.
    pub fn line(&mut self, to: [f64; 3]) -> &mut Self {
        if distance(self.pos, to) > 0.0 {
            self.pending.push(Segment::Line { from: self.pos, to });
        }
        self.pos = to;
        self
    }

    /// An arc of radius `radius_m` from the current position, entered travelling along
    /// `along_rad`, turning by `turn_rad` (> 0 to starboard), part of the pending track.
    pub fn arc(&mut self, along_rad: f64, radius_m: f64, turn_rad: f64) -> &mut Self {
        let sigma = turn_rad.signum();
        let p = self.pos;
        // The centre is to starboard (σ > 0) or port of the direction of travel.
        let seg = Segment::Arc {
            center_ne_m: [
                p[0] - sigma * radius_m * along_rad.sin(),
                p[1] + sigma * radius_m * along_rad.cos(),
            ],
            radius_m,
            along_rad,
            turn_rad,
            depth_m: p[2],
        };
        self.pos = seg.at(seg.length_m()).0;
        self.pending.push(seg);
        self
    }

    /// Ends the pending track: it runs from rest to rest at `cruise_m_s` with ramps of
    /// `accel_m_s2`, after a turn in place to its first direction if the heading is along it.
    pub fn run(&mut self, cruise_m_s: f64, accel_m_s2: f64) -> &mut Self {
        let segments = std::mem::take(&mut self.pending);
        let length: f64 = segments.iter().map(Segment::length_m).sum();
        if length <= 0.0 {
            return self;
        }
        let fixed = self.heading.fixed_rad.is_some();
        // Any turn in place happens where the track starts (the builder's position is already
        // its end).
        let from = segments[0].at(0.0).0;
        match self.heading.fixed_rad {
            Some(h) => self.turn_at(from, h),
            None => {
                if let Some(first) = segments.iter().find_map(Segment::direction) {
                    self.turn_at(from, first);
                }
            }
        }
        let yaw_in_rad = self.yaw;
        let turned: f64 = segments.iter().map(Segment::turn_rad).sum();
        let profile = Profile::new(length, cruise_m_s, accel_m_s2);
        self.moves.push((
            self.t,
            Move::Track {
                segments,
                profile,
                yaw_in_rad,
                fixed,
            },
        ));
        self.t += profile.duration_s;
        if !fixed {
            self.yaw += turned;
        }
        self
    }

    /// Turns in place to `heading_rad`, the short way from the current (unwrapped) yaw.
    pub fn turn_to(&mut self, heading_rad: f64) -> &mut Self {
        self.turn_at(self.pos, heading_rad);
        self
    }

    fn turn_at(&mut self, at: [f64; 3], heading_rad: f64) {
        let Heading {
            rate_rad_s,
            accel_rad_s2,
            ..
        } = self.heading;
        let to = self.yaw + wrap_angle(heading_rad - self.yaw);
        let angle = (to - self.yaw).abs();
        if angle > 1e-9 {
            let profile = Profile::new(angle, rate_rad_s, accel_rad_s2);
            self.moves.push((
                self.t,
                Move::Turn {
                    at,
                    from_rad: self.yaw,
                    to_rad: to,
                    profile,
                },
            ));
            self.t += profile.duration_s;
        }
        self.yaw = to;
    }

    /// Stays where it is for `duration_s`.
    pub fn hold(&mut self, duration_s: f64) -> &mut Self {
        if duration_s > 0.0 {
            self.moves.push((
                self.t,
                Move::Hold {
                    at: self.pos,
                    yaw_rad: self.yaw,
                    duration_s,
                },
            ));
            self.t += duration_s;
        }
        self
    }

    /// The route of every move run so far (segments not yet run are dropped).
    pub fn finish(self) -> Route {
        Route {
            moves: self.moves,
            start: self.start,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALONG: Heading = Heading {
        fixed_rad: None,
        rate_rad_s: 0.5,
        accel_rad_s2: 0.5,
    };

    #[test]
    fn a_profile_starts_and_ends_at_rest_and_covers_its_length() {
        for (l, v, a) in [(10.0, 0.5, 0.25), (0.1, 0.5, 0.25), (100.0, 1.0, 2.0)] {
            let p = Profile::new(l, v, a);
            assert!((p.at(p.duration_s) - l).abs() < 1e-12, "{p:?}");
            assert_eq!(p.at(0.0), 0.0);
            let h = 1e-4;
            let speed = |t: f64| (p.at(t + h) - p.at(t - h)) / (2.0 * h);
            assert!(speed(h) < 1e-3 && speed(p.duration_s - h) < 1e-3);
            // Never faster than the cruise, never harder than the ramp acceleration.
            let n = 2000;
            for k in 1..n {
                let t = p.duration_s * k as f64 / n as f64;
                assert!(speed(t) <= v + 1e-6);
                let acc = (p.at(t + h) - 2.0 * p.at(t) + p.at(t - h)) / (h * h);
                assert!(acc.abs() <= a * 1.001, "{l} {v} {a}: {acc} at {t}");
            }
        }
    }

    #[test]
    fn a_u_turn_joins_two_lanes_with_the_heading_along_the_track() {
        let mut b = RouteBuilder::new([0.0, 0.0, 1.0], 0.0, ALONG);
        b.line([5.0, 0.0, 1.0])
            .arc(0.0, 1.0, PI)
            .line([0.0, 2.0, 1.0]);
        b.run(0.5, 0.25);
        let r = b.finish();
        let end = r.end();
        assert!(
            (end[0] - 0.0).abs() < 1e-9 && (end[1] - 2.0).abs() < 1e-9,
            "{end:?}"
        );
        // Heading: north (0) on the first lane, south (π, unwrapped) on the second.
        assert!((end[3] - PI).abs() < 1e-9, "{end:?}");
        let apex = r.at(r.duration_s() / 2.0);
        assert!(
            apex[0] > 5.0,
            "the turn bulges beyond the lane's end: {apex:?}"
        );
        // Knots: at rest at both ends, at most a second apart.
        let (knots, dt) = r.knots(1.0);
        assert_eq!(dt, 1.0);
        assert!(
            knots
                .windows(2)
                .all(|w| w[1][0] > w[0][0] && w[1][0] - w[0][0] <= 1.0 + 1e-6)
        );
        let axes = to_axes(&knots, true);
        assert!(matches!(axes.z, Some(Reference::Constant { value: 1.0 })));
        assert!(matches!(axes.x, Some(Reference::Spline { .. })));
    }

    #[test]
    fn the_knot_budget_is_kept() {
        let mut b = RouteBuilder::new([0.0, 0.0, 1.0], 0.0, ALONG);
        b.line([10_000.0, 0.0, 1.0]).run(1.0, 0.5);
        let (knots, dt) = b.finish().knots(1.0);
        assert!(knots.len() <= MAX_KNOTS, "{}", knots.len());
        assert!(dt > 1.0);
    }

    #[test]
    fn moves_turn_in_place_between_headings() {
        let mut b = RouteBuilder::new([0.0, 0.0, 0.0], 0.0, ALONG);
        b.line([0.0, 3.0, 0.0]).run(0.5, 0.25);
        b.line([-3.0, 3.0, 0.0]).run(0.5, 0.25);
        let r = b.finish();
        // Turn to east (π/2), run, turn to south (π), run.
        let kinds: Vec<&str> = r
            .moves
            .iter()
            .map(|(_, m)| match m {
                Move::Track { .. } => "track",
                Move::Turn { .. } => "turn",
                Move::Hold { .. } => "hold",
            })
            .collect();
        assert_eq!(kinds, ["turn", "track", "turn", "track"]);
        // Each turn happens where the track after it starts.
        assert_eq!(r.at(r.moves[1].0)[..3], [0.0, 0.0, 0.0]);
        assert_eq!(r.at(r.moves[2].0 + 0.1)[..3], [0.0, 3.0, 0.0]);
        assert_eq!(r.at(r.moves[1].0 / 2.0)[..3], [0.0, 0.0, 0.0]);
        assert!((r.end()[3] - PI).abs() < 1e-9);
        // A vertical descent keeps the heading.
        let mut b = RouteBuilder::new([0.0, 0.0, 0.0], 1.0, ALONG);
        b.line([0.0, 0.0, 2.0]).run(0.5, 0.25);
        let r = b.finish();
        assert_eq!(r.moves.len(), 1);
        assert_eq!(r.end(), [0.0, 0.0, 2.0, 1.0]);
    }
}

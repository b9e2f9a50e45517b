//! Station keeping (hold a pose) and loitering (circles around a point).

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use super::route::{Heading, Route, distance};
use super::{Motion, Start, finite, positive};
use crate::mission::Problem;

/// Hold a pose for `hold_s` (`pattern = { kind = "station", ... }`), after a straight
/// approach from the vehicle's start if it starts elsewhere.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Station {
    /// (north, east, down), m.
    pub at_ned_m: [f64; 3],
    pub heading_rad: f64,
    /// How long to hold there once arrived, s.
    pub hold_s: f64,
    /// Approach speed, m/s (needed when the vehicle starts elsewhere).
    #[serde(default)]
    pub speed_m_s: Option<f64>,
    /// Approach ramps, m/s² (needed when the vehicle starts elsewhere).
    #[serde(default)]
    pub accel_m_s2: Option<f64>,
    /// Turn rate in place, rad/s (needed when the vehicle starts with another heading); the
    /// angular ramps take as long as the approach's.
    #[serde(default)]
    pub yaw_rate_rad_s: Option<f64>,
    #[serde(default)]
    pub knot_interval_s: Option<f64>,
}

impl Station {
    pub fn route(&self, start: &Start) -> Result<Route, Problem> {
        finite("at_ned_m", &self.at_ned_m)?;
        finite("heading_rad", &[self.heading_rad])?;
        if self.at_ned_m[2] < 0.0 {
            return Err(Problem::new(
                "at_ned_m",
                format!("depth {} m is above the surface", self.at_ned_m[2]),
            ));
        }
        positive("hold_s", self.hold_s)?;
        let here = start.ned_m.unwrap_or(self.at_ned_m);
        let yaw = start.yaw_rad.unwrap_or(self.heading_rad);
        let moves = distance(here, self.at_ned_m) > 0.0;
        let turns = (yaw - self.heading_rad).abs() > 1e-9;
        let need = |field: &str, v: Option<f64>, why: &str| -> Result<f64, Problem> {
            let v = v.ok_or_else(|| Problem::new(field, format!("is needed: {why}")))?;
            positive(field, v)?;
            Ok(v)
        };
        let (speed, accel) = if moves {
            let why = "the vehicle starts elsewhere (start_ned_m)";
            (
                need("speed_m_s", self.speed_m_s, why)?,
                need("accel_m_s2", self.accel_m_s2, why)?,
            )
        } else {
            (
                self.speed_m_s.unwrap_or(1.0),
                self.accel_m_s2.unwrap_or(1.0),
            )
        };
        let rate = if turns {
            need(
                "yaw_rate_rad_s",
                self.yaw_rate_rad_s,
                "the vehicle starts with another heading (start_yaw_rad)",
            )?
        } else {
            self.yaw_rate_rad_s.unwrap_or(1.0)
        };
        // Angular ramps as long as the linear ones: T_r = πV/(2a) = πω/(2α).
        let heading = Heading {
            fixed_rad: Some(self.heading_rad),
            rate_rad_s: rate,
            accel_rad_s2: rate * accel / speed,
        };
        let mut b = start.builder(self.at_ned_m, self.heading_rad, heading);
        b.turn_to(self.heading_rad);
        b.line(self.at_ned_m).run(speed, accel);
        b.hold(self.hold_s);
        Ok(b.finish())
    }

    pub fn knot_interval_s(&self) -> Result<f64, Problem> {
        let k = self.knot_interval_s.unwrap_or(1.0);
        positive("knot_interval_s", k)?;
        Ok(k)
    }
}

/// Direction of a loiter circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Turn {
    /// Clockwise seen from above (turning to starboard).
    #[default]
    Clockwise,
    Counterclockwise,
}

/// Circles around a point (`pattern = { kind = "loiter", ... }`): an approach from the
/// vehicle's start to the nearest point of the circle, then `laps` laps from rest to rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loiter {
    pub center_ne_m: [f64; 2],
    pub radius_m: f64,
    pub depth_m: f64,
    pub speed_m_s: f64,
    /// Laps, may be fractional.
    pub laps: f64,
    #[serde(default)]
    pub direction: Turn,
    /// Ramps, m/s² (default speed² / radius).
    #[serde(default)]
    pub accel_m_s2: Option<f64>,
    /// A fixed heading, rad (default: along the circle).
    #[serde(default)]
    pub heading_rad: Option<f64>,
    #[serde(default)]
    pub knot_interval_s: Option<f64>,
}

impl Loiter {
    pub fn motion(&self) -> Result<Motion, Problem> {
        finite("center_ne_m", &self.center_ne_m)?;
        positive("radius_m", self.radius_m)?;
        if !(self.depth_m.is_finite() && self.depth_m >= 0.0) {
            return Err(Problem::new("depth_m", "must be a finite depth >= 0 m"));
        }
        positive("speed_m_s", self.speed_m_s)?;
        positive("laps", self.laps)?;
        if let Some(a) = self.accel_m_s2 {
            positive("accel_m_s2", a)?;
        }
        if let Some(h) = self.heading_rad {
            finite("heading_rad", &[h])?;
        }
        let k = self.knot_interval_s.unwrap_or(1.0);
        positive("knot_interval_s", k)?;
        let (v, r) = (self.speed_m_s, self.radius_m);
        let a = self.accel_m_s2.unwrap_or(v * v / r);
        Ok(Motion {
            speed_m_s: v,
            accel_m_s2: a,
            heading: Heading {
                fixed_rad: self.heading_rad,
                rate_rad_s: v / r,
                accel_rad_s2: a / r,
            },
            knot_interval_s: k,
        })
    }

    pub fn route(&self, start: &Start) -> Result<Route, Problem> {
        let m = self.motion()?;
        let [cn, ce] = self.center_ne_m;
        let r = self.radius_m;
        // Entry: the point of the circle nearest the start (north of the centre without one).
        let bearing = match start.ned_m {
            Some(p) if (p[0] - cn).hypot(p[1] - ce) > 1e-9 => (p[1] - ce).atan2(p[0] - cn),
            _ => 0.0,
        };
        let entry = [cn + r * bearing.cos(), ce + r * bearing.sin(), self.depth_m];
        let sigma = match self.direction {
            Turn::Clockwise => 1.0,
            Turn::Counterclockwise => -1.0,
        };
        // Travelling clockwise, the tangent at bearing β points along β + π/2.
        let along = bearing + sigma * std::f64::consts::FRAC_PI_2;
        let mut b = start.builder(entry, along, m.heading);
        if distance(b.position(), entry) > 0.0 {
            b.line(entry).run(m.speed_m_s, m.accel_m_s2);
        }
        b.arc(along, r, sigma * TAU * self.laps);
        b.run(m.speed_m_s, m.accel_m_s2);
        Ok(b.finish())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loiter_circles_its_centre_at_its_radius() {
        let l = Loiter {
            center_ne_m: [2.0, 1.0],
            radius_m: 1.5,
            depth_m: 2.0,
            speed_m_s: 0.3,
            laps: 2.0,
            direction: Turn::Counterclockwise,
            accel_m_s2: None,
            heading_rad: None,
            knot_interval_s: None,
        };
        let r = l.route(&Start::default()).unwrap();
        for k in 0..=500 {
            let p = r.at(r.duration_s() * k as f64 / 500.0);
            let d = (p[0] - 2.0).hypot(p[1] - 1.0);
            assert!((d - 1.5).abs() < 1e-9, "{p:?}");
        }
        // Counterclockwise from the north point: heading west (−π/2), then decreasing.
        assert!((r.at(0.0)[3] + std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        let end = r.end();
        assert!((end[3] - (-std::f64::consts::FRAC_PI_2 - 2.0 * TAU)).abs() < 1e-9);
    }

    #[test]
    fn a_loiter_from_elsewhere_keeps_its_speed() {
        let l = Loiter {
            center_ne_m: [5.0, 3.0],
            radius_m: 1.5,
            depth_m: 2.0,
            speed_m_s: 0.25,
            laps: 2.0,
            direction: Turn::Clockwise,
            accel_m_s2: None,
            heading_rad: None,
            knot_interval_s: None,
        };
        let start = Start {
            ned_m: Some([5.0, 5.5, 0.5]),
            yaw_rad: Some(0.0),
        };
        let r = l.route(&start).unwrap();
        let n = 20_000;
        let dt = r.duration_s() / n as f64;
        for k in 0..n {
            let (a, b) = (r.at(k as f64 * dt), r.at((k + 1) as f64 * dt));
            let v =
                ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt() / dt;
            assert!(
                v <= 0.25 * 1.001,
                "{v} at {} ({a:?} -> {b:?}) {:?}",
                k as f64 * dt,
                r.moves
            );
        }
        let d = super::super::Design::of_route(&r, 1.0).unwrap();
        let set = shoal_agent::path::to_reference_set(&d.axes).unwrap();
        let k = super::super::kinematics::kinematics(&set, d.duration_s);
        assert!(k.speed.value <= 0.25 * 1.02, "{k:?}");
    }

    #[test]
    fn a_station_elsewhere_needs_an_approach_speed() {
        let s = Station {
            at_ned_m: [1.0, 1.0, 1.0],
            heading_rad: 0.5,
            hold_s: 30.0,
            speed_m_s: None,
            accel_m_s2: None,
            yaw_rate_rad_s: None,
            knot_interval_s: None,
        };
        // Already there: a hold.
        let r = s.route(&Start::default()).unwrap();
        assert_eq!(r.duration_s(), 30.0);
        assert_eq!(r.at(10.0), [1.0, 1.0, 1.0, 0.5]);
        let start = Start {
            ned_m: Some([0.0, 0.0, 0.0]),
            yaw_rad: Some(0.0),
        };
        let e = s.route(&start).unwrap_err();
        assert_eq!(e.field, "speed_m_s");
        let s = Station {
            speed_m_s: Some(0.2),
            accel_m_s2: Some(0.1),
            yaw_rate_rad_s: Some(0.2),
            ..s
        };
        let r = s.route(&start).unwrap();
        assert!(r.duration_s() > 30.0);
        assert_eq!(r.end(), [1.0, 1.0, 1.0, 0.5]);
        assert_eq!(r.at(0.0), [0.0, 0.0, 0.0, 0.0]);
    }
}

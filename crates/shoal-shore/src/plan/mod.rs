//! Mission planning: the patterns people plan, turned into the paths the shore sends.
//!
//! Pure: no file, no clock. Each pattern becomes a [`Design`] — the wire axes
//! ([`shoal_msgs::PathAxes`]) and its duration — which [`crate::mission`] validates like any
//! written `path.*`, measures ([`kinematics`]), checks against the vehicle's limits
//! ([`crate::limits`]) and deconflicts ([`crate::deconflict`]). The agents receive nothing
//! new: clamped cubic splines (C², at rest at both ends), constants and, for the paper's depth
//! profile, its piecewise-linear knots.
//!
//! - [`survey`]: the lawnmower over a rectangle at a depth; [`split`]: a rectangle's lanes
//!   dealt among N vehicles (`[[surveys]]`).
//! - [`loiter`]: station keeping, and circles around a point.
//! - [`transit`]: timed waypoints, through a clamped spline per axis.
//! - [`formation`]: a leader's path moved by an offset (and a delay).
//! - [`route`]: lines, arcs and turns from rest to rest, sampled into spline knots.
//! - [`kinematics`]: what a path asks (ranges, speed, acceleration, when), exactly.
//! - [`epoch`]: the start epoch, relative or absolute (UTC).
//!
//! The paths of a route are interpolating splines of its design sampled every knot interval
//! (1 s by default): what a vehicle is asked is the spline, and it is the spline that is
//! measured and checked. [`Design::deviation_m`] says how far the spline strays from the design
//! (between knots), for the operator to judge the coverage.

pub mod epoch;
pub mod formation;
pub mod kinematics;
pub mod loiter;
pub mod route;
pub mod split;
pub mod survey;
pub mod transit;

use serde::{Deserialize, Serialize};
use shoal_msgs::{PathAxes, Reference};

use crate::mission::Problem;
use route::{Heading, Route, RouteBuilder, to_axes};

pub use formation::Formation;
pub use loiter::{Loiter, Station};
pub use survey::{LaneAxis, Lawnmower};
pub use transit::Transit;

/// A vehicle's `pattern` table: what it does, instead of a written `path`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Pattern {
    Lawnmower(Lawnmower),
    Loiter(Loiter),
    Station(Station),
    Transit(Transit),
    DepthProfile(DepthProfile),
    Formation(Formation),
}

impl Pattern {
    pub fn kind(&self) -> &'static str {
        match self {
            Pattern::Lawnmower(_) => "lawnmower",
            Pattern::Loiter(_) => "loiter",
            Pattern::Station(_) => "station",
            Pattern::Transit(_) => "transit",
            Pattern::DepthProfile(_) => "depth-profile",
            Pattern::Formation(_) => "formation",
        }
    }
}

/// The paper's depth profile, eq. (59) (`shoal_control::reference::paper_depth_profile`):
/// down to 4 m and back up in steps over 150 s, the heading held; a depth-only vehicle keeps
/// its station in x-y.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthProfile {
    /// The heading held, rad (default: the path does not drive yaw).
    #[serde(default)]
    pub heading_rad: Option<f64>,
}

impl DepthProfile {
    pub fn design(&self) -> Result<Design, Problem> {
        if let Some(h) = self.heading_rad {
            finite("heading_rad", &[h])?;
        }
        let z = shoal_agent::path::to_wire(&shoal_control::reference::paper_depth_profile());
        let duration_s = match &z {
            Reference::PiecewiseLinear { knots } => knots.last().map_or(0.0, |k| k[0]),
            _ => 0.0,
        };
        Ok(Design {
            axes: PathAxes {
                z: Some(z),
                yaw: self.heading_rad.map(|value| Reference::Constant { value }),
                ..PathAxes::default()
            },
            duration_s,
            knot_interval_s: None,
            deviation_m: None,
            waypoint_times_s: Vec::new(),
        })
    }
}

/// Where and how a vehicle starts (its `start_ned_m` and `start_yaw_rad`). Without a position
/// the path starts at the pattern's own first point (the vehicle is assumed to be there);
/// without a yaw, with the pattern's first heading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Start {
    pub ned_m: Option<[f64; 3]>,
    pub yaw_rad: Option<f64>,
}

impl Start {
    /// A route builder at the start, for a pattern whose first point is `first` and first
    /// direction of travel there is `first_dir_rad`.
    pub fn builder(&self, first: [f64; 3], first_dir_rad: f64, heading: Heading) -> RouteBuilder {
        let pos = self.ned_m.unwrap_or(first);
        let (dn, de) = (first[0] - pos[0], first[1] - pos[1]);
        let dir = if dn.hypot(de) > 1e-9 {
            de.atan2(dn)
        } else {
            first_dir_rad
        };
        let yaw = self.yaw_rad.or(heading.fixed_rad).unwrap_or(dir);
        RouteBuilder::new(pos, yaw, heading)
    }
}

/// The motion of a route pattern: cruise, ramps, heading, knot spacing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    pub speed_m_s: f64,
    pub accel_m_s2: f64,
    pub heading: Heading,
    pub knot_interval_s: f64,
}

/// A pattern made into a path.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    pub axes: PathAxes,
    /// Until the last knot (the vehicle holds the end after it), s.
    pub duration_s: f64,
    /// The knot interval used (a long route gets a longer one, to fit the knot limit), s.
    pub knot_interval_s: Option<f64>,
    /// Largest distance between the spline and the designed route, sampled between knots, m.
    pub deviation_m: Option<f64>,
    /// A transit's waypoint times (for naming the leg of a refusal).
    pub waypoint_times_s: Vec<f64>,
}

impl Design {
    /// The path of a route: its knots every `interval_s`, each axis a clamped spline; yaw
    /// always (the routes plan a heading).
    pub fn of_route(route: &Route, interval_s: f64) -> Result<Design, Problem> {
        let (knots, dt) = route.knots(interval_s);
        let axes = to_axes(&knots, true);
        let refs = shoal_agent::path::to_reference_set(&axes)
            .map_err(|(axis, e)| Problem::new("", format!("axis {axis}: {e}")))?;
        let mut deviation = 0.0f64;
        for w in knots.windows(2) {
            for f in [0.25, 0.5, 0.75] {
                let t = w[0][0] + f * (w[1][0] - w[0][0]);
                let s = refs.sample(t);
                let d = route.at(t);
                let e = (0..3)
                    .map(|i| (s.axes[i].value - d[i]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                deviation = deviation.max(e);
            }
        }
        Ok(Design {
            duration_s: knots.last().map_or(0.0, |k| k[0]),
            axes,
            knot_interval_s: Some(dt),
            deviation_m: Some(deviation),
            waypoint_times_s: Vec::new(),
        })
    }
}

/// A finite number > 0, or a problem naming `field`.
pub(crate) fn positive(field: &str, v: f64) -> Result<(), Problem> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Problem::new(
            field,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

/// Every value finite, or a problem naming `field`.
pub(crate) fn finite(field: &str, v: &[f64]) -> Result<(), Problem> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Problem::new(field, format!("must be finite, got {v:?}")))
    }
}

/// `p` with its field under `prefix` (`vehicles[2].pattern` + `speed_m_s`).
pub(crate) fn under(prefix: &str, p: Problem) -> Problem {
    let field = if p.field.is_empty() {
        prefix.to_owned()
    } else if p.field.starts_with('[') {
        format!("{prefix}{}", p.field)
    } else {
        format!("{prefix}.{}", p.field)
    };
    Problem {
        field,
        message: p.message,
    }
}

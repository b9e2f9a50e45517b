//! What each vehicle may be asked, checked on shore before any path is sent.
//!
//! The limits of a vehicle come, key by key, from (later wins):
//!
//! 1. the mission's `[limits]` table (every vehicle's);
//! 2. the vehicle's agent file (`agent = "fleet/rov-agent.toml"` in its `[[vehicles]]` entry):
//!    what that agent itself checks — its `[mission]` axes, depths, speed, acceleration, rates
//!    and tilt, the shallower of `mission.max_depth_m` and `failsafe.max_depth_m`, and the
//!    intersection of its mission and failsafe geofences;
//! 3. the vehicle's own `limits = { ... }`.
//!
//! A key given nowhere is not checked on shore. Every driven axis must be one the vehicle
//! controls; the path's depth range must lie within [`min_depth_m`, `max_depth_m`], its
//! position within the geofence (a vehicle that does not drive x-y is checked at its
//! station); the speed |(ẋ_d, ẏ_d, ż_d)| and the acceleration |(ẍ_d, ÿ_d, z̈_d)| — norms, so
//! a path within them also passes the agent's per-axis check with the same numbers — within
//! `max_speed_m_s` and `max_accel_m_s2`; each attitude axis's rate and acceleration within
//! `max_rate_rad_s` and `max_angular_accel_rad_s2`, roll and pitch within `max_tilt_rad`. The
//! numbers are the path's own ([`crate::plan::kinematics`]: exact for splines, constants,
//! ramps and piecewise-linear references). A refusal names the vehicle, the limit, its value
//! and where it came from, the path's value and the time τ it is reached. The agent still
//! checks every assignment itself.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use shoal_agent::Geofence;
use shoal_agent::file::AgentFile;
use shoal_msgs::{Axis, PathAxes, VehicleId};

use crate::mission::Problem;
use crate::plan::kinematics::{Kinematics, Peak};

/// A `limits` table: every key optional.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LimitsSpec {
    /// Axes the vehicle controls.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axes: Option<Vec<Axis>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_depth_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_depth_m: Option<f64>,
    /// An earth-frame box (north, east, depth: [min, max] m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub geofence: Option<Geofence>,
    /// Largest speed |(ẋ_d, ẏ_d, ż_d)|, m/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_speed_m_s: Option<f64>,
    /// Largest acceleration |(ẍ_d, ÿ_d, z̈_d)|, m/s².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_accel_m_s2: Option<f64>,
    /// Largest |rate| of roll, pitch or yaw, rad/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_rate_rad_s: Option<f64>,
    /// Largest |acceleration| of roll, pitch or yaw, rad/s².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_angular_accel_rad_s2: Option<f64>,
    /// Largest |roll| or |pitch|, rad.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_tilt_rad: Option<f64>,
}

/// A vehicle's limits, merged, with where each key came from.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Limits {
    #[serde(flatten)]
    pub spec: LimitsSpec,
    /// Key → source (`[limits]`, `agent file <path>`, `vehicles[2].limits`).
    pub from: BTreeMap<String, String>,
}

impl Limits {
    /// `layer` over these limits: each key it sets replaces the one here.
    pub fn overlay(&mut self, layer: &LimitsSpec, source: &str) {
        let s = &mut self.spec;
        let from = &mut self.from;
        let mut set = |key: &str, present: bool| {
            if present {
                from.insert(key.to_owned(), source.to_owned());
            }
        };
        set("axes", layer.axes.is_some());
        set("min_depth_m", layer.min_depth_m.is_some());
        set("max_depth_m", layer.max_depth_m.is_some());
        set("geofence", layer.geofence.is_some());
        set("max_speed_m_s", layer.max_speed_m_s.is_some());
        set("max_accel_m_s2", layer.max_accel_m_s2.is_some());
        set("max_rate_rad_s", layer.max_rate_rad_s.is_some());
        set(
            "max_angular_accel_rad_s2",
            layer.max_angular_accel_rad_s2.is_some(),
        );
        set("max_tilt_rad", layer.max_tilt_rad.is_some());
        fn pick<T: Clone>(mine: &mut Option<T>, theirs: &Option<T>) {
            if theirs.is_some() {
                mine.clone_from(theirs);
            }
        }
        pick(&mut s.axes, &layer.axes);
        pick(&mut s.min_depth_m, &layer.min_depth_m);
        pick(&mut s.max_depth_m, &layer.max_depth_m);
        pick(&mut s.geofence, &layer.geofence);
        pick(&mut s.max_speed_m_s, &layer.max_speed_m_s);
        pick(&mut s.max_accel_m_s2, &layer.max_accel_m_s2);
        pick(&mut s.max_rate_rad_s, &layer.max_rate_rad_s);
        pick(
            &mut s.max_angular_accel_rad_s2,
            &layer.max_angular_accel_rad_s2,
        );
        pick(&mut s.max_tilt_rad, &layer.max_tilt_rad);
    }

    pub fn is_empty(&self) -> bool {
        self.from.is_empty()
    }
}

impl LimitsSpec {
    /// What the agent of `file` checks (see the module docs).
    pub fn of_agent(file: &AgentFile) -> Self {
        let m = &file.mission;
        let f = &file.failsafe;
        let geofence = match (m.geofence, f.geofence) {
            (Some(a), Some(b)) => Some(intersect(a, b)),
            (a, b) => a.or(b),
        };
        Self {
            axes: Some(m.axes.clone()),
            min_depth_m: Some(m.min_depth_m),
            max_depth_m: Some(m.max_depth_m.min(f.max_depth_m)),
            geofence,
            max_speed_m_s: Some(m.max_speed_m_s),
            max_accel_m_s2: Some(m.max_accel_m_s2),
            max_rate_rad_s: Some(m.max_rate_rad_s),
            max_angular_accel_rad_s2: Some(m.max_angular_accel_rad_s2),
            max_tilt_rad: Some(m.max_tilt_rad),
        }
    }

    /// Checks the numbers; errors name the field (relative to the table).
    pub fn validate(&self) -> Result<(), Problem> {
        for (f, v) in [
            ("max_speed_m_s", self.max_speed_m_s),
            ("max_accel_m_s2", self.max_accel_m_s2),
            ("max_rate_rad_s", self.max_rate_rad_s),
            ("max_angular_accel_rad_s2", self.max_angular_accel_rad_s2),
            ("max_tilt_rad", self.max_tilt_rad),
        ] {
            if let Some(v) = v {
                crate::plan::positive(f, v)?;
            }
        }
        for (f, v) in [
            ("min_depth_m", self.min_depth_m),
            ("max_depth_m", self.max_depth_m),
        ] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return Err(Problem::new(f, format!("must be finite, got {v}")));
            }
        }
        if let (Some(lo), Some(hi)) = (self.min_depth_m, self.max_depth_m)
            && lo >= hi
        {
            return Err(Problem::new(
                "max_depth_m",
                format!("must be above min_depth_m ({lo} m), got {hi} m"),
            ));
        }
        if let Some(g) = &self.geofence {
            for (f, r) in [
                ("geofence.north_m", g.north_m),
                ("geofence.east_m", g.east_m),
                ("geofence.depth_m", g.depth_m),
            ] {
                if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                    return Err(Problem::new(
                        f,
                        format!("must be [min, max] with min <= max, got {r:?}"),
                    ));
                }
            }
        }
        if let Some(axes) = &self.axes
            && axes.is_empty()
        {
            return Err(Problem::new("axes", "lists no axis"));
        }
        Ok(())
    }
}

fn intersect(a: Geofence, b: Geofence) -> Geofence {
    let both = |x: [f64; 2], y: [f64; 2]| [x[0].max(y[0]), x[1].min(y[1])];
    Geofence {
        north_m: both(a.north_m, b.north_m),
        east_m: both(a.east_m, b.east_m),
        depth_m: both(a.depth_m, b.depth_m),
    }
}

/// A path asks more than its vehicle allows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Refusal {
    pub vehicle: VehicleId,
    /// The key of the limit (`max_speed_m_s`, `geofence.north_m`, `axes`, …).
    pub limit: String,
    /// The limit's value (`null` for `axes`).
    pub allowed: Option<f64>,
    /// The path's value.
    pub value: Option<f64>,
    /// Path time τ at which it is reached, s.
    pub t_s: f64,
    /// Where the limit came from.
    pub from: String,
    /// A sentence.
    pub detail: String,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "`{}`: {} (limit from {})",
            self.vehicle, self.detail, self.from
        )
    }
}

/// Every limit the path of `vehicle` exceeds. `station_ne_m` stands for x-y when the path does
/// not drive them.
pub fn check(
    vehicle: &VehicleId,
    axes: &PathAxes,
    station_ne_m: Option<[f64; 2]>,
    k: &Kinematics,
    limits: &Limits,
) -> Vec<Refusal> {
    let mut out = Vec::new();
    let l = &limits.spec;
    let refuse = |out: &mut Vec<Refusal>,
                  limit: &str,
                  allowed: Option<f64>,
                  value: Option<f64>,
                  t_s: f64,
                  detail: String| {
        let key = limit.split('.').next().unwrap_or(limit);
        out.push(Refusal {
            vehicle: vehicle.clone(),
            limit: limit.to_owned(),
            allowed,
            value,
            t_s,
            from: limits.from.get(key).cloned().unwrap_or_default(),
            detail,
        });
    };
    if let Some(allowed) = &l.axes {
        for (axis, _) in axes.iter() {
            if !allowed.contains(&axis) {
                let names: Vec<&str> = allowed.iter().map(|a| a.name()).collect();
                refuse(
                    &mut out,
                    "axes",
                    None,
                    None,
                    0.0,
                    format!(
                        "the path drives `{axis}`, which the vehicle does not control ({names:?})"
                    ),
                );
            }
        }
    }
    let above = |out: &mut Vec<Refusal>,
                 limit: &str,
                 what: &str,
                 unit: &str,
                 p: &Peak,
                 max: Option<f64>| {
        if let Some(max) = max
            && p.value > max
        {
            refuse(
                out,
                limit,
                Some(max),
                Some(p.value),
                p.t_s,
                format!(
                    "{what} reaches {:.4} {unit} at τ = {:.2} s, above {limit} = {max} {unit}",
                    p.value, p.t_s
                ),
            );
        }
    };
    let below = |out: &mut Vec<Refusal>, limit: &str, what: &str, p: &Peak, min: Option<f64>| {
        if let Some(min) = min
            && p.value < min
        {
            refuse(
                out,
                limit,
                Some(min),
                Some(p.value),
                p.t_s,
                format!(
                    "{what} reaches {:.4} m at τ = {:.2} s, below {limit} = {min} m",
                    p.value, p.t_s
                ),
            );
        }
    };
    if let Some(z) = k.axis(Axis::Z) {
        below(&mut out, "min_depth_m", "the depth", &z.min, l.min_depth_m);
        above(
            &mut out,
            "max_depth_m",
            "the depth",
            "m",
            &z.max,
            l.max_depth_m,
        );
    }
    if let Some(g) = &l.geofence {
        let station = |i: usize| {
            station_ne_m.map(|s| {
                let p = Peak {
                    value: s[i],
                    t_s: 0.0,
                };
                (p, p)
            })
        };
        for (axis, range, name, what) in [
            (Axis::X, g.north_m, "geofence.north_m", "north"),
            (Axis::Y, g.east_m, "geofence.east_m", "east"),
            (Axis::Z, g.depth_m, "geofence.depth_m", "the depth"),
        ] {
            let extent = k.axis(axis).map(|e| (e.min, e.max)).or_else(|| {
                if axis == Axis::Z {
                    None
                } else {
                    station(axis.index())
                }
            });
            if let Some((lo, hi)) = extent {
                below(&mut out, name, what, &lo, Some(range[0]));
                above(&mut out, name, what, "m", &hi, Some(range[1]));
            }
        }
    }
    above(
        &mut out,
        "max_speed_m_s",
        "the speed",
        "m/s",
        &k.speed,
        l.max_speed_m_s,
    );
    above(
        &mut out,
        "max_accel_m_s2",
        "the acceleration",
        "m/s²",
        &k.accel,
        l.max_accel_m_s2,
    );
    for axis in [Axis::Roll, Axis::Pitch, Axis::Yaw] {
        let Some(e) = k.axis(axis) else { continue };
        above(
            &mut out,
            "max_rate_rad_s",
            &format!("the {axis} rate"),
            "rad/s",
            &e.rate,
            l.max_rate_rad_s,
        );
        above(
            &mut out,
            "max_angular_accel_rad_s2",
            &format!("the {axis} acceleration"),
            "rad/s²",
            &e.accel,
            l.max_angular_accel_rad_s2,
        );
        if axis != Axis::Yaw {
            let tilt = if e.max.value >= -e.min.value {
                e.max
            } else {
                Peak {
                    value: -e.min.value,
                    t_s: e.min.t_s,
                }
            };
            above(
                &mut out,
                "max_tilt_rad",
                &format!("|{axis}|"),
                "rad",
                &tilt,
                l.max_tilt_rad,
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::kinematics::kinematics;
    use shoal_agent::path::to_reference_set;
    use shoal_msgs::{Reference, SplineBoundary};

    fn path() -> PathAxes {
        PathAxes {
            // 0 → 10 m north in 20 s, clamped: peak speed 0.75 m/s at τ = 10 s.
            x: Some(Reference::Spline {
                knots: vec![[0.0, 0.0], [20.0, 10.0]],
                boundary: SplineBoundary::Clamped,
            }),
            z: Some(Reference::Constant { value: 2.0 }),
            yaw: Some(Reference::Constant { value: 0.0 }),
            ..PathAxes::default()
        }
    }

    fn refusals(limits: &LimitsSpec, station: Option<[f64; 2]>) -> Vec<Refusal> {
        let axes = path();
        let k = kinematics(&to_reference_set(&axes).unwrap(), 20.0);
        let mut l = Limits::default();
        l.overlay(limits, "test");
        check(&VehicleId::new("rov1").unwrap(), &axes, station, &k, &l)
    }

    #[test]
    fn a_path_within_its_limits_passes() {
        let l = LimitsSpec {
            axes: Some(vec![Axis::X, Axis::Y, Axis::Z, Axis::Yaw]),
            max_depth_m: Some(3.0),
            max_speed_m_s: Some(0.8),
            max_accel_m_s2: Some(0.3),
            geofence: Some(Geofence {
                north_m: [-1.0, 11.0],
                east_m: [-1.0, 1.0],
                depth_m: [0.0, 3.0],
            }),
            ..LimitsSpec::default()
        };
        assert_eq!(refusals(&l, Some([0.0, 0.5])), []);
    }

    #[test]
    fn each_exceeded_limit_is_named_with_its_time() {
        let l = LimitsSpec {
            axes: Some(vec![Axis::Z, Axis::Yaw]),
            max_depth_m: Some(1.5),
            max_speed_m_s: Some(0.5),
            geofence: Some(Geofence {
                north_m: [-1.0, 5.0],
                east_m: [1.0, 2.0],
                depth_m: [0.0, 3.0],
            }),
            ..LimitsSpec::default()
        };
        let r = refusals(&l, Some([0.0, 0.5]));
        let names: Vec<&str> = r.iter().map(|r| r.limit.as_str()).collect();
        assert_eq!(
            names,
            [
                "axes",
                "max_depth_m",
                "geofence.north_m",
                "geofence.east_m",
                "max_speed_m_s"
            ]
        );
        let speed = &r[4];
        assert!((speed.value.unwrap() - 0.75).abs() < 1e-9 && (speed.t_s - 10.0).abs() < 1e-6);
        assert_eq!(speed.allowed, Some(0.5));
        assert_eq!(speed.from, "test");
        let text = speed.to_string();
        assert!(
            text.contains(
                "`rov1`: the speed reaches 0.7500 m/s at τ = 10.00 s, above max_speed_m_s = 0.5"
            ),
            "{text}"
        );
        // The east bound is checked at the station: x-y of a path that does not drive y.
        assert_eq!(r[3].value, Some(0.5));
    }

    #[test]
    fn layers_override_key_by_key() {
        let mut l = Limits::default();
        l.overlay(
            &LimitsSpec {
                max_speed_m_s: Some(1.0),
                max_depth_m: Some(5.0),
                ..LimitsSpec::default()
            },
            "[limits]",
        );
        l.overlay(
            &LimitsSpec {
                max_speed_m_s: Some(0.3),
                ..LimitsSpec::default()
            },
            "vehicles[0].limits",
        );
        assert_eq!(l.spec.max_speed_m_s, Some(0.3));
        assert_eq!(l.spec.max_depth_m, Some(5.0));
        assert_eq!(l.from["max_speed_m_s"], "vehicles[0].limits");
        assert_eq!(l.from["max_depth_m"], "[limits]");
    }
}

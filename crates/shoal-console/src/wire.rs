//! What the page receives, as JSON: the fleet's fixed facts once ([`Info`]), then a frame per
//! update ([`frame_json`]: the shore's [`FleetView`] and, per vehicle, where its path wants it
//! now and how hard its thrusters work), and each report (`{"type":"report","report":…}`).

use std::collections::BTreeMap;

use serde::Serialize;
use shoal_agent::setup::AgentSetup;
use shoal_control::ReferenceSet;
use shoal_msgs::VehicleId;
use shoal_shore::Report;
use shoal_shore::node::FleetView;

/// Points of a planned track drawn in the plan view (the whole path, any duration).
pub const TRACK_POINTS: usize = 200;

/// One vehicle's planned path: its references over τ ∈ [0, duration_s], and where it keeps
/// station when the path does not drive x and y.
#[derive(Debug, Clone)]
pub struct PlannedPath {
    pub references: ReferenceSet,
    pub duration_s: f64,
    pub station_ne_m: Option<[f64; 2]>,
}

impl PlannedPath {
    /// Where the path wants the vehicle at path time τ (clamped to the path):
    /// `[north, east, depth, yaw]`, `None` for an axis the path does not drive (north and east
    /// from the station when it has one).
    pub fn target(&self, tau_s: f64) -> [Option<f64>; 4] {
        let tau = tau_s.clamp(0.0, self.duration_s);
        let r = &self.references;
        let at = |a: &Option<shoal_control::Reference>| a.as_ref().map(|r| r.sample(tau).value);
        let station = |i: usize| self.station_ne_m.map(|s| s[i]);
        [
            at(&r.x).or(station(0)),
            at(&r.y).or(station(1)),
            at(&r.z),
            at(&r.yaw),
        ]
    }

    /// The path sampled at `points` evenly spaced path times (at least 2).
    pub fn track(&self, vehicle: &VehicleId, points: usize) -> Track {
        let n = points.max(2);
        let points = (0..n)
            .map(|k| {
                let tau = self.duration_s * k as f64 / (n - 1) as f64;
                let [north, east, depth, yaw] = self.target(tau);
                [Some(tau), north, east, depth, yaw]
            })
            .collect();
        Track {
            vehicle: vehicle.clone(),
            duration_s: self.duration_s,
            station_ne_m: self.station_ne_m,
            points,
        }
    }
}

/// A planned path as the page draws it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Track {
    pub vehicle: VehicleId,
    pub duration_s: f64,
    pub station_ne_m: Option<[f64; 2]>,
    /// `[τ, north, east, depth, yaw]` (s, m, m, m, rad); `null` where the path says nothing.
    pub points: Vec<[Option<f64>; 5]>,
}

/// The planned paths of a mission file, by vehicle.
pub fn mission_paths(mission: &shoal_shore::Mission) -> BTreeMap<VehicleId, PlannedPath> {
    mission
        .vehicles
        .iter()
        .map(|v| {
            (
                v.id.clone(),
                PlannedPath {
                    references: v.references.clone(),
                    duration_s: v.duration_s,
                    station_ne_m: v.station_ne_m,
                },
            )
        })
        .collect()
}

/// The area the plan and depth views show: an agent file's geofence (the tank's walls).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Area {
    pub north_m: [f64; 2],
    pub east_m: [f64; 2],
    pub depth_m: [f64; 2],
}

/// A vehicle's thrusters' limits, in the thruster order of its telemetry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThrustLimits {
    /// Largest forward thrust per thruster, N (> 0).
    pub max_forward_n: Vec<f64>,
    /// Largest reverse thrust per thruster, as a positive magnitude, N.
    pub max_reverse_n: Vec<f64>,
}

impl ThrustLimits {
    /// The thrusters of an agent's vehicle model.
    pub fn of_setup(setup: &AgentSetup) -> Self {
        let t = &setup.vehicle.thrusters;
        Self {
            max_forward_n: t.iter().map(|t| t.max_forward_n).collect(),
            max_reverse_n: t.iter().map(|t| t.max_reverse_n).collect(),
        }
    }

    /// The most loaded thruster's share of its limit in the direction it pushes, in [0, 1]
    /// (1: saturated); `None` without thrust or when the counts differ (another vehicle).
    pub fn saturation(&self, thrust_n: &[f64]) -> Option<f64> {
        if thrust_n.is_empty() || thrust_n.len() != self.max_forward_n.len() {
            return None;
        }
        thrust_n
            .iter()
            .zip(self.max_forward_n.iter().zip(&self.max_reverse_n))
            .map(|(t, (fwd, rev))| {
                let limit = if *t >= 0.0 { *fwd } else { *rev };
                (t.abs() / limit).min(1.0)
            })
            .filter(|s| s.is_finite())
            .reduce(f64::max)
    }
}

/// What the console knows of the vehicles besides what the shore tells: their planned paths,
/// the area, the thrusters (from an agent file, the same for every vehicle).
#[derive(Debug, Clone, Default)]
pub struct Fleet {
    pub paths: BTreeMap<VehicleId, PlannedPath>,
    pub area: Option<Area>,
    pub thrusters: Option<ThrustLimits>,
}

impl Fleet {
    /// Area and thrusters of an agent file's setup.
    pub fn with_agent(mut self, setup: &AgentSetup) -> Self {
        self.thrusters = Some(ThrustLimits::of_setup(setup));
        self.area = setup.failsafe.geofence.map(|g| Area {
            north_m: g.north_m,
            east_m: g.east_m,
            depth_m: g.depth_m,
        });
        self
    }
}

/// Live or a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Live,
    Replay,
}

/// The first message of every connection, and `GET /api/info`.
#[derive(Debug, Clone, Serialize)]
pub struct Info<'a> {
    #[serde(rename = "type")]
    pub kind: &'static str,
    pub mode: Mode,
    pub mission: &'a str,
    pub fleet: &'a str,
    /// Operator commands are taken (live only).
    pub commands: bool,
    pub tracks: Vec<Track>,
    pub area: Option<Area>,
    pub thrusters: Option<&'a ThrustLimits>,
    /// A recording's whole story (replay only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay: Option<&'a crate::replay::Story>,
}

impl<'a> Info<'a> {
    pub fn new(mode: Mode, mission: &'a str, fleet_id: &'a str, fleet: &'a Fleet) -> Self {
        Self {
            kind: "info",
            mode,
            mission,
            fleet: fleet_id,
            commands: mode == Mode::Live,
            tracks: fleet
                .paths
                .iter()
                .map(|(id, p)| p.track(id, TRACK_POINTS))
                .collect(),
            area: fleet.area,
            thrusters: fleet.thrusters.as_ref(),
            replay: None,
        }
    }
}

/// Per vehicle of a frame, what the page cannot work out from the shore's row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Extra {
    /// `[north, east, depth, yaw]` where its path wants it now (at τ = progress × duration).
    pub target: Option<[Option<f64>; 4]>,
    /// [`ThrustLimits::saturation`] of its last thrust.
    pub saturation: Option<f64>,
}

#[derive(Serialize)]
struct Frame<'a> {
    #[serde(rename = "type")]
    kind: &'static str,
    view: &'a FleetView,
    extra: Vec<Extra>,
    #[serde(skip_serializing_if = "Option::is_none")]
    playback: Option<&'a crate::replay::Playback>,
}

/// The per-vehicle extras of a view.
pub fn extras(view: &FleetView, fleet: &Fleet) -> Vec<Extra> {
    view.vehicles
        .iter()
        .map(|row| {
            let path = fleet.paths.get(&row.vehicle);
            Extra {
                target: match (path, row.progress) {
                    (Some(p), Some(f)) => Some(p.target(f * p.duration_s)),
                    _ => None,
                },
                saturation: fleet
                    .thrusters
                    .as_ref()
                    .and_then(|t| t.saturation(&row.thrust_n)),
            }
        })
        .collect()
}

/// A view as the page's `{"type":"view",…}` message.
pub fn frame_json(
    view: &FleetView,
    fleet: &Fleet,
    playback: Option<&crate::replay::Playback>,
) -> String {
    let frame = Frame {
        kind: "view",
        view,
        extra: extras(view, fleet),
        playback,
    };
    // Plain data (strings, finite or null numbers): serialising cannot fail.
    serde_json::to_string(&frame).unwrap_or_default()
}

/// A report as the page's `{"type":"report",…}` message.
pub fn report_json(report: &Report) -> String {
    #[derive(Serialize)]
    struct Line<'a> {
        #[serde(rename = "type")]
        kind: &'static str,
        report: &'a Report,
    }
    serde_json::to_string(&Line {
        kind: "report",
        report,
    })
    .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_control::Reference;

    fn sine_depth() -> PlannedPath {
        PlannedPath {
            references: ReferenceSet {
                z: Some(Reference::Sine {
                    offset: 1.5,
                    amplitude: 0.3,
                    period_s: 20.0,
                    phase_rad: 0.0,
                }),
                yaw: Some(Reference::Constant { value: 0.5 }),
                ..Default::default()
            },
            duration_s: 30.0,
            station_ne_m: Some([-3.0, 1.5]),
        }
    }

    #[test]
    fn a_track_samples_the_whole_path_with_the_station_for_north_and_east() {
        let p = sine_depth();
        let id = VehicleId::new("auv1").unwrap();
        let t = p.track(&id, 31);
        assert_eq!(t.points.len(), 31);
        assert_eq!(t.points[0][0], Some(0.0));
        assert_eq!(t.points[30][0], Some(30.0));
        for pt in &t.points {
            let tau = pt[0].unwrap();
            assert_eq!(pt[1], Some(-3.0));
            assert_eq!(pt[2], Some(1.5));
            let z = 1.5 + 0.3 * (2.0 * std::f64::consts::PI * tau / 20.0).sin();
            assert!((pt[3].unwrap() - z).abs() < 1e-12, "{pt:?}");
            assert_eq!(pt[4], Some(0.5));
        }
        // Past the end, the target stays at the end.
        assert_eq!(p.target(99.0), p.target(30.0));
        let no_station = PlannedPath {
            station_ne_m: None,
            ..p
        };
        assert_eq!(no_station.target(0.0)[0], None);
    }

    #[test]
    fn saturation_is_the_most_loaded_thruster_in_its_direction() {
        let t = ThrustLimits {
            max_forward_n: vec![40.0, 40.0],
            max_reverse_n: vec![20.0, 20.0],
        };
        assert_eq!(t.saturation(&[10.0, -10.0]), Some(0.5));
        assert_eq!(t.saturation(&[30.0, 0.0]), Some(0.75));
        assert_eq!(t.saturation(&[80.0, 0.0]), Some(1.0));
        assert_eq!(t.saturation(&[]), None);
        assert_eq!(t.saturation(&[1.0]), None);
    }
}

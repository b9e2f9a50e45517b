//! Mission files (`scenarios/missions/*.toml`): which fleet, which vehicles, what each does,
//! and how the shore assigns, deconflicts and watches them.
//!
//! ```toml
//! mission = "square-4"          # mission id, echoed in acks and progress reports
//! fleet = "lab"                 # the second chunk of every key: shoal/lab/...
//! duration_s = 60.0             # how long each written path runs (a vehicle may override it)
//! start_lead_s = 3.0            # start epoch = fleet time at assignment + this
//! # start_utc = 2025-07-01T09:30:00Z   # or an absolute start epoch (Unix time, --clock wall)
//!
//! [deconfliction]
//! safety_distance_m = 1.0       # between hulls (each vehicle's hull_radius_m is added)
//! strategy = "time-shift"       # or "reject", or "off" (vehicles that cannot meet)
//!
//! [monitor]
//! max_error = { z = 0.5, yaw = 0.35 }   # alert thresholds, m and rad
//!
//! [limits]                      # every vehicle's (crate::limits), checked before sending
//! max_depth_m = 3.5
//!
//! [[vehicles]]
//! id = "auv1"
//! station_ne_m = [0.0, 0.0]     # where it stays in x-y when its path does not drive x, y
//! path.z = { kind = "sine", offset = 1.5, amplitude = 0.3, period_s = 20.0 }
//! path.yaw = { kind = "constant", value = 1.57 }
//!
//! [[vehicles]]
//! id = "rov1"
//! agent = "fleet/rov-agent.toml"  # its limits and hull from the agent file it runs
//! start_ned_m = [-5.0, 0.0, 0.5]  # where it starts (the pattern begins with an approach)
//! pattern = { kind = "lawnmower", north_m = [-4.0, 4.0], east_m = [-2.0, 2.0], depth_m = 1.5, spacing_m = 1.0, speed_m_s = 0.25, turn_radius_m = 0.5 }
//!
//! [[surveys]]                   # one rectangle's lanes split among vehicles
//! vehicles = ["rov2", "rov3"]
//! lawnmower = { north_m = [...], east_m = [...], depth_m = 2.0, spacing_m = 1.0, speed_m_s = 0.25, turn_radius_m = 0.5 }
//! ```
//!
//! A vehicle has exactly one of: a written `path` (one reference per axis, exactly as the
//! `axes` object of a `path_assignment` message, [`shoal_msgs::Reference`]: `kind` =
//! `constant`, `ramp`, `sine`, `piecewise-linear`, `spline`, in SI units and radians); a
//! `pattern` ([`crate::plan::Pattern`]: `lawnmower`, `loiter`, `station`, `transit`,
//! `depth-profile`, `formation`); or a place in a `[[surveys]]` entry; or none, as a spare
//! (`spare = true`: it waits, and takes over the remaining lanes of a surveying vehicle the
//! shore loses, [`Mission::take_over`]). Patterns become
//! ordinary paths ([`crate::plan`]), so the shore sends them unchanged. Every path is then
//! measured ([`crate::plan::kinematics`]) and checked against its vehicle's limits
//! ([`crate::limits`]); a mission whose paths ask too much is refused, naming each vehicle,
//! limit and time (`shoal plan` prints them all). Every table refuses keys it does not know;
//! every error names the file, the line and the field. `docs/missions.md` is the prose.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use shoal_agent::file::AgentFile;
use shoal_agent::path::to_reference_set;
use shoal_control::ReferenceSet;
use shoal_dynamics::VehicleParams;
use shoal_msgs::{
    At, Axis, FleetId, MAX_PATH_DURATION_S, MAX_PAYLOAD_BYTES, MissionId, PathAxes, PathErrors,
    Validate, VehicleId, Violation,
};

use crate::deconflict::Strategy;
use crate::error::ShoreError;
use crate::journal::mission_hash;
use crate::limits::{Limits, LimitsSpec, Refusal};
use crate::plan::epoch::{StartEpoch, unix_seconds};
use crate::plan::kinematics::{Kinematics, kinematics};
use crate::plan::survey::Lanes;
use crate::plan::{Design, Lawnmower, Pattern, Start, formation, split, transit, under};

/// A mission with every path written out: what a program builds (`shoal run` from a scenario,
/// `shoal_sim::fleet::scenario_mission`); [`Mission::from_spec`] validates it. A file is a
/// [`MissionFile`], which may also plan paths from patterns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionSpec {
    /// The mission id (`MissionId` rules: printable ASCII, no `/ * $ # ? @`).
    pub mission: String,
    /// The fleet (`shoal/<fleet>/...`).
    pub fleet: String,
    #[serde(default)]
    pub description: String,
    /// How long each vehicle's path runs, s.
    pub duration_s: f64,
    /// The common start epoch is the fleet time of the assignment plus this, s: time for every
    /// vehicle to acknowledge before the paths start. 0 (with `assignment.min_lead_s = 0`)
    /// starts the paths at the fleet time of the assignment: only for a fleet clock that waits
    /// for the acknowledgements, as a lockstep tank's before its first tick (`shoal run`).
    #[serde(default = "defaults::start_lead_s")]
    pub start_lead_s: f64,
    #[serde(default)]
    pub discovery: DiscoverySpec,
    #[serde(default)]
    pub assignment: AssignmentSpec,
    #[serde(default)]
    pub monitor: MonitorSpec,
    #[serde(default)]
    pub deconfliction: DeconflictionSpec,
    pub vehicles: Vec<MissionVehicle>,
}

/// One mission file, as written (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionFile {
    pub mission: String,
    pub fleet: String,
    #[serde(default)]
    pub description: String,
    /// How long each written `path` runs, s (a vehicle's `duration_s` overrides it). A
    /// pattern's path runs as long as the pattern.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// As [`MissionSpec::start_lead_s`]; with `start_utc`, the lead of a re-timed path only.
    #[serde(default = "defaults::start_lead_s")]
    pub start_lead_s: f64,
    /// An absolute common start epoch, an offset date-time (`2025-07-01T09:30:00Z`): fleet
    /// time in Unix seconds, for a shore on the wall clock.
    #[serde(default)]
    pub start_utc: Option<toml::value::Datetime>,
    #[serde(default)]
    pub discovery: DiscoverySpec,
    #[serde(default)]
    pub assignment: AssignmentSpec,
    #[serde(default)]
    pub monitor: MonitorSpec,
    #[serde(default)]
    pub deconfliction: DeconflictionSpec,
    /// Every vehicle's limits (its agent file and its own `limits` override them key by key).
    #[serde(default)]
    pub limits: LimitsSpec,
    /// Rectangles whose lanes are split among vehicles.
    #[serde(default)]
    pub surveys: Vec<SurveySpec>,
    pub vehicles: Vec<VehicleEntry>,
}

/// A `[[surveys]]` entry: `lawnmower`'s lanes dealt among `vehicles`, in that order
/// ([`crate::plan::split`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurveySpec {
    pub vehicles: Vec<String>,
    pub lawnmower: Lawnmower,
}

/// A `[[vehicles]]` entry of a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleEntry {
    pub id: String,
    /// As [`MissionVehicle::station_ne_m`].
    #[serde(default)]
    pub station_ne_m: Option<[f64; 2]>,
    /// A written path's duration (overrides the mission's); for a pattern, a longer time to
    /// hold its end.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// A written path.
    #[serde(default)]
    pub path: Option<PathAxes>,
    /// A planned one.
    #[serde(default)]
    pub pattern: Option<Pattern>,
    /// Where the vehicle starts (north, east, down), m: a pattern begins with an approach
    /// from there.
    #[serde(default)]
    pub start_ned_m: Option<[f64; 3]>,
    /// Its heading at the start, rad.
    #[serde(default)]
    pub start_yaw_rad: Option<f64>,
    /// Its agent file (relative to this file): the limits that agent checks, and its model's
    /// hull.
    #[serde(default)]
    pub agent: Option<PathBuf>,
    /// A built-in vehicle (`lirmia3`, `bluerov2-heavy`) or a parameter file (relative to this
    /// file), for its hull.
    #[serde(default)]
    pub model: Option<String>,
    /// Radius of a sphere around the hull, m (default: half the diagonal of the model's hull
    /// box; 0 without a model).
    #[serde(default)]
    pub hull_radius_m: Option<f64>,
    /// Its own limits (over the agent file's and the mission's).
    #[serde(default)]
    pub limits: Option<LimitsSpec>,
    /// A spare: no path of its own; the shore gives it the remaining lanes of a surveying
    /// vehicle it loses (from where the spare is then).
    #[serde(default)]
    pub spare: bool,
}

impl From<MissionVehicle> for VehicleEntry {
    fn from(v: MissionVehicle) -> Self {
        Self {
            id: v.id,
            station_ne_m: v.station_ne_m,
            duration_s: v.duration_s,
            path: Some(v.path),
            pattern: None,
            start_ned_m: None,
            start_yaw_rad: None,
            agent: None,
            model: None,
            hull_radius_m: None,
            limits: None,
            spare: false,
        }
    }
}

impl From<MissionSpec> for MissionFile {
    fn from(s: MissionSpec) -> Self {
        Self {
            mission: s.mission,
            fleet: s.fleet,
            description: s.description,
            duration_s: Some(s.duration_s),
            start_lead_s: s.start_lead_s,
            start_utc: None,
            discovery: s.discovery,
            assignment: s.assignment,
            monitor: s.monitor,
            deconfliction: s.deconfliction,
            limits: LimitsSpec::default(),
            surveys: Vec::new(),
            vehicles: s.vehicles.into_iter().map(VehicleEntry::from).collect(),
        }
    }
}

/// How long to wait for the vehicles (by their liveliness tokens).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DiscoverySpec {
    /// Fleet time after the shore's first event when it stops waiting for the missing vehicles.
    pub timeout_s: f64,
    /// Fewest vehicles the mission runs with (default: all of them).
    pub min_vehicles: Option<usize>,
}

impl Default for DiscoverySpec {
    fn default() -> Self {
        Self {
            timeout_s: 30.0,
            min_vehicles: None,
        }
    }
}

/// Path assignment: a query per vehicle, retried until acknowledged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AssignmentSpec {
    /// Fleet time between two attempts to a vehicle that has not acknowledged, s.
    pub retry_interval_s: f64,
    /// Attempts before a vehicle counts as unacknowledged.
    pub max_attempts: u32,
    /// How long one query waits for its reply, s of wall-clock time (the shell's timer).
    pub query_timeout_s: f64,
    /// A retry whose start epoch is closer than this is re-timed: the vehicle gets the rest of
    /// its path from a new epoch `start_lead_s` ahead (the same positions at the same fleet
    /// times, so deconfliction still holds).
    pub min_lead_s: f64,
}

impl Default for AssignmentSpec {
    fn default() -> Self {
        Self {
            retry_interval_s: 0.5,
            max_attempts: 20,
            query_timeout_s: 1.0,
            min_lead_s: 0.5,
        }
    }
}

/// Monitoring: heartbeats, lost vehicles, tracking-error alerts, the end of the mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MonitorSpec {
    /// Period of `shoal/<fleet>/shore/heartbeat`, s of fleet time.
    pub heartbeat_period_s: f64,
    /// A vehicle whose `state` has been silent this long (fleet time) is lost, even if its
    /// liveliness token is still there (a frozen process keeps its token for the link lease).
    pub lost_after_s: f64,
    /// Tracking errors are not judged until this long after a vehicle's start epoch, s.
    pub settle_s: f64,
    /// Alert when |e| of an axis exceeds this (m for x, y, z; rad for roll, pitch, yaw).
    pub max_error: PathErrors,
    /// Once every path has ended, how long to wait for the last `done` states, s.
    pub finish_grace_s: f64,
}

impl Default for MonitorSpec {
    fn default() -> Self {
        Self {
            heartbeat_period_s: 0.5,
            lost_after_s: 0.6,
            settle_s: 10.0,
            max_error: PathErrors::default(),
            finish_grace_s: 5.0,
        }
    }
}

/// Deconfliction: no two hulls closer than `safety_distance_m` (see [`crate::deconflict`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeconflictionSpec {
    /// Between hulls, m: two vehicles' centres must stay this plus both hull radii apart.
    pub safety_distance_m: f64,
    pub strategy: Strategy,
    /// Largest delay given to one vehicle's start, s.
    pub max_shift_s: f64,
    /// Delays tried: 0, step, 2·step, … up to `max_shift_s`.
    pub shift_step_s: f64,
    /// Time step at which paths are compared, s.
    pub sample_s: f64,
}

impl Default for DeconflictionSpec {
    fn default() -> Self {
        Self {
            safety_distance_m: 0.5,
            strategy: Strategy::TimeShift,
            max_shift_s: 30.0,
            shift_step_s: 1.0,
            sample_s: 0.1,
        }
    }
}

/// One vehicle of the mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionVehicle {
    pub id: String,
    /// `[north, east]`, m: where the vehicle keeps station when its path does not drive x and y
    /// (LIRMIA III has no x-y control); deconfliction uses it. Without it, the shore assumes
    /// the worst: any two such vehicles may share an x-y position.
    #[serde(default)]
    pub station_ne_m: Option<[f64; 2]>,
    /// Overrides the mission's `duration_s`.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// The path: one reference per axis (the `axes` of a path assignment).
    pub path: PathAxes,
}

mod defaults {
    pub fn start_lead_s() -> f64 {
        3.0
    }
}

/// One vehicle's validated part of a mission.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedVehicle {
    pub id: VehicleId,
    /// The path as sent on the wire.
    pub axes: PathAxes,
    /// The same path as the controllers evaluate it.
    pub references: ReferenceSet,
    pub duration_s: f64,
    pub station_ne_m: Option<[f64; 2]>,
    /// sup |(ẋ_d, ẏ_d, ż_d)| over the path ([`Kinematics::speed`]): an upper bound of the
    /// planned speed, m/s.
    pub max_speed_m_s: f64,
    /// Radius of a sphere around the hull, m (0: unknown).
    pub hull_radius_m: f64,
    /// What the path asks.
    pub kinematics: Kinematics,
    /// The limits it was checked against (empty: none known on shore).
    pub limits: Limits,
    /// How the path was made.
    pub origin: Origin,
    /// Its survey lanes, when its path mows them: what a spare can take over.
    pub survey: Option<SurveyPart>,
}

/// A vehicle's lanes of a survey, and when its path ends each (τ, s).
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyPart {
    pub lawnmower: Lawnmower,
    pub lanes: Lanes,
    pub lane_end_s: Vec<f64>,
}

/// A spare vehicle of a mission: where it waits, its hull and its limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Spare {
    pub id: VehicleId,
    side: Side,
}

impl Spare {
    /// Where the mission file says it waits.
    pub fn start(&self) -> Start {
        self.side.start
    }

    pub fn hull_radius_m(&self) -> f64 {
        self.side.hull_radius_m
    }
}

/// A spare's path: the rest of a lost vehicle's lanes.
#[derive(Debug, Clone, PartialEq)]
pub struct Takeover {
    pub planned: PlannedVehicle,
    /// Index (in the lost vehicle's part) of the first lane the spare mows; the lane under
    /// way when the vehicle was lost is mown again from its start.
    pub first_lane: usize,
    pub lanes: usize,
}

/// How a vehicle's path was made.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Origin {
    /// `path` (written), or the pattern's kind (`lawnmower`, `formation`, …).
    pub pattern: &'static str,
    /// Its `[[surveys]]` entry, if split from one.
    pub survey: Option<usize>,
    /// A formation's leader, or the lost vehicle whose lanes a takeover mows.
    pub leader: Option<VehicleId>,
    /// The knot interval of a route's spline, s.
    pub knot_interval_s: Option<f64>,
    /// How far the spline strays from the designed route, m.
    pub deviation_m: Option<f64>,
}

/// A validated mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    pub id: MissionId,
    pub fleet: FleetId,
    pub description: String,
    pub start_lead_s: f64,
    /// When the paths start ([`Mission::start_epoch_s`]).
    pub start: StartEpoch,
    pub discovery: DiscoverySpec,
    pub assignment: AssignmentSpec,
    pub monitor: MonitorSpec,
    pub deconfliction: DeconflictionSpec,
    pub vehicles: Vec<PlannedVehicle>,
    /// Vehicles that wait to take over a lost vehicle's lanes (`spare = true`).
    pub spares: Vec<Spare>,
    /// The file it came from, for messages.
    pub file: PathBuf,
    /// [`crate::journal::mission_hash`] of the file's bytes ([`Mission::parse`]), or of the
    /// spec as JSON ([`Mission::from_spec`]): a journal belongs to this exact mission.
    pub source_hash: String,
}

/// A mission file planned, with what its paths ask beyond their vehicles' limits: what
/// `shoal plan` shows; [`Mission::load`] refuses a plan with any refusal.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub mission: Mission,
    pub refusals: Vec<Refusal>,
}

impl Plan {
    /// Reads, parses, plans and validates a mission file; limits exceeded are refusals, not
    /// errors.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ShoreError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ShoreError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// As [`Plan::load`], for `text` read from `file` (files it names are relative to `file`).
    pub fn parse(text: &str, file: &Path) -> Result<Self, ShoreError> {
        let (spec, fields) =
            shoal_toml::from_str::<MissionFile>(text).map_err(|f| ShoreError::Parse {
                file: file.to_path_buf(),
                line: f.line,
                column: f.column,
                field: f.field,
                message: f.message,
            })?;
        let mut plan = Mission::from_file(spec, file).map_err(|p| ShoreError::Invalid {
            file: file.to_path_buf(),
            line: shoal_toml::line_of(&fields, text, &p.field),
            field: p.field,
            message: p.message,
        })?;
        plan.mission.source_hash = mission_hash(text.as_bytes());
        Ok(plan)
    }

    /// The mission, or the refusals as one error located at the first refused vehicle.
    fn accept(self, field_line: impl Fn(&str) -> Option<usize>) -> Result<Mission, ShoreError> {
        let Some(first) = self.refusals.first() else {
            return Ok(self.mission);
        };
        let index = self
            .mission
            .vehicles
            .iter()
            .position(|v| v.id == first.vehicle)
            .unwrap_or(0);
        let field = format!("vehicles[{index}]");
        let all: Vec<String> = self.refusals.iter().map(Refusal::to_string).collect();
        Err(ShoreError::Invalid {
            file: self.mission.file.clone(),
            line: field_line(&field),
            field,
            message: format!(
                "{} path limit(s) exceeded, nothing is sent: {}",
                all.len(),
                all.join("; ")
            ),
        })
    }
}

/// A validation failure before it is placed in a file: the field path and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub field: String,
    pub message: String,
}

impl Problem {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl From<Violation> for Problem {
    fn from(v: Violation) -> Self {
        match v {
            Violation::NonFinite { field, value } => {
                Problem::new(field, format!("must be finite, got {value}"))
            }
            Violation::Invalid { field, problem } => Problem::new(field, problem),
        }
    }
}

impl Mission {
    /// Reads, parses, plans and validates a mission file; a path beyond its vehicle's limits
    /// is an error naming each refusal.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ShoreError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ShoreError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates `text` as if read from `file`.
    pub fn parse(text: &str, file: &Path) -> Result<Self, ShoreError> {
        let plan = Plan::parse(text, file)?;
        let fields = shoal_toml::FieldMap::new(text);
        plan.accept(|f| shoal_toml::line_of(&fields, text, f))
    }

    /// The semantic checks of a mission with written paths; errors carry the field path. The
    /// paths are checked against no limits (a spec names none).
    pub fn from_spec(spec: MissionSpec, file: &Path) -> Result<Self, Problem> {
        let source_hash = mission_hash(&serde_json::to_vec(&spec).unwrap_or_default());
        let mut plan = Self::from_file(spec.into(), file)?;
        plan.mission.source_hash = source_hash;
        Ok(plan.mission)
    }

    /// Plans and checks a mission file's contents; agent and parameter files it names are
    /// read relative to `file`'s directory. Errors carry the field path; limits exceeded are
    /// the plan's refusals.
    pub fn from_file(spec: MissionFile, file: &Path) -> Result<Plan, Problem> {
        let source_hash = mission_hash(&serde_json::to_vec(&spec).unwrap_or_default());
        let id = MissionId::new(spec.mission.clone())
            .map_err(|e| Problem::new("mission", e.to_string()))?;
        let fleet =
            FleetId::new(spec.fleet.clone()).map_err(|e| Problem::new("fleet", e.to_string()))?;
        if let Some(d) = spec.duration_s {
            duration("duration_s", d)?;
        }
        non_negative("start_lead_s", spec.start_lead_s)?;
        let start = match &spec.start_utc {
            None => StartEpoch::Lead {
                lead_s: spec.start_lead_s,
            },
            Some(dt) => StartEpoch::Utc {
                unix_s: unix_seconds(dt).map_err(|m| Problem::new("start_utc", m))?,
                text: dt.to_string(),
            },
        };

        let d = &spec.discovery;
        positive("discovery.timeout_s", d.timeout_s)?;
        let working = spec.vehicles.iter().filter(|v| !v.spare).count();
        if let Some(n) = d.min_vehicles
            && (n == 0 || n > working)
        {
            return Err(Problem::new(
                "discovery.min_vehicles",
                format!(
                    "must be between 1 and the number of vehicles that are not spares ({working}), got {n}",
                ),
            ));
        }
        let a = &spec.assignment;
        positive("assignment.retry_interval_s", a.retry_interval_s)?;
        positive("assignment.query_timeout_s", a.query_timeout_s)?;
        non_negative("assignment.min_lead_s", a.min_lead_s)?;
        if a.max_attempts == 0 {
            return Err(Problem::new(
                "assignment.max_attempts",
                "must be at least 1",
            ));
        }
        // A re-timed assignment must pass the test itself (both 0: every path starts now).
        let start_now = a.min_lead_s == 0.0 && spec.start_lead_s == 0.0;
        if a.min_lead_s >= spec.start_lead_s && !start_now {
            return Err(Problem::new(
                "assignment.min_lead_s",
                format!(
                    "must be below start_lead_s ({} s), or both 0, got {} s",
                    spec.start_lead_s, a.min_lead_s
                ),
            ));
        }
        let m = &spec.monitor;
        positive("monitor.heartbeat_period_s", m.heartbeat_period_s)?;
        positive("monitor.lost_after_s", m.lost_after_s)?;
        non_negative("monitor.settle_s", m.settle_s)?;
        non_negative("monitor.finish_grace_s", m.finish_grace_s)?;
        for axis in Axis::ALL {
            if let Some(v) = m.max_error.get(axis) {
                positive(&format!("monitor.max_error.{axis}"), v)?;
            }
        }
        let c = &spec.deconfliction;
        non_negative("deconfliction.safety_distance_m", c.safety_distance_m)?;
        non_negative("deconfliction.max_shift_s", c.max_shift_s)?;
        positive("deconfliction.shift_step_s", c.shift_step_s)?;
        positive("deconfliction.sample_s", c.sample_s)?;
        spec.limits.validate().map_err(|p| under("limits", p))?;

        if spec.vehicles.is_empty() {
            return Err(Problem::new("vehicles", "lists no vehicle"));
        }
        if working == 0 {
            return Err(Problem::new(
                "vehicles",
                "lists only spares: a spare takes over another vehicle's lanes",
            ));
        }
        let base = file.parent().unwrap_or(Path::new(""));
        let mut ids: Vec<VehicleId> = Vec::with_capacity(spec.vehicles.len());
        let mut sides: Vec<Side> = Vec::with_capacity(spec.vehicles.len());
        for (i, v) in spec.vehicles.iter().enumerate() {
            let at = |f: &str| format!("vehicles[{i}].{f}");
            let vid =
                VehicleId::new(v.id.clone()).map_err(|e| Problem::new(at("id"), e.to_string()))?;
            if let Some(j) = ids.iter().position(|p| p == &vid) {
                return Err(Problem::new(
                    at("id"),
                    format!("`{vid}` is already vehicles[{j}]"),
                ));
            }
            ids.push(vid);
            sides.push(Side::resolve(v, i, base, &spec.limits)?);
        }

        // Designs: surveys first, then each vehicle's own, then formations (leaders first).
        let mut designs: Vec<Option<(Design, Origin)>> = vec![None; spec.vehicles.len()];
        let mut in_survey: Vec<Option<usize>> = vec![None; spec.vehicles.len()];
        let mut parts_of: Vec<Option<SurveyPart>> = vec![None; spec.vehicles.len()];
        for (j, survey) in spec.surveys.iter().enumerate() {
            let at = format!("surveys[{j}]");
            survey
                .lawnmower
                .validate()
                .map_err(|p| under(&format!("{at}.lawnmower"), p))?;
            let lanes = survey.lawnmower.lanes();
            let parts = split::split(&lanes, survey.vehicles.len()).map_err(|p| under(&at, p))?;
            for (k, (name, part)) in survey.vehicles.iter().zip(parts).enumerate() {
                let field = format!("{at}.vehicles[{k}]");
                let Some(i) = ids.iter().position(|id| id.as_str() == name) else {
                    return Err(Problem::new(
                        field,
                        format!("`{name}` is not one of the [[vehicles]]"),
                    ));
                };
                if let Some(other) = in_survey[i] {
                    return Err(Problem::new(
                        field,
                        format!("`{name}` is already in surveys[{other}]"),
                    ));
                }
                let v = &spec.vehicles[i];
                if v.spare {
                    return Err(Problem::new(
                        field,
                        format!(
                            "`{name}` is a spare (vehicles[{i}]): it gets lanes only when it takes over a lost vehicle's"
                        ),
                    ));
                }
                if v.path.is_some() || v.pattern.is_some() {
                    return Err(Problem::new(
                        field,
                        format!(
                            "`{name}` has its own {} (vehicles[{i}]): a surveying vehicle takes its path from the survey",
                            if v.path.is_some() { "path" } else { "pattern" }
                        ),
                    ));
                }
                in_survey[i] = Some(j);
                let mine = split::share(&lanes, part);
                let route = survey
                    .lawnmower
                    .route(&mine, &sides[i].start)
                    .map_err(|p| under(&format!("{at}.lawnmower"), p))?;
                let lane_end_s = survey
                    .lawnmower
                    .lane_end_times_s(&mine, &sides[i].start)
                    .map_err(|p| under(&format!("{at}.lawnmower"), p))?;
                parts_of[i] = Some(SurveyPart {
                    lawnmower: survey.lawnmower.clone(),
                    lanes: mine,
                    lane_end_s,
                });
                let design = Design::of_route(&route, survey.lawnmower.motion().knot_interval_s)
                    .map_err(|p| under(&at, p))?;
                designs[i] = Some(origin_of(design, "lawnmower", Some(j), None));
            }
        }
        for (i, v) in spec.vehicles.iter().enumerate() {
            let at = |f: &str| format!("vehicles[{i}].{f}");
            if in_survey[i].is_some() {
                continue;
            }
            if v.spare {
                if v.path.is_some() || v.pattern.is_some() || v.duration_s.is_some() {
                    return Err(Problem::new(
                        at("spare"),
                        "a spare has no path, pattern or duration_s of its own: it takes over a lost vehicle's lanes",
                    ));
                }
                continue;
            }
            let start = &sides[i].start;
            let design = match (&v.path, &v.pattern) {
                (Some(_), Some(_)) => {
                    return Err(Problem::new(
                        at("pattern"),
                        "give a `path` or a `pattern`, not both",
                    ));
                }
                (None, None) => {
                    return Err(Problem::new(
                        format!("vehicles[{i}]"),
                        "needs a `path`, a `pattern`, or a place in a [[surveys]] entry",
                    ));
                }
                (Some(path), None) => {
                    let dur = v.duration_s.or(spec.duration_s).ok_or_else(|| {
                        Problem::new(
                            at("duration_s"),
                            "a written path needs a duration_s (here or at the top of the file)",
                        )
                    })?;
                    let d = Design {
                        axes: path.clone(),
                        duration_s: dur,
                        knot_interval_s: None,
                        deviation_m: None,
                        waypoint_times_s: Vec::new(),
                    };
                    Some(origin_of(d, "path", None, None))
                }
                (None, Some(p)) => {
                    let under_p = |e: Problem| under(&at("pattern"), e);
                    match p {
                        Pattern::Lawnmower(lm) => {
                            lm.validate().map_err(under_p)?;
                            let route = lm.route(&lm.lanes(), start).map_err(under_p)?;
                            let d = Design::of_route(&route, lm.motion().knot_interval_s)
                                .map_err(under_p)?;
                            Some(origin_of(d, p.kind(), None, None))
                        }
                        Pattern::Loiter(l) => {
                            let k = l.motion().map_err(under_p)?.knot_interval_s;
                            let route = l.route(start).map_err(under_p)?;
                            let d = Design::of_route(&route, k).map_err(under_p)?;
                            Some(origin_of(d, p.kind(), None, None))
                        }
                        Pattern::Station(st) => {
                            let route = st.route(start).map_err(under_p)?;
                            let k = st.knot_interval_s().map_err(under_p)?;
                            let d = Design::of_route(&route, k).map_err(under_p)?;
                            Some(origin_of(d, p.kind(), None, None))
                        }
                        Pattern::Transit(t) => {
                            let (axes, times) = t.axes(start).map_err(under_p)?;
                            let d = Design {
                                axes,
                                duration_s: times.last().copied().unwrap_or(0.0),
                                knot_interval_s: None,
                                deviation_m: None,
                                waypoint_times_s: times,
                            };
                            Some(origin_of(d, p.kind(), None, None))
                        }
                        Pattern::DepthProfile(dp) => {
                            let d = dp.design().map_err(under_p)?;
                            Some(origin_of(d, p.kind(), None, None))
                        }
                        Pattern::Formation(f) => {
                            if !(f.delay_s.is_finite() && f.delay_s >= 0.0) {
                                return Err(Problem::new(
                                    at("pattern.delay_s"),
                                    format!("must be a finite number >= 0, got {}", f.delay_s),
                                ));
                            }
                            crate::plan::finite(&at("pattern.offset_ned_m"), &f.offset_ned_m)?;
                            let Some(l) = ids.iter().position(|id| id.as_str() == f.leader) else {
                                return Err(Problem::new(
                                    at("pattern.leader"),
                                    format!("`{}` is not one of the [[vehicles]]", f.leader),
                                ));
                            };
                            if spec.vehicles[l].spare {
                                return Err(Problem::new(
                                    at("pattern.leader"),
                                    format!("`{}` is a spare: it has no path to follow", f.leader),
                                ));
                            }
                            None
                        }
                    }
                }
            };
            designs[i] = design;
        }
        // Formations, in as many passes as the chain of leaders is long.
        let mut stations: Vec<Option<[f64; 2]>> =
            spec.vehicles.iter().map(|v| v.station_ne_m).collect();
        loop {
            let mut progress = false;
            let mut pending = Vec::new();
            for (i, v) in spec.vehicles.iter().enumerate() {
                let (None, Some(Pattern::Formation(f))) = (&designs[i], &v.pattern) else {
                    continue;
                };
                let l = ids
                    .iter()
                    .position(|id| id.as_str() == f.leader)
                    .expect("checked above");
                let Some((leader, _)) = &designs[l] else {
                    pending.push(i);
                    continue;
                };
                let d = Design {
                    axes: formation::follow(&leader.axes, f),
                    duration_s: leader.duration_s + f.delay_s,
                    knot_interval_s: leader.knot_interval_s,
                    deviation_m: leader.deviation_m,
                    waypoint_times_s: Vec::new(),
                };
                if stations[i].is_none() {
                    stations[i] =
                        stations[l].map(|s| [s[0] + f.offset_ned_m[0], s[1] + f.offset_ned_m[1]]);
                }
                designs[i] = Some(origin_of(d, "formation", None, Some(ids[l].clone())));
                progress = true;
            }
            if pending.is_empty() {
                break;
            }
            if !progress {
                let names: Vec<&str> = pending.iter().map(|&i| ids[i].as_str()).collect();
                return Err(Problem::new(
                    format!("vehicles[{}].pattern.leader", pending[0]),
                    format!("the formations of {names:?} follow each other in a cycle"),
                ));
            }
        }

        let mut vehicles: Vec<PlannedVehicle> = Vec::with_capacity(spec.vehicles.len());
        let mut spares = Vec::new();
        let mut refusals = Vec::new();
        let id_for_check = id.clone();
        for (i, v) in spec.vehicles.iter().enumerate() {
            let at = |f: &str| format!("vehicles[{i}].{f}");
            if v.spare {
                spares.push(Spare {
                    id: ids[i].clone(),
                    side: sides[i].clone(),
                });
                continue;
            }
            let (design, origin) = designs[i].take().expect("every vehicle has a design");
            let written = origin.pattern == "path";
            // Where a problem of the path itself is reported.
            let where_ = if let Some(j) = in_survey[i] {
                format!("surveys[{j}]")
            } else if written {
                at("path")
            } else {
                at("pattern")
            };
            let mut dur = design.duration_s;
            if !written {
                if let Some(d) = v.duration_s {
                    duration(&at("duration_s"), d)?;
                    if d < dur {
                        return Err(Problem::new(
                            at("duration_s"),
                            format!("the pattern takes {dur:.2} s, longer than {d} s"),
                        ));
                    }
                    dur = d;
                }
                duration(&where_, dur).map_err(|p| {
                    Problem::new(p.field, format!("the pattern's duration: {}", p.message))
                })?;
            } else {
                duration(
                    &if v.duration_s.is_some() {
                        at("duration_s")
                    } else {
                        "duration_s".to_owned()
                    },
                    dur,
                )?;
            }
            if let Some(s) = stations[i]
                && !s.iter().all(|x| x.is_finite())
            {
                return Err(Problem::new(
                    at("station_ne_m"),
                    format!("must be finite, got {s:?}"),
                ));
            }
            let vroot = At::root("vehicles");
            let vitem = vroot.index(i);
            let sroot = At::root("surveys");
            let target = match in_survey[i] {
                Some(j) => sroot.index(j),
                None if written => vitem.field("path"),
                None => vitem.field("pattern"),
            };
            design.axes.validate(target)?;
            let json = serde_json::to_vec(&design.axes).unwrap_or_default().len();
            // Room for the envelope and the assignment's other fields.
            let room = MAX_PAYLOAD_BYTES - 4096;
            if json > room {
                return Err(Problem::new(
                    where_,
                    format!(
                        "the path is {json} bytes of JSON; a path assignment carries at most {room}: a longer knot_interval_s, or a shorter pattern"
                    ),
                ));
            }
            let references = to_reference_set(&design.axes)
                .map_err(|(axis, e)| Problem::new(format!("{where_}.{axis}"), e.to_string()))?;
            let kin = kinematics(&references, dur);
            for (axis, _) in design.axes.iter() {
                let bounded = kin.axis(axis).is_some_and(|e| {
                    [e.min.value, e.max.value, e.rate.value, e.accel.value]
                        .iter()
                        .all(|x| x.is_finite())
                });
                if !bounded {
                    let field = if written {
                        format!("{where_}.{axis}")
                    } else {
                        where_.clone()
                    };
                    return Err(Problem::new(
                        field,
                        "the path's values or derivatives are unbounded over its duration",
                    ));
                }
            }
            if let Some(z) = kin.axis(Axis::Z)
                && z.min.value < 0.0
            {
                let field = if written {
                    format!("{where_}.z")
                } else {
                    where_.clone()
                };
                return Err(Problem::new(
                    field,
                    format!(
                        "rises above the surface (depth {} m < 0 at τ = {:.2} s)",
                        z.min.value, z.min.t_s
                    ),
                ));
            }
            let id = ids[i].clone();
            let limits = sides[i].limits.clone();
            let mut own = crate::limits::check(&id, &design.axes, stations[i], &kin, &limits);
            for r in &mut own {
                if !design.waypoint_times_s.is_empty() {
                    r.detail = format!(
                        "{}, {}",
                        r.detail,
                        transit::leg(&design.waypoint_times_s, r.t_s)
                    );
                }
            }
            // What the vehicle's agent will say, when the shore has its file: its own check
            // (conservative where the shore's is exact, e.g. a long spline's depth range).
            if own.is_empty()
                && let Some((config, agent_file)) = &sides[i].agent
            {
                let assignment = shoal_msgs::PathAssignment {
                    mission_id: id_for_check.clone(),
                    start_epoch_s: 0.0,
                    duration_s: dur,
                    axes: design.axes.clone(),
                };
                if let Err(r) = shoal_agent::mission::Assignment::accept(assignment, config, 0.0) {
                    own.push(Refusal {
                        vehicle: id.clone(),
                        limit: "agent".to_owned(),
                        allowed: None,
                        value: None,
                        t_s: 0.0,
                        from: format!("agent file {}", agent_file.display()),
                        detail: format!("its agent's own check refuses the path: {}", r.detail),
                    });
                }
            }
            refusals.extend(own);
            vehicles.push(PlannedVehicle {
                id,
                axes: design.axes,
                references,
                duration_s: dur,
                station_ne_m: stations[i],
                max_speed_m_s: kin.speed.value.max(0.0),
                hull_radius_m: sides[i].hull_radius_m,
                kinematics: kin,
                limits,
                origin,
                survey: parts_of[i].take(),
            });
        }
        let mission = Self {
            id,
            fleet,
            description: spec.description,
            start_lead_s: spec.start_lead_s,
            start,
            discovery: spec.discovery,
            assignment: spec.assignment,
            monitor: spec.monitor,
            deconfliction: spec.deconfliction,
            vehicles,
            spares,
            file: file.to_path_buf(),
            source_hash,
        };
        Ok(Plan { mission, refusals })
    }

    pub fn spare(&self, id: &VehicleId) -> Option<&Spare> {
        self.spares.iter().find(|s| &s.id == id)
    }

    /// The path on which `spare`, starting `from` where it is, mows the lanes `lost` had not
    /// finished at τ = `tau_s` of its path (the lane under way again from its start), less
    /// the first `skip` of them: a lawnmower over those lanes, checked against the spare's
    /// limits and by its agent file, as a planned path is. Errors say why it cannot.
    pub fn take_over(
        &self,
        lost: &PlannedVehicle,
        tau_s: f64,
        skip: usize,
        spare: &Spare,
        from: Start,
    ) -> Result<Takeover, String> {
        let Some(part) = &lost.survey else {
            return Err(format!(
                "its path is a {}, not survey lanes: only lanes are taken over",
                lost.origin.pattern
            ));
        };
        let Some(first) = part.lane_end_s.iter().position(|&t| t > tau_s) else {
            return Err(format!(
                "it had mown all its {} lane(s) by τ = {tau_s:.1} s",
                part.lanes.cross_m.len()
            ));
        };
        let first = first + skip;
        if first >= part.lanes.cross_m.len() {
            return Err(format!(
                "none of its lanes is left to take over (lanes {}.. skipped)",
                first - skip
            ));
        }
        let rest = Lanes {
            cross_m: part.lanes.cross_m[first..].to_vec(),
            spacing_m: part.lanes.spacing_m,
        };
        let lm = &part.lawnmower;
        let plan = || -> Result<_, Problem> {
            let route = lm.route(&rest, &from)?;
            let design = Design::of_route(&route, lm.motion().knot_interval_s)?;
            Ok((design, lm.lane_end_times_s(&rest, &from)?))
        };
        let (design, lane_end_s) = plan().map_err(|p| p.message)?;
        let references =
            to_reference_set(&design.axes).map_err(|(axis, e)| format!("axis {axis}: {e}"))?;
        let dur = design.duration_s;
        let kin = kinematics(&references, dur);
        let limits = spare.side.limits.clone();
        let refused = crate::limits::check(&spare.id, &design.axes, None, &kin, &limits);
        if !refused.is_empty() {
            let why: Vec<String> = refused.iter().map(|r| r.detail.clone()).collect();
            return Err(format!("its limits refuse the path: {}", why.join("; ")));
        }
        if let Some((config, file)) = &spare.side.agent {
            let assignment = shoal_msgs::PathAssignment {
                mission_id: self.id.clone(),
                start_epoch_s: 0.0,
                duration_s: dur,
                axes: design.axes.clone(),
            };
            if let Err(r) = shoal_agent::mission::Assignment::accept(assignment, config, 0.0) {
                return Err(format!(
                    "its agent file {} refuses the path: {}",
                    file.display(),
                    r.detail
                ));
            }
        }
        let origin = Origin {
            pattern: "takeover",
            survey: lost.origin.survey,
            leader: Some(lost.id.clone()),
            knot_interval_s: design.knot_interval_s,
            deviation_m: design.deviation_m,
        };
        let lanes = rest.cross_m.len();
        Ok(Takeover {
            planned: PlannedVehicle {
                id: spare.id.clone(),
                axes: design.axes,
                references,
                duration_s: dur,
                station_ne_m: None,
                max_speed_m_s: kin.speed.value.max(0.0),
                hull_radius_m: spare.side.hull_radius_m,
                kinematics: kin,
                limits,
                origin,
                survey: Some(SurveyPart {
                    lawnmower: lm.clone(),
                    lanes: rest,
                    lane_end_s,
                }),
            },
            first_lane: first,
            lanes,
        })
    }

    pub fn vehicle(&self, id: &VehicleId) -> Option<&PlannedVehicle> {
        self.vehicles.iter().find(|v| &v.id == id)
    }

    /// Fewest vehicles the mission runs with.
    pub fn min_vehicles(&self) -> usize {
        self.discovery.min_vehicles.unwrap_or(self.vehicles.len())
    }

    /// The common start epoch of a plan made at fleet time `planned_at_s`: that time plus
    /// `start_lead_s`, or the file's `start_utc`.
    pub fn start_epoch_s(&self, planned_at_s: f64) -> f64 {
        self.start.epoch_s(planned_at_s)
    }
}

fn origin_of(
    d: Design,
    pattern: &'static str,
    survey: Option<usize>,
    leader: Option<VehicleId>,
) -> (Design, Origin) {
    let origin = Origin {
        pattern,
        survey,
        leader,
        knot_interval_s: d.knot_interval_s,
        deviation_m: d.deviation_m,
    };
    (d, origin)
}

/// A vehicle's start, hull and limits: from its entry and the files it names.
#[derive(Debug, Clone, PartialEq)]
struct Side {
    start: Start,
    hull_radius_m: f64,
    limits: Limits,
    /// The agent file's `[mission]` table, to ask the agent's own check, and the file.
    agent: Option<(shoal_agent::mission::MissionConfig, PathBuf)>,
}

impl Side {
    fn resolve(
        v: &VehicleEntry,
        i: usize,
        base: &Path,
        fleet_limits: &LimitsSpec,
    ) -> Result<Self, Problem> {
        let at = |f: &str| format!("vehicles[{i}].{f}");
        if let Some(p) = v.start_ned_m {
            crate::plan::finite(&at("start_ned_m"), &p)?;
            if p[2] < 0.0 {
                return Err(Problem::new(
                    at("start_ned_m"),
                    format!("depth {} m is above the surface", p[2]),
                ));
            }
        }
        if let Some(y) = v.start_yaw_rad {
            crate::plan::finite(&at("start_yaw_rad"), &[y])?;
        }
        let mut limits = Limits::default();
        limits.overlay(fleet_limits, "[limits]");
        let mut hull = None;
        let mut agent_check = None;
        if let Some(agent) = &v.agent {
            let path = base.join(agent);
            let file =
                AgentFile::load(&path).map_err(|e| Problem::new(at("agent"), e.to_string()))?;
            let layer = LimitsSpec::of_agent(&file);
            limits.overlay(&layer, &format!("agent file {}", agent.display()));
            let agent_base = path.parent().unwrap_or(Path::new(""));
            let params = VehicleParams::by_name_or_file(&file.model.vehicle, agent_base)
                .map_err(|e| Problem::new(at("agent"), format!("its [model]: {e}")))?;
            hull = Some(hull_radius(&params));
            agent_check = Some((file.mission.clone(), agent.clone()));
        }
        if let Some(model) = &v.model {
            let params = VehicleParams::by_name_or_file(model, base)
                .map_err(|e| Problem::new(at("model"), e))?;
            hull = Some(hull_radius(&params));
        }
        if let Some(r) = v.hull_radius_m {
            non_negative(&at("hull_radius_m"), r)?;
            hull = Some(r);
        }
        if let Some(own) = &v.limits {
            own.validate().map_err(|p| under(&at("limits"), p))?;
            limits.overlay(own, &format!("vehicles[{i}].limits"));
        }
        limits
            .spec
            .validate()
            .map_err(|p| under(&format!("vehicles[{i}] (merged limits)"), p))?;
        Ok(Self {
            start: Start {
                ned_m: v.start_ned_m,
                yaw_rad: v.start_yaw_rad,
            },
            hull_radius_m: hull.unwrap_or(0.0),
            limits,
            agent: agent_check,
        })
    }
}

/// The radius of the sphere around a parameter file's hull box: half its diagonal, m.
pub fn hull_radius(params: &VehicleParams) -> f64 {
    let [l, w, h] = params.hull.size_m;
    0.5 * (l * l + w * w + h * h).sqrt()
}

fn positive(field: &str, v: f64) -> Result<(), Problem> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Problem::new(
            field,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), Problem> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Problem::new(
            field,
            format!("must be a finite number >= 0, got {v}"),
        ))
    }
}

fn duration(field: &str, v: f64) -> Result<(), Problem> {
    positive(field, v)?;
    if v > MAX_PATH_DURATION_S {
        return Err(Problem::new(
            field,
            format!("must be at most {MAX_PATH_DURATION_S} s (a day), got {v}"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
mission = "m1"
fleet = "lab"
duration_s = 60.0

[monitor]
max_error = { z = 0.5, yaw = 0.35 }

[[vehicles]]
id = "auv1"
station_ne_m = [0.0, 0.0]
path.z = { kind = "sine", offset = 1.5, amplitude = 0.3, period_s = 20.0 }
path.yaw = { kind = "constant", value = 1.57 }

[[vehicles]]
id = "auv2"
station_ne_m = [3.0, 0.0]
path.z = { kind = "piecewise-linear", knots = [[0.0, 1.0], [30.0, 2.0]] }
"#;

    fn parse(text: &str) -> Result<Mission, ShoreError> {
        Mission::parse(text, Path::new("missions/m.toml"))
    }

    #[test]
    fn a_good_file_loads() {
        let m = parse(GOOD).unwrap();
        assert_eq!(m.id.as_str(), "m1");
        assert_eq!(m.fleet.as_str(), "lab");
        assert_eq!(m.vehicles.len(), 2);
        assert_eq!(m.vehicles[1].duration_s, 60.0);
        assert_eq!(m.monitor.max_error.z, Some(0.5));
        let v = &m.vehicles[0];
        // Depth sine: sup |ż_d| = 0.3 · 2π/20.
        assert!((v.max_speed_m_s - 0.3 * std::f64::consts::TAU / 20.0).abs() < 1e-12);
        assert_eq!(m.min_vehicles(), 2);
    }

    fn err(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn parse_errors_name_file_line_and_field() {
        let typo = GOOD.replace("period_s = 20.0", "periode_s = 20.0");
        let e = err(&typo);
        assert!(e.starts_with("missions/m.toml:12:"), "{e}");
        assert!(e.contains("periode_s") || e.contains("unknown"), "{e}");

        let e = err(&GOOD.replace("duration_s = 60.0", "duration_s = \"long\""));
        assert!(e.starts_with("missions/m.toml:4:"), "{e}");
        assert!(e.contains("duration_s"), "{e}");

        let e = err(&GOOD.replace("[monitor]", "[monitr]"));
        assert!(e.starts_with("missions/m.toml:6:"), "{e}");
        assert!(e.contains("monitr"), "{e}");
    }

    #[test]
    fn invalid_values_name_file_line_and_field() {
        for (from, to, line, field) in [
            ("duration_s = 60.0", "duration_s = -1.0", 4, "duration_s"),
            ("mission = \"m1\"", "mission = \"m/1\"", 2, "mission"),
            ("id = \"auv2\"", "id = \"auv1\"", 16, "vehicles[1].id"),
            ("id = \"auv2\"", "id = \"tank\"", 16, "vehicles[1].id"),
            (
                "period_s = 20.0",
                "period_s = 0.0",
                12,
                "vehicles[0].path.z.period_s",
            ),
            (
                "[30.0, 2.0]",
                "[0.0, 2.0]",
                18,
                "vehicles[1].path.z.knots[1][0]",
            ),
            ("[30.0, 2.0]", "[30.0, -2.0]", 18, "vehicles[1].path.z"),
            ("z = 0.5", "z = 0.0", 7, "monitor.max_error.z"),
            ("[3.0, 0.0]", "[3.0, nan]", 17, "vehicles[1].station_ne_m"),
        ] {
            let text = GOOD.replacen(from, to, 1);
            assert_ne!(text, GOOD, "{from}");
            let e = err(&text);
            assert!(
                e.starts_with(&format!("missions/m.toml:{line}: {field}:")),
                "{from} → {to}: {e}"
            );
        }
        let e = err(&GOOD.replace(
            "path.yaw = { kind = \"constant\", value = 1.57 }",
            "path = {}",
        ));
        assert!(
            e.contains("vehicles[0].path") || e.contains("duplicate"),
            "{e}"
        );
        let e = err("mission = \"m\"\nfleet = \"f\"\nduration_s = 1.0\nvehicles = []\n");
        assert!(e.contains("vehicles: lists no vehicle"), "{e}");
        let e = err(&format!("{GOOD}\n[discovery]\nmin_vehicles = 3\n"));
        assert!(e.contains("discovery.min_vehicles"), "{e}");
        let e = err(&format!("{GOOD}\n[assignment]\nmin_lead_s = 5.0\n"));
        assert!(e.contains("assignment.min_lead_s"), "{e}");
    }

    #[test]
    fn empty_path_is_refused() {
        let text = "mission = \"m\"\nfleet = \"f\"\nduration_s = 1.0\n[[vehicles]]\nid = \"a\"\npath = {}\n";
        let e = err(text);
        assert!(
            e.contains(":6: vehicles[0].path: a path needs at least one axis"),
            "{e}"
        );
    }

    const PLANNED: &str = r#"
mission = "p1"
fleet = "lab"

[limits]
max_depth_m = 4.5
max_speed_m_s = 0.5
max_accel_m_s2 = 0.5

[[vehicles]]
id = "rov1"
hull_radius_m = 0.4
start_ned_m = [-5.0, -1.5, 0.5]
pattern = { kind = "lawnmower", north_m = [-4.0, 4.0], east_m = [-2.0, 0.0], depth_m = 1.5, spacing_m = 1.0, speed_m_s = 0.25, turn_radius_m = 0.5 }

[[vehicles]]
id = "rov2"
hull_radius_m = 0.4
pattern = { kind = "formation", leader = "rov1", offset_ned_m = [0.0, 2.0, 0.0] }

[[vehicles]]
id = "rov3"
model = "bluerov2-heavy"
pattern = { kind = "transit", waypoints = [[0.0, 6.0, 0.0, 1.0], [30.0, 6.0, 5.0, 1.0], [60.0, 9.0, 5.0, 2.0]], heading_rad = 0.0 }

[[vehicles]]
id = "auv1"
station_ne_m = [8.0, -3.0]
pattern = { kind = "depth-profile", heading_rad = 1.0 }
"#;

    #[test]
    fn patterns_become_paths_within_their_limits() {
        let plan = Plan::parse(PLANNED, Path::new("missions/p.toml")).unwrap();
        assert_eq!(plan.refusals, []);
        let m = plan.mission;
        let kinds: Vec<&str> = m.vehicles.iter().map(|v| v.origin.pattern).collect();
        assert_eq!(
            kinds,
            ["lawnmower", "formation", "transit", "depth-profile"]
        );
        let (rov1, rov2) = (&m.vehicles[0], &m.vehicles[1]);
        // The lawnmower starts where the vehicle is, ends at rest, C² splines on x, y, yaw.
        let s0 = rov1.references.sample(0.0);
        assert_eq!(
            [s0.axes[0].value, s0.axes[1].value, s0.axes[2].value],
            [-5.0, -1.5, 0.5]
        );
        assert!(matches!(
            rov1.axes.x,
            Some(shoal_msgs::Reference::Spline { .. })
        ));
        // The spline overshoots the design's 0.25 m/s by about 1 % where the ramps end.
        assert!(
            rov1.kinematics.speed.value <= 0.25 * 1.02,
            "{:?}",
            rov1.kinematics.speed
        );
        assert!(rov1.origin.deviation_m.unwrap() < 0.01);
        // Two lanes of 7 m and a half circle of 0.5 m, plus the approach.
        assert!(rov1.kinematics.length_m > 14.0 + 1.5 && rov1.kinematics.length_m < 18.0);
        // The follower: 2 m east of the leader at every instant.
        assert_eq!(rov2.duration_s, rov1.duration_s);
        for t in [0.0, 17.3, 60.0, rov1.duration_s] {
            let (a, b) = (rov1.references.sample(t), rov2.references.sample(t));
            assert!((b.axes[1].value - a.axes[1].value - 2.0).abs() < 1e-9);
            assert!((b.axes[0].value - a.axes[0].value).abs() < 1e-9);
        }
        // Hull from the parameter file: half the diagonal of 0.457 × 0.575 × 0.254 m.
        assert!((m.vehicles[2].hull_radius_m - 0.3886).abs() < 1e-3);
        assert_eq!(m.vehicles[3].duration_s, 150.0);
        assert_eq!(m.vehicles[3].station_ne_m, Some([8.0, -3.0]));
        assert_eq!(m.vehicles[0].limits.from["max_speed_m_s"], "[limits]");
    }

    #[test]
    fn paths_beyond_their_limits_are_refused_naming_vehicle_limit_and_time() {
        // rov3's transit: 5 m in 10 s, about 0.94 m/s at its fastest.
        let text = PLANNED.replace("[30.0, 6.0, 5.0, 1.0]", "[10.0, 6.0, 5.0, 1.0]");
        let plan = Plan::parse(&text, Path::new("m.toml")).unwrap();
        let r: Vec<(&str, &str)> = plan
            .refusals
            .iter()
            .map(|r| (r.vehicle.as_str(), r.limit.as_str()))
            .collect();
        assert_eq!(r, [("rov3", "max_speed_m_s")]);
        let speed = &plan.refusals[0];
        assert!(
            speed
                .detail
                .contains("between waypoints 0 and 1 (t = 0–10 s)"),
            "{}",
            speed.detail
        );
        assert!(speed.value.unwrap() > 0.5 && speed.t_s > 0.0 && speed.t_s < 10.0);
        let e = err(&text);
        assert!(
            e.starts_with("m.toml:") || e.starts_with("missions/m.toml:"),
            "{e}"
        );
        let e = Mission::parse(&text, Path::new("m.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("m.toml:21: vehicles[2]: 1 path limit(s) exceeded"),
            "{e}"
        );
        assert!(e.contains("`rov3`: the speed reaches"), "{e}");
        // Too deep for the fleet's limit.
        let text = PLANNED.replace("depth_m = 1.5", "depth_m = 5.0");
        let plan = Plan::parse(&text, Path::new("m.toml")).unwrap();
        let names: Vec<&str> = plan.refusals.iter().map(|r| r.limit.as_str()).collect();
        assert_eq!(names, ["max_depth_m", "max_depth_m"], "{:?}", plan.refusals);
    }

    #[test]
    fn survey_areas_split_among_their_vehicles() {
        let text = r#"
mission = "s"
fleet = "lab"
[[surveys]]
vehicles = ["a", "b", "c"]
lawnmower = { north_m = [0.0, 10.0], east_m = [0.0, 6.0], depth_m = 2.0, spacing_m = 1.0, speed_m_s = 0.3, turn_radius_m = 0.5 }
[[vehicles]]
id = "a"
[[vehicles]]
id = "b"
[[vehicles]]
id = "c"
"#;
        let m = parse(text).unwrap();
        // Six lanes, two each, translated copies: the same duration, 2 m apart in east.
        for v in &m.vehicles {
            assert_eq!(v.origin.survey, Some(0));
            assert_eq!(v.duration_s, m.vehicles[0].duration_s);
        }
        let east = |v: &PlannedVehicle, t: f64| v.references.sample(t).axes[1].value;
        assert_eq!(east(&m.vehicles[0], 0.0), 0.5);
        assert_eq!(east(&m.vehicles[1], 0.0), 2.5);
        assert_eq!(east(&m.vehicles[2], 0.0), 4.5);
        let e = err(&text.replace("[\"a\", \"b\", \"c\"]", "[\"a\", \"b\", \"x\"]"));
        assert!(
            e.contains(":5: surveys[0].vehicles[2]: `x` is not one of the [[vehicles]]"),
            "{e}"
        );
        let e = err(&text.replace(
            "id = \"c\"",
            "id = \"c\"\npath.z = { kind = \"constant\", value = 1.0 }",
        ));
        assert!(
            e.contains("surveys[0].vehicles[2]: `c` has its own path"),
            "{e}"
        );
        let e = err(&text.replace("spacing_m = 1.0", "spacing_m = 3.0"));
        assert!(
            e.contains("surveys[0].vehicles: 3 vehicles for 2 lane(s)"),
            "{e}"
        );
        let e = err(&text.replace("turn_radius_m = 0.5", "turn_radius_m = 0.6"));
        assert!(
            e.contains(":6: surveys[0].lawnmower.turn_radius_m: a U-turn of radius 0.6 m"),
            "{e}"
        );
    }

    #[test]
    fn pattern_errors_name_file_line_and_field() {
        let e = err(&PLANNED.replace("speed_m_s = 0.25", "speed_m_s = -0.25"));
        assert!(
            e.starts_with("missions/m.toml:14: vehicles[0].pattern.speed_m_s: must be"),
            "{e}"
        );
        let e = err(&PLANNED.replace("spacing_m = 1.0,", "spacing_m = 1.0, colour = \"red\","));
        assert!(
            e.starts_with("missions/m.toml:14:") && e.contains("colour"),
            "{e}"
        );
        let e = err(&PLANNED.replace("leader = \"rov1\"", "leader = \"rov9\""));
        assert!(
            e.starts_with("missions/m.toml:19: vehicles[1].pattern.leader: `rov9`"),
            "{e}"
        );
        let e = err(&PLANNED.replace(
            "pattern = { kind = \"lawnmower\"",
            "pattern = { kind = \"formation\", leader = \"rov2\", offset_ned_m = [0.0, 0.0, 0.0] }\nfoo = { kind = \"lawnmower\"",
        ));
        assert!(e.contains("foo"), "{e}");
        let cycle = PLANNED.replace(
            "pattern = { kind = \"lawnmower\", north_m = [-4.0, 4.0], east_m = [-2.0, 0.0], depth_m = 1.5, spacing_m = 1.0, speed_m_s = 0.25, turn_radius_m = 0.5 }",
            "pattern = { kind = \"formation\", leader = \"rov2\", offset_ned_m = [0.0, 0.0, 0.0] }",
        );
        let e = err(&cycle);
        assert!(e.contains("follow each other in a cycle"), "{e}");
        let e = err(&PLANNED.replace(
            "id = \"rov2\"",
            "id = \"rov2\"\npath.z = { kind = \"constant\", value = 1.0 }",
        ));
        assert!(
            e.contains("vehicles[1].pattern: give a `path` or a `pattern`, not both"),
            "{e}"
        );
        let e = err(&PLANNED.replace(
            "pattern = { kind = \"depth-profile\", heading_rad = 1.0 }",
            "",
        ));
        assert!(
            e.contains(": vehicles[3]: needs a `path`, a `pattern`"),
            "{e}"
        );
        let e = err(&PLANNED.replace("model = \"bluerov2-heavy\"", "model = \"nautilus\""));
        assert!(
            e.contains("vehicles[2].model: unknown vehicle `nautilus`"),
            "{e}"
        );
        let e = err(&PLANNED.replace("max_speed_m_s = 0.5", "max_speed_m_s = 0.0"));
        assert!(e.contains(":7: limits.max_speed_m_s: must be"), "{e}");
    }

    #[test]
    fn the_start_epoch_is_relative_or_utc() {
        let m = parse(GOOD).unwrap();
        assert_eq!(m.start_epoch_s(100.0), 103.0);
        let m = parse(&GOOD.replace(
            "duration_s = 60.0",
            "duration_s = 60.0\nstart_utc = 2025-07-01T09:30:00Z",
        ))
        .unwrap();
        assert_eq!(m.start_epoch_s(100.0), 1_751_362_200.0);
        let e = err(&GOOD.replace(
            "duration_s = 60.0",
            "duration_s = 60.0\nstart_utc = 2025-07-01T09:30:00",
        ));
        assert!(
            e.starts_with("missions/m.toml:5: start_utc: `2025-07-01T09:30:00` needs"),
            "{e}"
        );
    }

    #[test]
    fn shipped_missions_load() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        for dir in ["scenarios/missions", "deploy/missions"] {
            let dir = root.join(dir);
            let mut n = 0;
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.extension().is_some_and(|e| e == "toml") {
                    Mission::load(&path).unwrap_or_else(|e| panic!("{e}"));
                    n += 1;
                }
            }
            assert!(n > 0, "no mission in {}", dir.display());
        }
    }
}

//! Message bodies. Each travels inside an [`crate::Envelope`] on one key of the scheme in
//! [`crate::keys`]; `docs/protocol.md` lists them with a JSON example each.
//!
//! Conventions: SI units and radians, with the unit in the field name; earth frame NED (x north,
//! y east, z down, so z is depth), body frame forward–starboard–down; Euler angles roll φ,
//! pitch θ, yaw ψ (ZYX). Optional fields are `null` (or absent) when the value is unknown,
//! e.g. a sensor dropout or no x-y position fix.

use serde::{Deserialize, Serialize};

use crate::envelope::Kind;
use crate::id::MissionId;
use crate::reference::{Axis, PathAxes};
use crate::validate::{At, Validate, Violation};

/// Most thrusters a thrust command or telemetry report may list.
pub const MAX_THRUSTERS: usize = 32;
/// Longest free-text `detail`, in bytes.
pub const MAX_DETAIL_LEN: usize = 1024;
/// Longest path a shore may assign, in seconds (one day).
pub const MAX_PATH_DURATION_S: f64 = 86_400.0;

fn detail(at: At<'_>, s: &str) -> Result<(), Violation> {
    if s.len() > MAX_DETAIL_LEN {
        Err(at.invalid(format!(
            "is {} bytes long, at most {MAX_DETAIL_LEN} allowed",
            s.len()
        )))
    } else {
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Vehicle → shore

/// What the agent is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentMode {
    /// No path assigned; holding still.
    Idle,
    /// A path is accepted and its start epoch has not come yet.
    Waiting,
    /// Tracking the assigned path.
    Tracking,
    /// The path's duration has elapsed; holding its end point.
    Done,
    /// A failsafe is in force (see the `failsafe` key and [`FailsafeMode`]).
    Failsafe,
}

/// Earth-frame pose η = (x, y, z, φ, θ, ψ). `north_m`/`east_m` are `null` on vehicles without
/// an x-y position fix (LIRMIA III).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    pub north_m: Option<f64>,
    pub east_m: Option<f64>,
    pub depth_m: f64,
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub yaw_rad: f64,
}

/// Earth-frame rates η̇ (what the controllers track: ż, ψ̇, ...). `null` where not estimated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseRate {
    pub north_m_s: Option<f64>,
    pub east_m_s: Option<f64>,
    pub depth_m_s: Option<f64>,
    pub roll_rad_s: Option<f64>,
    pub pitch_rad_s: Option<f64>,
    pub yaw_rad_s: Option<f64>,
}

/// `state`: the agent's estimate of its vehicle's state, every control period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleState {
    pub mode: AgentMode,
    pub pose: Pose,
    pub pose_rate: PoseRate,
}

/// How far a mission has come.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionProgress {
    pub mission_id: MissionId,
    /// Time since the start epoch, clamped to [0, duration_s].
    pub elapsed_s: f64,
    pub duration_s: f64,
    /// elapsed_s / duration_s, in [0, 1].
    pub fraction: f64,
    /// Tracking error e = x_d − x per tracked axis, in the axis unit (m for x, y, z; rad for
    /// roll, pitch, yaw, wrapped to (−π, π]).
    pub tracking_error: PathErrors,
}

/// A value per axis, for the axes a path tracks (`null`/absent otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathErrors {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw: Option<f64>,
}

impl PathErrors {
    pub fn get(&self, axis: Axis) -> Option<f64> {
        match axis {
            Axis::X => self.x,
            Axis::Y => self.y,
            Axis::Z => self.z,
            Axis::Roll => self.roll,
            Axis::Pitch => self.pitch,
            Axis::Yaw => self.yaw,
        }
    }

    pub fn set(&mut self, axis: Axis, value: Option<f64>) {
        let slot = match axis {
            Axis::X => &mut self.x,
            Axis::Y => &mut self.y,
            Axis::Z => &mut self.z,
            Axis::Roll => &mut self.roll,
            Axis::Pitch => &mut self.pitch,
            Axis::Yaw => &mut self.yaw,
        };
        *slot = value;
    }
}

impl Validate for PathErrors {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        for axis in Axis::ALL {
            at.field(axis.name()).finite_opt(self.get(axis))?;
        }
        Ok(())
    }
}

/// `telemetry`: slower-rate status for monitoring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Telemetry {
    pub mode: AgentMode,
    pub failsafe: FailsafeMode,
    /// The current mission, if one is assigned.
    pub mission: Option<MissionProgress>,
    /// Last commanded thrust per thruster, N, in the vehicle file's thruster order.
    pub thrust_n: Vec<f64>,
    /// Control deadlines missed since the agent started.
    pub missed_deadlines: u64,
    /// Time since the last sensor sample, s (`null` before the first).
    pub sensor_age_s: Option<f64>,
    /// Tracked axes whose wrench was cut by a saturated thruster in the last control step.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub saturated_axes: Vec<Axis>,
    /// An actuator fault the agent detected (latched until `resume`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuator_fault: Option<ActuatorFault>,
}

/// An actuator fault (`shoal_agent::actuator`): a thruster whose loss explains what the
/// vehicle's model cannot (a dead or weak thruster, a fouled propeller), or an axis whose
/// thrusters stayed saturated while its tracking error grew (a load the vehicle cannot carry).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorFault {
    /// The axis it was found on; for a thruster, the axis its wrench serves most.
    pub axis: Axis,
    /// The thruster, by index in the vehicle file's order (absent: an axis fault).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thruster: Option<usize>,
    /// When it was detected, s (fleet time).
    pub since_s: f64,
    pub detail: String,
}

// ---------------------------------------------------------------------------------------------
// Tank ↔ agent (lockstep)

/// `sensors`: one sample of a vehicle's sensors at tick `tick`, sim time `t_s`. Every reading
/// is optional: `null` is a dropout (or a sensor the vehicle does not carry).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSample {
    /// Lockstep tick index k.
    pub tick: u64,
    /// Time the sample was taken (fleet clock), s.
    pub t_s: f64,
    /// Pressure sensor depth (z, down positive), m.
    pub depth_m: Option<f64>,
    pub roll_rad: Option<f64>,
    pub pitch_rad: Option<f64>,
    /// Compass heading ψ.
    pub yaw_rad: Option<f64>,
    /// Gyro rates about the body axes (p, q, r), rad/s.
    pub roll_rate_rad_s: Option<f64>,
    pub pitch_rate_rad_s: Option<f64>,
    pub yaw_rate_rad_s: Option<f64>,
    /// Position fix (north, east, down), m.
    pub position_ned_m: Option<[f64; 3]>,
    /// Body-frame linear velocity (u, v, w), m/s (e.g. from a DVL).
    pub velocity_body_m_s: Option<[f64; 3]>,
}

impl SensorSample {
    /// An empty sample of tick `tick` at `t_s` (no channel has a new reading).
    pub fn empty(tick: u64, t_s: f64) -> Self {
        Self {
            tick,
            t_s,
            depth_m: None,
            roll_rad: None,
            pitch_rad: None,
            yaw_rad: None,
            roll_rate_rad_s: None,
            pitch_rate_rad_s: None,
            yaw_rate_rad_s: None,
            position_ned_m: None,
            velocity_body_m_s: None,
        }
    }

    /// True when no field carries a reading.
    pub fn is_empty(&self) -> bool {
        let stamp_only = Self::empty(0, 0.0);
        Self {
            tick: 0,
            t_s: 0.0,
            ..*self
        } == stamp_only
    }
}

/// An ideal body-frame wrench (the paper's simulations apply τ directly).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wrench {
    /// (X, Y, Z) forward, starboard, down, N.
    pub force_body_n: [f64; 3],
    /// (K, M, N) about the body axes, N·m.
    pub torque_body_n_m: [f64; 3],
}

/// What a thrust command drives: real thrusters, or an ideal wrench actuator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Actuation {
    /// Thrust per thruster, N, in the vehicle file's thruster order.
    ThrustN(Vec<f64>),
    /// A body-frame wrench.
    Wrench(Wrench),
}

/// `thrust`: the agent's answer to the sensor sample of tick `tick` (lockstep): the tank
/// applies it from `t_s` to the next tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrustCommand {
    /// The tick of the sensor sample this answers.
    pub tick: u64,
    /// The sim time of that sample, s.
    pub t_s: f64,
    pub actuation: Actuation,
}

/// `clock`: the tank's time base, once per tick (lockstep) or per second (real time).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Clock {
    pub tick: u64,
    /// Fleet time at this tick, s.
    pub t_s: f64,
    /// Tick period, s.
    pub dt_s: f64,
    /// True when the tank waits for every agent's thrust command before stepping.
    pub lockstep: bool,
}

// ---------------------------------------------------------------------------------------------
// Shore → vehicle

/// `path` (query payload): a time-parameterised path x_d(t − `start_epoch_s`) for the axes in
/// `axes`, tracked from `start_epoch_s` for `duration_s` seconds, then held at its end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathAssignment {
    pub mission_id: MissionId,
    /// Fleet time at which τ = 0, s.
    pub start_epoch_s: f64,
    /// How long the path runs, s (0 < duration_s ≤ one day).
    pub duration_s: f64,
    pub axes: PathAxes,
}

/// An operator command on `cmd`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandKind {
    /// Stop the path; hold the current depth and heading until `resume`.
    Hold,
    /// Ascend to the surface at the configured rate.
    Surface,
    /// Thrusters to zero at once (the vehicle's positive buoyancy brings it up); alarm.
    Abort,
    /// Leave any failsafe and go back to the path, once no fault is active.
    Resume,
}

/// `cmd`: an operator command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Command {
    pub command: CommandKind,
}

/// Who sends heartbeats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Shore,
    Agent,
    Tank,
}

/// `shoal/<fleet>/shore/heartbeat`: "the shore is here", every `period_s`. Agents declare the
/// shore link lost when no heartbeat came for their configured timeout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heartbeat {
    pub role: Role,
    /// The sender's heartbeat period, s.
    pub period_s: f64,
}

// ---------------------------------------------------------------------------------------------
// Vehicle → shore: replies and failsafe reports

/// Why a request was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NackReason {
    /// Not a well-formed message of the expected kind.
    Malformed,
    /// Protocol version mismatch.
    Version,
    /// Sequence number not after the last one accepted.
    Replayed,
    /// Timestamp too old or too far ahead.
    Stale,
    /// Not from the node allowed to send it.
    WrongSender,
    /// A number is not finite.
    NonFinite,
    /// The path drives an axis this vehicle cannot control (e.g. roll on LIRMIA III).
    UnsupportedAxis,
    /// The path leaves the allowed depth range.
    DepthLimit,
    /// The path leaves the allowed geofence.
    Geofence,
    /// The path asks for more roll or pitch than allowed.
    AttitudeLimit,
    /// ẋ_d exceeds the vehicle's speed or turn-rate limit.
    SpeedLimit,
    /// ẍ_d exceeds the vehicle's acceleration limit.
    AccelerationLimit,
    /// The start epoch is further in the past than the tolerance.
    StartInPast,
    /// The start epoch is further in the future than allowed.
    StartTooLate,
    /// The duration is out of range.
    Duration,
    /// The vehicle is in a failsafe and cannot take a path or command now.
    Failsafe,
}

/// Reply to a `path` query (and to a `cmd` query): accepted, or refused with a reason.
/// `reason` is `null` exactly when `accepted` is true.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ack {
    /// The kind of the request answered.
    pub request_kind: Kind,
    /// The request's sequence number.
    pub request_seq: u64,
    /// The mission, for a path assignment.
    pub mission_id: Option<MissionId>,
    pub accepted: bool,
    pub reason: Option<NackReason>,
    /// Human-readable explanation (empty when accepted).
    pub detail: String,
}

/// The failsafe state machine's states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailsafeMode {
    /// No failsafe; the path (or idle hold) is in control.
    Nominal,
    /// Holding depth and heading.
    Hold,
    /// Ascending to the surface.
    Surfacing,
    /// At the surface, thrusters at zero.
    Surfaced,
    /// Thrusters at zero, alarm raised.
    Stopped,
}

/// What made the failsafe state change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailsafeCause {
    ShoreLinkLost,
    ShoreLinkRestored,
    SensorTimeout,
    DeadlineMisses,
    DepthLimit,
    Geofence,
    NonFiniteOutput,
    /// An automatic hold lasted `hold_before_surface_s`.
    HoldTimeout,
    /// Surfacing reached the surface.
    ReachedSurface,
    OperatorHold,
    OperatorSurface,
    OperatorAbort,
    OperatorResume,
    /// An axis stayed saturated while its tracking error grew (see
    /// [`ActuatorFault`]).
    ActuatorFault,
}

/// `failsafe`: one transition of the failsafe state machine — the exit from `from` and the
/// entry into `to`. Published on every change, reliably.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailsafeTransition {
    pub from: FailsafeMode,
    pub to: FailsafeMode,
    pub cause: FailsafeCause,
    /// An operator must look at this (non-finite output, abort, stop on a fault).
    pub alarm: bool,
    /// Faults still active after the transition.
    pub active: Vec<FailsafeCause>,
    pub detail: String,
}

// ---------------------------------------------------------------------------------------------
// Validation

impl Validate for Pose {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.field("north_m").finite_opt(self.north_m)?;
        at.field("east_m").finite_opt(self.east_m)?;
        at.field("depth_m").finite(self.depth_m)?;
        at.field("roll_rad").finite(self.roll_rad)?;
        at.field("pitch_rad").finite(self.pitch_rad)?;
        at.field("yaw_rad").finite(self.yaw_rad)
    }
}

impl Validate for PoseRate {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.field("north_m_s").finite_opt(self.north_m_s)?;
        at.field("east_m_s").finite_opt(self.east_m_s)?;
        at.field("depth_m_s").finite_opt(self.depth_m_s)?;
        at.field("roll_rad_s").finite_opt(self.roll_rad_s)?;
        at.field("pitch_rad_s").finite_opt(self.pitch_rad_s)?;
        at.field("yaw_rad_s").finite_opt(self.yaw_rad_s)
    }
}

impl Validate for VehicleState {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        self.pose.validate(at.field("pose"))?;
        self.pose_rate.validate(at.field("pose_rate"))
    }
}

impl Validate for MissionProgress {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.field("elapsed_s").non_negative(self.elapsed_s)?;
        at.field("duration_s").positive(self.duration_s)?;
        let f = at.field("fraction");
        f.finite(self.fraction)?;
        if !(0.0..=1.0).contains(&self.fraction) {
            return Err(f.invalid(format!("must be in [0, 1], got {}", self.fraction)));
        }
        self.tracking_error.validate(at.field("tracking_error"))
    }
}

impl Validate for Telemetry {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        self.mission.validate(at.field("mission"))?;
        let t = at.field("thrust_n");
        t.max_len(self.thrust_n.len(), MAX_THRUSTERS)?;
        t.all_finite(&self.thrust_n)?;
        if let Some(age) = self.sensor_age_s {
            at.field("sensor_age_s").non_negative(age)?;
        }
        at.field("saturated_axes")
            .max_len(self.saturated_axes.len(), Axis::ALL.len())?;
        if let Some(f) = &self.actuator_fault {
            let at = at.field("actuator_fault");
            at.field("since_s").finite(f.since_s)?;
            detail(at.field("detail"), &f.detail)?;
        }
        Ok(())
    }
}

impl Validate for SensorSample {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.field("t_s").finite(self.t_s)?;
        at.field("depth_m").finite_opt(self.depth_m)?;
        at.field("roll_rad").finite_opt(self.roll_rad)?;
        at.field("pitch_rad").finite_opt(self.pitch_rad)?;
        at.field("yaw_rad").finite_opt(self.yaw_rad)?;
        at.field("roll_rate_rad_s")
            .finite_opt(self.roll_rate_rad_s)?;
        at.field("pitch_rate_rad_s")
            .finite_opt(self.pitch_rate_rad_s)?;
        at.field("yaw_rate_rad_s").finite_opt(self.yaw_rate_rad_s)?;
        self.position_ned_m.validate(at.field("position_ned_m"))?;
        self.velocity_body_m_s
            .validate(at.field("velocity_body_m_s"))
    }
}

impl Validate for ThrustCommand {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.field("t_s").finite(self.t_s)?;
        let a = at.field("actuation");
        match &self.actuation {
            Actuation::ThrustN(thrust) => {
                let t = a.field("thrust_n");
                if thrust.is_empty() {
                    return Err(t.invalid("lists no thruster"));
                }
                t.max_len(thrust.len(), MAX_THRUSTERS)?;
                t.all_finite(thrust)
            }
            Actuation::Wrench(w) => {
                let w_at = a.field("wrench");
                w.force_body_n.validate(w_at.field("force_body_n"))?;
                w.torque_body_n_m.validate(w_at.field("torque_body_n_m"))
            }
        }
    }
}

impl Validate for Clock {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.field("t_s").finite(self.t_s)?;
        at.field("dt_s").positive(self.dt_s)
    }
}

impl Validate for PathAssignment {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.field("start_epoch_s").finite(self.start_epoch_s)?;
        let d = at.field("duration_s");
        d.positive(self.duration_s)?;
        if self.duration_s > MAX_PATH_DURATION_S {
            return Err(d.invalid(format!(
                "must be at most {MAX_PATH_DURATION_S} s, got {}",
                self.duration_s
            )));
        }
        self.axes.validate(at.field("axes"))
    }
}

impl Validate for Command {
    fn validate(&self, _at: At<'_>) -> Result<(), Violation> {
        Ok(())
    }
}

impl Validate for Heartbeat {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.field("period_s").positive(self.period_s)
    }
}

impl Validate for Ack {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        match (self.accepted, self.reason) {
            (true, Some(r)) => Err(at
                .field("reason")
                .invalid(format!("must be null when accepted, got {r:?}"))),
            (false, None) => Err(at.field("reason").invalid("must say why when not accepted")),
            _ => detail(at.field("detail"), &self.detail),
        }
    }
}

impl Validate for FailsafeTransition {
    fn validate(&self, at: At<'_>) -> Result<(), Violation> {
        at.field("active").max_len(self.active.len(), 16)?;
        detail(at.field("detail"), &self.detail)
    }
}

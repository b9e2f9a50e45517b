//! The shore station's functional core, sans-I/O: [`Shore::handle`] takes an event and the
//! fleet time and returns what to do. No Zenoh, no clock, no thread: the shell
//! ([`crate::node`]) turns liveliness changes, samples and query replies into [`Event`]s and
//! carries out the [`Action`]s (queries, puts, reports).
//!
//! What it does, in order:
//!
//! 1. **Fleet registry.** Every vehicle whose liveliness token appears is registered (vehicles
//!    outside the mission too). A token that disappears, or `state` silent for
//!    `monitor.lost_after_s` of fleet time, makes the vehicle *lost*; a token that reappears
//!    makes it *rejoin* (its sequence numbers are forgotten: a restarted agent counts from 1).
//! 2. **Discovery.** It waits until every mission vehicle is present, or `discovery.timeout_s`
//!    passes with at least `discovery.min_vehicles`.
//! 3. **Deconfliction** of the present vehicles' paths ([`crate::deconflict`]): the mission is
//!    refused, or later vehicles are delayed.
//! 4. **Assignment.** Each vehicle gets a `path_assignment` query with the common start epoch
//!    (fleet time + `start_lead_s`, plus its delay), retried every `retry_interval_s` until
//!    acknowledged, up to `max_attempts`. A nack is reported; a nack that no retry can change
//!    (a limit, an unsupported axis) ends the vehicle's part. A retry — or a rejoining vehicle —
//!    whose epoch is too close or past gets the rest of its path from a new epoch
//!    ([`crate::retime`]).
//! 5. **Monitoring.** Tracking error e = x_d − x from each `state` against the acknowledged
//!    path; alerts when |e| passes `monitor.max_error` (after `settle_s`), when a vehicle is
//!    lost, and when it enters a failsafe. Heartbeats every `heartbeat_period_s`.
//! 6. **The end.** When every vehicle has finished its path (mode `done`), or could not
//!    (refused, unacknowledged), or every path's end plus `finish_grace_s` has passed, it
//!    returns [`Action::Finished`] with a [`Summary`].
//!
//! **The journal.** After every change that a restarted shore needs (the plan, each assignment
//! sent and acknowledged, nacks, losses, outcomes, the end) it returns [`Action::Journal`] with
//! a [`Journal`] snapshot; [`Shore::resume`] starts from one: the same start epoch, the
//! acknowledged paths kept (not sent again), the known outcomes kept.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use shoal_control::ReferenceSet;
use shoal_control::reference::angle_error;
use shoal_msgs::keys::every_vehicle;
use shoal_msgs::{
    Ack, AgentMode, Axis, CommandKind, FailsafeCause, FailsafeMode, FailsafeTransition, Heartbeat,
    Inbox, Key, Kind, MissionId, NackReason, NodeId, PathAssignment, PathAxes, Role, Sequencer,
    ShoreTopic, Telemetry, VehicleId, VehicleState, VehicleTopic, encode,
};

use crate::deconflict::{Settings, Track, deconflict};
use crate::error::ShoreError;
use crate::journal::{FORMAT, Journal, JournalTakeover, JournalVehicle, SentAssignment, VERSION};
use crate::mission::Mission;
use crate::retime::advance_axes;

#[path = "operator.rs"]
mod operator;
pub use operator::{FleetRow, format_table, name as command_name};

/// What happened.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// Time passed: checks timers (heartbeat, retries, silence, the end).
    Tick,
    /// A vehicle's liveliness token (`shoal/<fleet>/<vehicle>/alive`) appeared or disappeared.
    Alive { vehicle: VehicleId, alive: bool },
    /// A sample arrived on `key` (the shell subscribes to `shoal/<fleet>/**`).
    Sample { key: String, payload: Vec<u8> },
    /// A reply to the path query `seq` sent to `vehicle`: the reply's payload, or why there was
    /// none (an error reply, a timeout, no queryable).
    Reply {
        vehicle: VehicleId,
        seq: u64,
        reply: Result<Vec<u8>, String>,
    },
    /// An operator's command (the shore's command input, the console): for one vehicle, or
    /// for every vehicle of the mission ([`Target::Fleet`]).
    Operator {
        target: Target,
        command: CommandKind,
    },
    /// A reply to the command query `seq` sent to `vehicle` ([`Action::Command`]).
    CommandReply {
        vehicle: VehicleId,
        seq: u64,
        reply: Result<Vec<u8>, String>,
    },
}

/// Whom an operator's command is for.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// Every vehicle of the mission.
    Fleet,
    Vehicle(VehicleId),
}

impl std::fmt::Display for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Target::Fleet => f.write_str("the fleet"),
            Target::Vehicle(v) => write!(f, "{v}"),
        }
    }
}

/// What to do.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Send a query on `key` with `payload` and report its replies as [`Event::Reply`].
    Query {
        vehicle: VehicleId,
        key: String,
        seq: u64,
        payload: Vec<u8>,
    },
    /// Send an operator command as a query on `key` (`shoal/<fleet>/<vehicle>/cmd`) and report
    /// its replies as [`Event::CommandReply`].
    Command {
        vehicle: VehicleId,
        key: String,
        seq: u64,
        payload: Vec<u8>,
    },
    /// Put `payload` on `key`.
    Publish { key: String, payload: Vec<u8> },
    /// Tell the operator.
    Report(Report),
    /// Write this snapshot to the journal file (atomically), before acting on what follows.
    Journal(Box<Journal>),
    /// The mission is over.
    Finished(Summary),
}

/// How much a report matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    Info,
    Warn,
    Alarm,
}

/// Why a vehicle counts as lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LostCause {
    /// Its liveliness token disappeared (process death, link closed).
    Liveliness,
    /// No `state` for `monitor.lost_after_s`.
    Silence,
}

/// What a report is about.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum What {
    Discovered {
        in_mission: bool,
    },
    Lost {
        cause: LostCause,
    },
    Rejoined,
    MissionPlanned {
        start_epoch_s: f64,
        shifts_s: BTreeMap<VehicleId, f64>,
    },
    MissionRejected,
    NotDiscovered,
    Assigned {
        seq: u64,
        attempt: u32,
        start_epoch_s: f64,
        duration_s: f64,
    },
    Acked {
        seq: u64,
        start_epoch_s: f64,
    },
    Nacked {
        seq: u64,
        reason: NackReason,
        permanent: bool,
    },
    Unacknowledged {
        attempts: u32,
    },
    TrackingError {
        axis: Axis,
        error: f64,
        limit: f64,
    },
    TrackingRecovered {
        axis: Axis,
        error: f64,
    },
    FailsafeEntered {
        mode: FailsafeMode,
        cause: FailsafeCause,
        alarm: bool,
    },
    FailsafeCleared {
        cause: FailsafeCause,
    },
    BadMessage {
        key: String,
    },
    VehicleDone,
    MissionComplete {
        success: bool,
    },
    /// The shore started again from its journal instead of planning the mission.
    Resumed {
        /// Fleet time of the journal's last snapshot, s.
        written_t_s: f64,
        start_epoch_s: Option<f64>,
    },
    /// An acknowledged vehicle reports `idle`: its agent has no path (it restarted while the
    /// shore was away), so the rest of the path is assigned again.
    PathMissing,
    /// The recording already existed: this session writes `file` instead (the shell's note).
    RecordRenamed {
        requested: PathBuf,
        file: PathBuf,
    },
    /// An operator's command, as given (one report; then one per vehicle it is sent to).
    OperatorCommand {
        command: CommandKind,
        target: Target,
    },
    /// An operator command sent to the vehicle as query `seq`.
    CommandSent {
        command: CommandKind,
        seq: u64,
        attempt: u32,
    },
    /// The vehicle carried out the command.
    CommandAccepted {
        command: CommandKind,
        seq: u64,
    },
    /// The vehicle refused it (its failsafe's reason is the detail), or the shore could not
    /// send it (`seq` 0: an unknown or finished vehicle).
    CommandRefused {
        command: CommandKind,
        seq: u64,
    },
    /// No answer after `assignment.max_attempts`.
    CommandUnacknowledged {
        command: CommandKind,
        attempts: u32,
    },
    /// The vehicle's telemetry flags an actuator fault (`shoal_agent::actuator`: a thruster
    /// whose loss explains what the model cannot, or an axis saturated while its error grew);
    /// its failsafe, if configured, reports the response.
    ActuatorFault {
        axis: Axis,
        /// The thruster found, by index in the vehicle file's order (absent: an axis fault).
        #[serde(skip_serializing_if = "Option::is_none")]
        thruster: Option<usize>,
    },
    /// A lost vehicle's remaining survey lanes go to a spare (`by`), which starts at
    /// `start_epoch_s`.
    TakenOver {
        by: VehicleId,
        /// Index of the first lane the spare mows, in the lost vehicle's part.
        first_lane: usize,
        lanes: usize,
        /// Lanes before `first_lane` left undone: the lost vehicle was last seen on them.
        skipped_lanes: usize,
        start_epoch_s: f64,
    },
    /// A lost vehicle's lanes could not go to a spare (none free, or none can fly them).
    TakeoverImpossible,
    /// A vehicle whose lanes went to spare `by` is back: the shore tells it to surface.
    BackAfterTakeover {
        by: VehicleId,
    },
    /// No `clock` from the tank for `silent_s` of wall time ([`crate::node::ClockSource::Tank`]):
    /// fleet time, and with it the mission, stands still (the shell's note).
    ClockStopped {
        /// Wall time since the last clock message (or since the shore started), s.
        silent_s: f64,
    },
    /// The tank's clock came back after a [`What::ClockStopped`].
    ClockResumed,
    /// A paused vehicle goes on with the rest of its path from where it stopped.
    PathResumed {
        /// τ of the path where it paused, s.
        tau_s: f64,
        /// Fleet time by which its path is now later than planned, s.
        lag_s: f64,
    },
}

/// One line for the operator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Fleet time, s.
    pub t_s: f64,
    pub level: Level,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<VehicleId>,
    #[serde(flatten)]
    pub what: What,
    pub detail: String,
}

/// How a vehicle's part of the mission ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// It reported `done` after its path.
    Completed,
    /// Lost at the end.
    Lost,
    /// In a failsafe at the end.
    Failsafe,
    /// It refused the path.
    Refused,
    /// It never acknowledged.
    Unacknowledged,
    /// It was not there when the mission started.
    NotDiscovered,
    /// The mission was refused (deconfliction) or could not start.
    NotStarted,
    /// Aborted by the operator (thrusters stopped).
    Aborted,
    /// Lost, and its remaining lanes given to a spare (`taken_over_by`).
    TakenOver,
    /// None of the above, yet not done when the mission ended.
    Unfinished,
}

/// RMS and largest |e| of one axis over the tracking samples after `settle_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisError {
    pub axis: Axis,
    pub rms: f64,
    pub max_abs: f64,
    pub samples: u64,
}

/// One vehicle at the end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VehicleSummary {
    pub vehicle: VehicleId,
    pub outcome: Outcome,
    /// Start epoch of the last acknowledged assignment.
    pub start_epoch_s: Option<f64>,
    /// Deconfliction delay, s.
    pub shift_s: f64,
    pub attempts: u32,
    pub nacks: u32,
    pub times_lost: u32,
    pub rejoins: u32,
    pub state_messages: u64,
    pub errors: Vec<AxisError>,
    /// Lost, its remaining lanes mown by this spare.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub taken_over_by: Option<VehicleId>,
}

/// The mission at the end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub mission: MissionId,
    pub t_s: f64,
    pub start_epoch_s: Option<f64>,
    /// Every mission vehicle completed its path.
    pub success: bool,
    pub vehicles: Vec<VehicleSummary>,
    /// Payloads refused by validation.
    pub bad_messages: u64,
}

/// A registry entry, as shown to the operator.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleStatus {
    pub vehicle: VehicleId,
    pub alive: bool,
    pub lost: bool,
    pub in_mission: bool,
    pub mode: Option<AgentMode>,
    pub failsafe: FailsafeMode,
    /// `t_s` of the last state.
    pub last_state_t_s: Option<f64>,
}

/// Where a vehicle's assignment stands (as journaled).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Assign {
    /// Sent (or to be sent) and not yet acknowledged.
    Pending,
    Acked,
    /// Refused for a reason no retry changes.
    Refused,
    /// No acknowledgement after `max_attempts`.
    Unacknowledged,
    /// Nothing of the path was left to assign (a late rejoin).
    Over,
}

/// An acknowledged assignment.
#[derive(Debug, Clone)]
struct Active {
    seq: u64,
    boot: u64,
    sent_t_s: f64,
    acked_t_s: Option<f64>,
    assignment: PathAssignment,
    start_epoch_s: f64,
    duration_s: f64,
    references: ReferenceSet,
    axes: Vec<Axis>,
}

/// A request as sent.
#[derive(Debug, Clone)]
struct Sent {
    boot: u64,
    t_s: f64,
    assignment: PathAssignment,
}

#[derive(Debug, Clone, Copy, Default)]
struct Stats {
    sum_sq: f64,
    max_abs: f64,
    n: u64,
    over: bool,
}

#[derive(Debug, Clone)]
struct Slot {
    index: usize,
    shift_s: f64,
    assign: Assign,
    attempts: u32,
    nacks: u32,
    last_sent_s: Option<f64>,
    /// Requests sent since the last (re)start of the assignment, by seq.
    sent: BTreeMap<u64, Sent>,
    force_retime: bool,
    active: Option<Active>,
    done: bool,
    stats: [Stats; 6],
    /// Losses and rejoins counted by earlier sessions (a resumed shore).
    prior_lost: u32,
    prior_rejoins: u32,
    /// Resumed with an acknowledged path: the first state tells whether the agent still has it.
    confirm: bool,
    /// Resumed while pending: the assignment the earlier session sent, sent again as it was
    /// while its epoch is far enough ahead.
    resend: Option<Sent>,
    /// The last assignment an earlier session sent (journaled until this one sends).
    prior_sent: Option<SentAssignment>,
    /// Fleet time by which the path runs later than planned, from operator pauses, s: τ(t) =
    /// t − (epoch + shift_s + lag_s).
    lag_s: f64,
    /// Paused by the operator (hold or surface) at this τ of the path, s.
    paused_tau_s: Option<f64>,
    /// Aborted by the operator: its part of the mission is over.
    aborted: bool,
    /// Lost, its remaining lanes given to this spare.
    taken_over_by: Option<VehicleId>,
    /// A spare's slot: what its takeover was planned from.
    takeover: Option<JournalTakeover>,
}

impl Slot {
    fn new(index: usize, shift_s: f64) -> Self {
        Self {
            index,
            shift_s,
            assign: Assign::Pending,
            attempts: 0,
            nacks: 0,
            last_sent_s: None,
            sent: BTreeMap::new(),
            force_retime: false,
            active: None,
            done: false,
            stats: [Stats::default(); 6],
            prior_lost: 0,
            prior_rejoins: 0,
            confirm: false,
            resend: None,
            prior_sent: None,
            lag_s: 0.0,
            paused_tau_s: None,
            aborted: false,
            taken_over_by: None,
            takeover: None,
        }
    }

    /// Fleet time at which τ = 0 of its mission path, given the common epoch.
    fn planned_start_s(&self, epoch_s: f64) -> f64 {
        epoch_s + self.shift_s + self.lag_s
    }
}

#[derive(Debug, Clone)]
struct Entry {
    alive: bool,
    lost: bool,
    last_state_rx_s: Option<f64>,
    last_state_t_s: Option<f64>,
    mode: Option<AgentMode>,
    failsafe: FailsafeMode,
    state_messages: u64,
    times_lost: u32,
    rejoins: u32,
    /// The last state's pose, and the tracking error computed from it (tracked axes).
    pose: Option<shoal_msgs::Pose>,
    error: shoal_msgs::PathErrors,
    /// The last telemetry.
    telemetry: Option<Telemetry>,
}

impl Entry {
    fn new() -> Self {
        Self {
            alive: false,
            lost: false,
            last_state_rx_s: None,
            last_state_t_s: None,
            mode: None,
            failsafe: FailsafeMode::Nominal,
            state_messages: 0,
            times_lost: 0,
            rejoins: 0,
            pose: None,
            error: shoal_msgs::PathErrors::default(),
            telemetry: None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Discovering,
    Running { epoch_s: f64 },
    Finished,
}

/// The shore station of one fleet running one mission.
#[derive(Debug, Clone)]
pub struct Shore {
    mission: Mission,
    inbox: Inbox,
    heartbeat_seq: Sequencer,
    path_seq: BTreeMap<VehicleId, Sequencer>,
    registry: BTreeMap<VehicleId, Entry>,
    slots: BTreeMap<VehicleId, Slot>,
    phase: Phase,
    now_s: f64,
    started_s: Option<f64>,
    last_heartbeat_s: Option<f64>,
    bad_messages: u64,
    /// Fleet time of the plan.
    planned_s: Option<f64>,
    /// The summary, once finished.
    finished: Option<Summary>,
    /// Something the journal holds changed since the last [`Action::Journal`].
    dirty: bool,
    /// Every recording of this mission (the shell's, for the journal).
    records: Vec<PathBuf>,
    /// Resumed from this journal (written at this fleet time): reported at the first event.
    resumed: Option<(PathBuf, f64)>,
    /// Reports the shell asked for, made at the next event (so they carry fleet time).
    notes: Vec<(Level, What, String)>,
    /// Operator commands not yet answered, per vehicle (a newer one replaces it).
    commands: BTreeMap<VehicleId, operator::PendingCommand>,
    cmd_seq: BTreeMap<VehicleId, Sequencer>,
}

/// Nacks that no retry can change.
fn is_final(reason: NackReason) -> bool {
    !matches!(
        reason,
        NackReason::Replayed | NackReason::Stale | NackReason::StartInPast | NackReason::Failsafe
    )
}

impl Shore {
    pub fn new(mission: Mission) -> Self {
        let inbox = Inbox::new(mission.fleet.clone());
        Self {
            mission,
            inbox,
            heartbeat_seq: Sequencer::new(NodeId::shore()),
            path_seq: BTreeMap::new(),
            registry: BTreeMap::new(),
            slots: BTreeMap::new(),
            phase: Phase::Discovering,
            now_s: f64::NEG_INFINITY,
            started_s: None,
            last_heartbeat_s: None,
            bad_messages: 0,
            planned_s: None,
            finished: None,
            dirty: false,
            records: Vec::new(),
            resumed: None,
            notes: Vec::new(),
            commands: BTreeMap::new(),
            cmd_seq: BTreeMap::new(),
        }
    }

    /// A shore that carries on from `journal` (see `docs/protocol.md` §13):
    /// the same start epoch and deconfliction delays; acknowledged paths kept and not sent
    /// again; pending ones sent again (as they were, while their epoch is far enough ahead);
    /// refused, unacknowledged and completed vehicles left as they were; the counts of losses,
    /// attempts and nacks carried on. Tracking statistics start again. A journal of a finished
    /// mission gives a finished shore whose [`Shore::summary`] is the journal's. A journal of
    /// another mission, or one that does not fit this mission, is an error naming the files.
    pub fn resume(mission: Mission, journal: &Journal) -> Result<Self, ShoreError> {
        journal.check(&mission)?;
        let file = journal
            .source
            .clone()
            .unwrap_or_else(|| PathBuf::from("journal"));
        let bad = |message: String| ShoreError::Journal {
            file: file.clone(),
            message,
        };
        let mut shore = Self::new(mission);
        shore.records = journal.records.clone();
        if let Some(s) = &journal.finished {
            shore.phase = Phase::Finished;
            shore.finished = Some(s.clone());
            shore.planned_s = journal.planned_t_s;
            return Ok(shore);
        }
        if let Some(epoch_s) = journal.start_epoch_s {
            if !epoch_s.is_finite() {
                return Err(bad(format!("start_epoch_s: not a number ({epoch_s})")));
            }
            shore.phase = Phase::Running { epoch_s };
            shore.planned_s = journal.planned_t_s;
            // Spares' takeovers last, each once the vehicle it took over from is planned (a
            // spare may take over from a spare).
            let mut order: Vec<usize> = (0..journal.vehicles.len())
                .filter(|&i| journal.vehicles[i].takeover.is_none())
                .collect();
            let mut left: Vec<usize> = (0..journal.vehicles.len())
                .filter(|&i| journal.vehicles[i].takeover.is_some())
                .collect();
            while !left.is_empty() {
                let before = left.len();
                let ready: Vec<usize> = left
                    .iter()
                    .copied()
                    .filter(|&i| {
                        let of = &journal.vehicles[i]
                            .takeover
                            .as_ref()
                            .expect("a takeover")
                            .of;
                        order.iter().any(|&k| &journal.vehicles[k].vehicle == of)
                    })
                    .collect();
                left.retain(|i| !ready.contains(i));
                order.extend(ready);
                if left.len() == before {
                    let jv = &journal.vehicles[left[0]];
                    return Err(bad(format!(
                        "vehicles[{}].takeover.of: `{}` has no slot in the journal",
                        left[0],
                        jv.takeover.as_ref().expect("a takeover").of
                    )));
                }
            }
            for i in order {
                let jv = &journal.vehicles[i];
                let at = format!("vehicles[{i}]");
                if let Some(t) = &jv.takeover {
                    let planned = shore.plan_takeover(&jv.vehicle, t).map_err(|m| {
                        bad(format!(
                            "{at}.takeover: `{}` cannot take over again: {m}",
                            jv.vehicle
                        ))
                    })?;
                    shore.mission.vehicles.push(planned.planned);
                }
                let index = shore
                    .mission
                    .vehicles
                    .iter()
                    .position(|v| v.id == jv.vehicle)
                    .ok_or_else(|| bad(format!("{at}: `{}` is not in the mission", jv.vehicle)))?;
                if !jv.shift_s.is_finite() || jv.shift_s < 0.0 {
                    return Err(bad(format!("{at}.shift_s: {} is not a delay", jv.shift_s)));
                }
                if !jv.lag_s.is_finite() || jv.lag_s < 0.0 {
                    return Err(bad(format!("{at}.lag_s: {} is not a delay", jv.lag_s)));
                }
                if jv.paused_tau_s.is_some_and(|t| !t.is_finite() || t < 0.0) {
                    return Err(bad(format!("{at}.paused_tau_s: not a path time")));
                }
                let mut slot = Slot::new(index, jv.shift_s);
                slot.assign = jv.assign;
                slot.attempts = jv.attempts;
                slot.nacks = jv.nacks;
                slot.done = jv.done;
                slot.prior_lost = jv.times_lost;
                slot.prior_rejoins = jv.rejoins;
                slot.prior_sent = jv.sent.clone();
                slot.lag_s = jv.lag_s;
                slot.paused_tau_s = jv.paused_tau_s;
                slot.aborted = jv.aborted;
                slot.taken_over_by = jv.taken_over_by.clone();
                slot.takeover = jv.takeover.clone();
                if let Some(a) = &jv.acked {
                    let axes = &a.assignment.axes;
                    let references =
                        shoal_agent::path::to_reference_set(axes).map_err(|(axis, e)| {
                            bad(format!("{at}.acked.assignment.axes.{axis}: {e}"))
                        })?;
                    slot.active = Some(Active {
                        seq: a.seq,
                        boot: a.boot,
                        sent_t_s: a.sent_t_s,
                        acked_t_s: a.acked_t_s,
                        assignment: a.assignment.clone(),
                        start_epoch_s: a.assignment.start_epoch_s,
                        duration_s: a.assignment.duration_s,
                        references,
                        axes: axes_of(axes),
                    });
                }
                match jv.assign {
                    Assign::Acked if slot.active.is_none() => {
                        return Err(bad(format!(
                            "{at}: `{}` is acked but has no acked assignment",
                            jv.vehicle
                        )));
                    }
                    Assign::Acked => slot.confirm = !jv.done,
                    Assign::Pending => {
                        slot.resend = jv.sent.as_ref().map(|s| Sent {
                            boot: s.boot,
                            t_s: s.sent_t_s,
                            assignment: s.assignment.clone(),
                        });
                    }
                    _ => {}
                }
                if shore.slots.insert(jv.vehicle.clone(), slot).is_some() {
                    return Err(bad(format!("{at}: `{}` is listed twice", jv.vehicle)));
                }
            }
        }
        shore.resumed = Some((file.clone(), journal.written_t_s));
        shore.dirty = true;
        Ok(shore)
    }

    /// The journal as it stands (what [`Action::Journal`] carries).
    pub fn journal(&self) -> Journal {
        let epoch_s = self
            .start_epoch_s()
            .or(self.finished.as_ref().and_then(|s| s.start_epoch_s));
        let vehicles = self
            .slots
            .iter()
            .map(|(id, s)| {
                let e = self.registry.get(id);
                let planned = epoch_s.map_or(0.0, |e| s.planned_start_s(e));
                let offset = |a: &PathAssignment| (a.start_epoch_s - planned).max(0.0);
                let sent = s
                    .sent
                    .iter()
                    .next_back()
                    .map(|(&seq, x)| SentAssignment {
                        boot: x.boot,
                        seq,
                        sent_t_s: x.t_s,
                        acked_t_s: None,
                        tau_offset_s: offset(&x.assignment),
                        assignment: x.assignment.clone(),
                    })
                    .or_else(|| s.prior_sent.clone());
                let acked = s.active.as_ref().map(|a| SentAssignment {
                    boot: a.boot,
                    seq: a.seq,
                    sent_t_s: a.sent_t_s,
                    acked_t_s: a.acked_t_s,
                    tau_offset_s: offset(&a.assignment),
                    assignment: a.assignment.clone(),
                });
                JournalVehicle {
                    vehicle: id.clone(),
                    shift_s: s.shift_s,
                    assign: s.assign,
                    attempts: s.attempts,
                    nacks: s.nacks,
                    done: s.done,
                    times_lost: s.prior_lost + e.map_or(0, |e| e.times_lost),
                    rejoins: s.prior_rejoins + e.map_or(0, |e| e.rejoins),
                    sent,
                    acked,
                    lag_s: s.lag_s,
                    paused_tau_s: s.paused_tau_s,
                    aborted: s.aborted,
                    taken_over_by: s.taken_over_by.clone(),
                    takeover: s.takeover.clone(),
                }
            })
            .collect();
        Journal {
            format: FORMAT.to_owned(),
            version: VERSION,
            mission: self.mission.id.clone(),
            mission_file: self.mission.file.clone(),
            mission_hash: self.mission.source_hash.clone(),
            fleet: self.mission.fleet.clone(),
            written_t_s: if self.now_s.is_finite() {
                self.now_s
            } else {
                0.0
            },
            records: self.records.clone(),
            planned_t_s: self.planned_s,
            start_epoch_s: epoch_s,
            vehicles,
            finished: self.finished.clone(),
            source: None,
        }
    }

    /// The shell records this session to `file` (listed in the journal).
    pub fn recording(&mut self, file: PathBuf) {
        self.records.push(file);
        self.dirty = true;
    }

    /// A report for the operator from the shell, made (with fleet time) at the next event.
    pub fn note(&mut self, level: Level, what: What, detail: String) {
        self.notes.push((level, what, detail));
    }

    /// The journal this shore resumed from, if any.
    pub fn resumed_from(&self) -> Option<&std::path::Path> {
        self.resumed.as_ref().map(|(p, _)| p.as_path())
    }

    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    /// The common start epoch, once planned.
    pub fn start_epoch_s(&self) -> Option<f64> {
        match self.phase {
            Phase::Running { epoch_s } => Some(epoch_s),
            _ => None,
        }
    }

    pub fn is_finished(&self) -> bool {
        self.phase == Phase::Finished
    }

    /// The fleet registry.
    pub fn registry(&self) -> Vec<VehicleStatus> {
        self.registry
            .iter()
            .map(|(id, e)| VehicleStatus {
                vehicle: id.clone(),
                alive: e.alive,
                lost: e.lost,
                in_mission: self.mission.vehicle(id).is_some(),
                mode: e.mode,
                failsafe: e.failsafe,
                last_state_t_s: e.last_state_t_s,
            })
            .collect()
    }

    /// The subscription the shell needs for [`Event::Alive`]: `shoal/<fleet>/*/alive`.
    pub fn liveliness_key(&self) -> String {
        every_vehicle(&self.mission.fleet, VehicleTopic::Alive)
    }

    /// Feeds one event at fleet time `now_s` (a non-finite or earlier time is ignored and the
    /// last one kept: the shore's clock never runs backwards).
    pub fn handle(&mut self, event: Event, now_s: f64) -> Vec<Action> {
        if now_s.is_finite() && now_s > self.now_s {
            self.now_s = now_s;
        }
        if !self.now_s.is_finite() {
            // No finite time seen yet: nothing can be stamped.
            return Vec::new();
        }
        if self.phase == Phase::Finished {
            return Vec::new();
        }
        self.started_s.get_or_insert(self.now_s);
        let mut out = Vec::new();
        for (level, what, detail) in std::mem::take(&mut self.notes) {
            self.report(&mut out, level, None, what, detail);
        }
        if let Some((file, written_t_s)) = self.resumed.take() {
            self.report_resume(&file, written_t_s, &mut out);
        }
        match event {
            Event::Tick => {}
            Event::Alive { vehicle, alive } => self.alive(vehicle, alive, &mut out),
            Event::Sample { key, payload } => self.sample(&key, &payload, &mut out),
            Event::Reply {
                vehicle,
                seq,
                reply,
            } => self.reply(vehicle, seq, reply, &mut out),
            Event::Operator { target, command } => self.operator(target, command, &mut out),
            Event::CommandReply {
                vehicle,
                seq,
                reply,
            } => self.command_reply(vehicle, seq, reply, &mut out),
        }
        self.timers(&mut out);
        if self.dirty {
            self.dirty = false;
            // First: what is reported (acked, done, …) is on disk, and the shell stops at
            // `Finished`.
            out.insert(0, Action::Journal(Box::new(self.journal())));
        }
        out
    }

    fn report_resume(&self, file: &std::path::Path, written_t_s: f64, out: &mut Vec<Action>) {
        let now = self.now_s;
        let epoch_s = self.start_epoch_s();
        let mut kept = Vec::new();
        let mut again = Vec::new();
        let mut settled = Vec::new();
        for (id, s) in &self.slots {
            match (s.assign, s.done) {
                (_, true) => settled.push(format!("{id} done")),
                (Assign::Acked, _) => kept.push(format!(
                    "{id} (#{})",
                    s.active.as_ref().map_or(0, |a| a.seq)
                )),
                (Assign::Pending, _) => again.push(id.to_string()),
                (other, _) => settled.push(format!("{id} {other:?}").to_lowercase()),
            }
        }
        let list = |v: &[String]| {
            if v.is_empty() {
                "none".to_owned()
            } else {
                v.join(", ")
            }
        };
        let plan = match epoch_s {
            Some(e) => format!(
                "start epoch t = {e:.2} s; acknowledged paths kept: {}; to assign again: {}; settled: {}",
                list(&kept),
                list(&again),
                list(&settled)
            ),
            None => "nothing was planned yet: discovering".to_owned(),
        };
        self.report(
            out,
            Level::Info,
            None,
            What::Resumed {
                written_t_s,
                start_epoch_s: epoch_s,
            },
            format!(
                "resumed from {} at fleet time t = {now:.2} s (journal of t = {written_t_s:.2} s): {plan}",
                file.display()
            ),
        );
    }

    fn report(
        &self,
        out: &mut Vec<Action>,
        level: Level,
        vehicle: Option<&VehicleId>,
        what: What,
        detail: String,
    ) {
        out.push(Action::Report(Report {
            t_s: self.now_s,
            level,
            vehicle: vehicle.cloned(),
            what,
            detail,
        }));
    }

    fn bad(
        &mut self,
        out: &mut Vec<Action>,
        vehicle: Option<&VehicleId>,
        key: &str,
        detail: String,
    ) {
        self.bad_messages += 1;
        self.report(
            out,
            Level::Warn,
            vehicle,
            What::BadMessage {
                key: key.to_owned(),
            },
            detail,
        );
    }

    // -----------------------------------------------------------------------------------------
    // Registry

    fn alive(&mut self, vehicle: VehicleId, alive: bool, out: &mut Vec<Action>) {
        let in_mission = self.mission.vehicle(&vehicle).is_some();
        let now = self.now_s;
        let first = !self.registry.contains_key(&vehicle);
        let entry = self
            .registry
            .entry(vehicle.clone())
            .or_insert_with(Entry::new);
        if alive == entry.alive && !first {
            return;
        }
        entry.alive = alive;
        if alive {
            if first {
                let detail = if in_mission {
                    "liveliness token appeared".to_owned()
                } else {
                    "liveliness token appeared; not part of this mission".to_owned()
                };
                self.report(
                    out,
                    Level::Info,
                    Some(&vehicle),
                    What::Discovered { in_mission },
                    detail,
                );
            } else if entry.lost {
                entry.lost = false;
                entry.rejoins += 1;
                entry.last_state_rx_s = None;
                self.dirty |= self.slots.contains_key(&vehicle);
                self.report(
                    out,
                    Level::Info,
                    Some(&vehicle),
                    What::Rejoined,
                    "liveliness token reappeared".into(),
                );
                self.rejoined(&vehicle);
                self.surface_if_taken_over(&vehicle, out);
            }
        } else {
            // A restarted agent is a new session (`boot`) and counts from 1 on its own.
            if !entry.lost {
                entry.lost = true;
                entry.times_lost += 1;
                self.dirty |= self.slots.contains_key(&vehicle);
                let since = entry
                    .last_state_t_s
                    .map(|t| format!("; last state at t = {t:.2} s"))
                    .unwrap_or_default();
                self.report(
                    out,
                    Level::Alarm,
                    Some(&vehicle),
                    What::Lost {
                        cause: LostCause::Liveliness,
                    },
                    format!("liveliness token disappeared at t = {now:.2} s{since}"),
                );
                self.take_over(&vehicle, out);
            }
        }
    }

    // -----------------------------------------------------------------------------------------
    // Samples

    fn sample(&mut self, key: &str, payload: &[u8], out: &mut Vec<Action>) {
        let parsed = match Key::parse(key) {
            Ok(k) => k,
            Err(e) => return self.bad(out, None, key, e.to_string()),
        };
        let Key::Vehicle { vehicle, topic, .. } = parsed else {
            // Tank traffic, the clock, our own heartbeats: recorded by the shell, not judged.
            return;
        };
        match topic {
            VehicleTopic::State => {
                match self.inbox.receive::<VehicleState>(key, payload, self.now_s) {
                    Ok(env) => self.state(&vehicle, env.header.t_s, &env.body, out),
                    Err(e) => self.bad(out, Some(&vehicle), key, e.to_string()),
                }
            }
            VehicleTopic::Telemetry => {
                match self.inbox.receive::<Telemetry>(key, payload, self.now_s) {
                    Ok(env) => {
                        let Some(e) = self.registry.get_mut(&vehicle) else {
                            return;
                        };
                        let was = e.telemetry.as_ref().and_then(|t| t.actuator_fault.clone());
                        let fault = env.body.actuator_fault.clone();
                        e.telemetry = Some(env.body);
                        if let Some(f) = fault
                            && was.is_none_or(|w| w.since_s != f.since_s)
                        {
                            self.report(
                                out,
                                Level::Alarm,
                                Some(&vehicle),
                                What::ActuatorFault {
                                    axis: f.axis,
                                    thruster: f.thruster,
                                },
                                f.detail,
                            );
                        }
                    }
                    Err(e) => self.bad(out, Some(&vehicle), key, e.to_string()),
                }
            }
            VehicleTopic::Failsafe => match self
                .inbox
                .receive::<FailsafeTransition>(key, payload, self.now_s)
            {
                Ok(env) => self.failsafe(&vehicle, &env.body, out),
                Err(e) => self.bad(out, Some(&vehicle), key, e.to_string()),
            },
            // Requests (ours or an operator's) and liveliness: nothing to judge.
            VehicleTopic::Path | VehicleTopic::Cmd | VehicleTopic::Alive => {}
        }
    }

    fn state(
        &mut self,
        vehicle: &VehicleId,
        t_s: f64,
        state: &VehicleState,
        out: &mut Vec<Action>,
    ) {
        let now = self.now_s;
        let entry = self
            .registry
            .entry(vehicle.clone())
            .or_insert_with(Entry::new);
        entry.last_state_rx_s = Some(now);
        entry.last_state_t_s = Some(t_s);
        entry.mode = Some(state.mode);
        entry.pose = Some(state.pose);
        entry.state_messages += 1;
        if entry.lost && entry.alive {
            // It was silent, not gone: the same process (and path) carries on.
            entry.lost = false;
            entry.rejoins += 1;
            self.dirty |= self.slots.contains_key(vehicle);
            self.report(
                out,
                Level::Info,
                Some(vehicle),
                What::Rejoined,
                "state resumed".into(),
            );
        }
        let settle = self.mission.monitor.settle_s;
        let limits = self.mission.monitor.max_error;
        let Some(slot) = self.slots.get_mut(vehicle) else {
            return;
        };
        let missing = std::mem::take(&mut slot.confirm)
            && state.mode == AgentMode::Idle
            && slot.assign == Assign::Acked;
        if missing {
            // Resumed with a path this agent no longer has: a new process.
            self.report(
                out,
                Level::Warn,
                Some(vehicle),
                What::PathMissing,
                "acknowledged before the shore restarted, but reports `idle`: assigning the rest of its path again".into(),
            );
            return self.reassign(vehicle, out);
        }
        let Some(slot) = self.slots.get_mut(vehicle) else {
            return;
        };
        let Some(active) = &slot.active else {
            return;
        };
        let mut reports = Vec::new();
        let mut errors = shoal_msgs::PathErrors::default();
        if state.mode == AgentMode::Tracking {
            let tau = (t_s - active.start_epoch_s).clamp(0.0, active.duration_s);
            let targets = active.references.sample(tau);
            let p = &state.pose;
            let settled = t_s >= active.start_epoch_s + settle;
            for &axis in &active.axes {
                let i = axis.index();
                let actual = match axis {
                    Axis::X => p.north_m,
                    Axis::Y => p.east_m,
                    Axis::Z => Some(p.depth_m),
                    Axis::Roll => Some(p.roll_rad),
                    Axis::Pitch => Some(p.pitch_rad),
                    Axis::Yaw => Some(p.yaw_rad),
                };
                let Some(x) = actual else { continue };
                let xd = targets.axes[i].value;
                let e = if axis.is_angle() {
                    angle_error(xd, x)
                } else {
                    xd - x
                };
                errors.set(axis, Some(e));
                if !settled {
                    continue;
                }
                let s = &mut slot.stats[i];
                s.sum_sq += e * e;
                s.max_abs = s.max_abs.max(e.abs());
                s.n += 1;
                if let Some(limit) = limits.get(axis) {
                    if !s.over && e.abs() > limit {
                        s.over = true;
                        reports.push((
                            Level::Warn,
                            What::TrackingError {
                                axis,
                                error: e,
                                limit,
                            },
                            format!(
                                "|e_{axis}| = {:.3} {} > {limit} at t = {t_s:.2} s",
                                e.abs(),
                                axis.unit()
                            ),
                        ));
                    } else if s.over && e.abs() < 0.8 * limit {
                        s.over = false;
                        reports.push((
                            Level::Info,
                            What::TrackingRecovered { axis, error: e },
                            format!(
                                "|e_{axis}| = {:.3} {} back below {limit}",
                                e.abs(),
                                axis.unit()
                            ),
                        ));
                    }
                }
            }
        }
        if state.mode == AgentMode::Done
            && !slot.done
            && slot.assign == Assign::Acked
            && t_s >= active.start_epoch_s + active.duration_s - 1e-9
        {
            slot.done = true;
            self.dirty = true;
            reports.push((
                Level::Info,
                What::VehicleDone,
                format!("path finished at t = {t_s:.2} s"),
            ));
        }
        if let Some(e) = self.registry.get_mut(vehicle) {
            e.error = errors;
        }
        for (level, what, detail) in reports {
            self.report(out, level, Some(vehicle), what, detail);
        }
    }

    fn failsafe(&mut self, vehicle: &VehicleId, t: &FailsafeTransition, out: &mut Vec<Action>) {
        let entry = self
            .registry
            .entry(vehicle.clone())
            .or_insert_with(Entry::new);
        entry.failsafe = t.to;
        let detail = format!("{:?} → {:?} ({:?}): {}", t.from, t.to, t.cause, t.detail);
        if t.to == FailsafeMode::Nominal {
            self.report(
                out,
                Level::Info,
                Some(vehicle),
                What::FailsafeCleared { cause: t.cause },
                detail,
            );
        } else {
            let level = if t.alarm || t.to == FailsafeMode::Stopped {
                Level::Alarm
            } else {
                Level::Warn
            };
            let what = What::FailsafeEntered {
                mode: t.to,
                cause: t.cause,
                alarm: t.alarm,
            };
            self.report(out, level, Some(vehicle), what, detail);
        }
    }

    // -----------------------------------------------------------------------------------------
    // Assignment

    fn path_key(&self, vehicle: &VehicleId) -> String {
        Key::vehicle(&self.mission.fleet, vehicle, VehicleTopic::Path).to_string()
    }

    /// The assignment for `vehicle` if sent now: the planned one while its epoch is at least
    /// `min_lead_s` ahead, else the rest of the path from `start_lead_s` ahead.
    fn assignment_now(&self, slot: &Slot, epoch_s: f64) -> Option<PathAssignment> {
        let v = &self.mission.vehicles[slot.index];
        let planned = slot.planned_start_s(epoch_s);
        let now = self.now_s;
        let a = &self.mission.assignment;
        if let Some(r) = &slot.resend
            && r.assignment.start_epoch_s >= now + a.min_lead_s
            && !slot.force_retime
        {
            return Some(r.assignment.clone());
        }
        if planned >= now + a.min_lead_s && !slot.force_retime {
            return Some(PathAssignment {
                mission_id: self.mission.id.clone(),
                start_epoch_s: planned,
                duration_s: v.duration_s,
                axes: v.axes.clone(),
            });
        }
        let start = now + self.mission.start_lead_s;
        let offset = (start - planned).max(0.0);
        let rest = v.duration_s - offset;
        // Less than a control period or so left is nothing worth sending.
        if rest < 0.5 {
            return None;
        }
        Some(PathAssignment {
            mission_id: self.mission.id.clone(),
            start_epoch_s: start,
            duration_s: rest,
            axes: advance_axes(&v.axes, offset),
        })
    }

    fn send(&mut self, vehicle: &VehicleId, out: &mut Vec<Action>) {
        let Phase::Running { epoch_s } = self.phase else {
            return;
        };
        let Some(slot) = self.slots.get(vehicle) else {
            return;
        };
        let Some(assignment) = self.assignment_now(slot, epoch_s) else {
            let slot = self.slots.get_mut(vehicle).expect("present");
            slot.assign = Assign::Over;
            self.dirty = true;
            self.report(
                out,
                Level::Warn,
                Some(vehicle),
                What::Unacknowledged { attempts: 0 },
                "nothing of the path is left to assign".into(),
            );
            return;
        };
        let now = self.now_s;
        let header = self
            .path_seq
            .entry(vehicle.clone())
            .or_insert_with(|| Sequencer::new(NodeId::shore()))
            .next(now);
        let (seq, boot) = (header.seq, header.boot);
        let payload = match encode(&header, &assignment) {
            Ok(p) => p,
            Err(e) => {
                // The mission was validated, so this is a bug, not bad input: say so loudly.
                let slot = self.slots.get_mut(vehicle).expect("present");
                slot.assign = Assign::Refused;
                self.dirty = true;
                self.report(
                    out,
                    Level::Alarm,
                    Some(vehicle),
                    What::MissionRejected,
                    format!("cannot encode the path: {e}"),
                );
                return;
            }
        };
        let key = self.path_key(vehicle);
        let slot = self.slots.get_mut(vehicle).expect("present");
        slot.attempts += 1;
        slot.last_sent_s = Some(now);
        slot.force_retime = false;
        let attempt = slot.attempts;
        let (start, dur) = (assignment.start_epoch_s, assignment.duration_s);
        slot.sent.insert(
            seq,
            Sent {
                boot,
                t_s: now,
                assignment,
            },
        );
        self.dirty = true;
        out.push(Action::Query {
            vehicle: vehicle.clone(),
            key,
            seq,
            payload,
        });
        self.report(
            out,
            Level::Info,
            Some(vehicle),
            What::Assigned {
                seq,
                attempt,
                start_epoch_s: start,
                duration_s: dur,
            },
            format!("path query #{seq} (attempt {attempt}): start t = {start:.2} s for {dur:.2} s"),
        );
    }

    /// A vehicle whose token came back: the same process after a cut (it still has its path,
    /// and a link-loss hold ends by itself) or a new one (it reports `idle`). Its first state
    /// tells ([`Slot::confirm`]); a pending assignment is simply retried.
    fn rejoined(&mut self, vehicle: &VehicleId) {
        if let Some(slot) = self.slots.get_mut(vehicle)
            && slot.assign == Assign::Acked
            && !slot.done
        {
            slot.confirm = true;
        }
    }

    /// A rejoining vehicle lost its path with its process: assign the rest again.
    fn reassign(&mut self, vehicle: &VehicleId, out: &mut Vec<Action>) {
        let Some(slot) = self.slots.get_mut(vehicle) else {
            return;
        };
        if !matches!(slot.assign, Assign::Pending | Assign::Acked) || slot.done {
            return;
        }
        slot.assign = Assign::Pending;
        slot.active = None;
        slot.attempts = 0;
        slot.sent.clear();
        slot.resend = None;
        slot.confirm = false;
        self.send(vehicle, out);
    }

    fn reply(
        &mut self,
        vehicle: VehicleId,
        seq: u64,
        reply: Result<Vec<u8>, String>,
        out: &mut Vec<Action>,
    ) {
        let key = self.path_key(&vehicle);
        let payload = match reply {
            Ok(p) => p,
            // No ack: the retry timer sends again.
            Err(_) => return,
        };
        let ack: Ack = match self.inbox.receive::<Ack>(&key, &payload, self.now_s) {
            Ok(env) => env.body,
            Err(e) => {
                return self.bad(
                    out,
                    Some(&vehicle),
                    &key,
                    format!("reply to path query #{seq}: {e}"),
                );
            }
        };
        if ack.request_kind != Kind::PathAssignment || ack.request_seq != seq {
            return self.bad(
                out,
                Some(&vehicle),
                &key,
                format!(
                    "reply to path query #{seq} answers a `{}` #{}",
                    ack.request_kind, ack.request_seq
                ),
            );
        }
        if ack
            .mission_id
            .as_ref()
            .is_some_and(|m| m != &self.mission.id)
        {
            return self.bad(
                out,
                Some(&vehicle),
                &key,
                format!(
                    "reply to path query #{seq} names mission {:?}",
                    ack.mission_id
                ),
            );
        }
        let Some(slot) = self.slots.get_mut(&vehicle) else {
            return;
        };
        let Some(sent) = slot.sent.get(&seq).cloned() else {
            // An answer to a request from before a rejoin: that process is gone.
            return;
        };
        let assignment = &sent.assignment;
        if ack.accepted {
            let newer = slot
                .active
                .as_ref()
                .is_none_or(|a| a.boot != sent.boot || seq > a.seq);
            if !newer {
                return;
            }
            let first = slot.assign != Assign::Acked;
            slot.assign = Assign::Acked;
            slot.resend = None;
            self.dirty = true;
            let references =
                shoal_agent::path::to_reference_set(&assignment.axes).unwrap_or_default();
            slot.active = Some(Active {
                seq,
                boot: sent.boot,
                sent_t_s: sent.t_s,
                acked_t_s: Some(self.now_s),
                assignment: assignment.clone(),
                start_epoch_s: assignment.start_epoch_s,
                duration_s: assignment.duration_s,
                references,
                axes: axes_of(&assignment.axes),
            });
            if first {
                self.report(
                    out,
                    Level::Info,
                    Some(&vehicle),
                    What::Acked {
                        seq,
                        start_epoch_s: assignment.start_epoch_s,
                    },
                    format!("accepted path query #{seq}"),
                );
            }
        } else {
            let reason = ack.reason.unwrap_or(NackReason::Malformed);
            slot.nacks += 1;
            self.dirty = true;
            if slot.assign == Assign::Acked {
                // A late nack of an older retry: the acknowledged path stands.
                return;
            }
            let final_ = is_final(reason);
            if final_ {
                slot.assign = Assign::Refused;
            } else if matches!(reason, NackReason::StartInPast | NackReason::Stale) {
                slot.force_retime = true;
            }
            let level = if final_ { Level::Alarm } else { Level::Warn };
            let then = if final_ {
                "; not retried"
            } else {
                "; will retry"
            };
            self.report(
                out,
                level,
                Some(&vehicle),
                What::Nacked {
                    seq,
                    reason,
                    permanent: final_,
                },
                format!(
                    "refused path query #{seq}: {:?}: {}{then}",
                    reason, ack.detail
                ),
            );
        }
    }

    // -----------------------------------------------------------------------------------------
    // Timers

    fn timers(&mut self, out: &mut Vec<Action>) {
        let now = self.now_s;
        let m = &self.mission.monitor;
        if self
            .last_heartbeat_s
            .is_none_or(|t| now - t >= m.heartbeat_period_s)
        {
            self.last_heartbeat_s = Some(now);
            let body = Heartbeat {
                role: Role::Shore,
                period_s: m.heartbeat_period_s,
            };
            if let Ok(payload) = encode(&self.heartbeat_seq.next(now), &body) {
                out.push(Action::Publish {
                    key: Key::shore(&self.mission.fleet, ShoreTopic::Heartbeat).to_string(),
                    payload,
                });
            }
        }
        self.silence(out);
        self.command_retries(out);
        match self.phase {
            Phase::Discovering => self.discovery(out),
            Phase::Running { epoch_s } => {
                self.retries(out);
                self.end(epoch_s, out);
            }
            Phase::Finished => {}
        }
    }

    fn silence(&mut self, out: &mut Vec<Action>) {
        let now = self.now_s;
        let limit = self.mission.monitor.lost_after_s;
        let mut lost = Vec::new();
        for (id, e) in &mut self.registry {
            if let Some(rx) = e.last_state_rx_s
                && e.alive
                && !e.lost
                && now - rx > limit
            {
                e.lost = true;
                e.times_lost += 1;
                lost.push((id.clone(), now - rx, e.last_state_t_s));
            }
        }
        for (id, silent, last) in lost {
            let last = last
                .map(|t| format!("; last state at t = {t:.2} s"))
                .unwrap_or_default();
            self.report(
                out,
                Level::Alarm,
                Some(&id),
                What::Lost {
                    cause: LostCause::Silence,
                },
                format!("no state for {silent:.2} s (limit {limit} s){last}"),
            );
            self.take_over(&id, out);
        }
    }

    fn present(&self, id: &VehicleId) -> bool {
        self.registry.get(id).is_some_and(|e| e.alive && !e.lost)
    }

    fn discovery(&mut self, out: &mut Vec<Action>) {
        let present: Vec<usize> = (0..self.mission.vehicles.len())
            .filter(|&i| self.present(&self.mission.vehicles[i].id))
            .collect();
        let all = present.len() == self.mission.vehicles.len();
        let waited = self.now_s - self.started_s.unwrap_or(self.now_s);
        let timed_out = waited >= self.mission.discovery.timeout_s;
        if !all && !timed_out {
            return;
        }
        for (i, v) in self.mission.vehicles.iter().enumerate() {
            if !present.contains(&i) {
                self.report(
                    out,
                    Level::Warn,
                    Some(&v.id),
                    What::NotDiscovered,
                    format!("not present after {waited:.1} s"),
                );
            }
        }
        if present.len() < self.mission.min_vehicles() {
            let detail = format!(
                "only {} of {} vehicles present after {waited:.1} s (at least {} needed)",
                present.len(),
                self.mission.vehicles.len(),
                self.mission.min_vehicles()
            );
            self.report(out, Level::Alarm, None, What::MissionRejected, detail);
            return self.finish(out);
        }
        let tracks: Vec<Track> = present
            .iter()
            .map(|&i| Track::from(&self.mission.vehicles[i]))
            .collect();
        let shifts = match deconflict(&tracks, &Settings::from(&self.mission.deconfliction)) {
            Ok(s) => s,
            Err(c) => {
                self.report(
                    out,
                    Level::Alarm,
                    None,
                    What::MissionRejected,
                    format!("deconfliction: {c}"),
                );
                return self.finish(out);
            }
        };
        let epoch_s = self.mission.start_epoch_s(self.now_s);
        self.phase = Phase::Running { epoch_s };
        self.planned_s = Some(self.now_s);
        self.dirty = true;
        let mut shifts_s = BTreeMap::new();
        for (&i, &shift_s) in present.iter().zip(&shifts) {
            let id = self.mission.vehicles[i].id.clone();
            shifts_s.insert(id.clone(), shift_s);
            self.slots.insert(id, Slot::new(i, shift_s));
        }
        let detail = format!(
            "{} vehicle(s), common start epoch t = {epoch_s:.2} s{}",
            present.len(),
            if shifts.iter().any(|&s| s > 0.0) {
                " (some delayed by deconfliction)"
            } else {
                ""
            }
        );
        self.report(
            out,
            Level::Info,
            None,
            What::MissionPlanned {
                start_epoch_s: epoch_s,
                shifts_s,
            },
            detail,
        );
        let ids: Vec<VehicleId> = self.slots.keys().cloned().collect();
        for id in ids {
            self.send(&id, out);
        }
    }

    /// A lost vehicle's remaining survey lanes go to the first spare of the mission that is
    /// present and free, from where that spare last said it was; the spare's path starts
    /// `start_lead_s` from now, later if deconfliction against the other vehicles' paths asks
    /// (the lost vehicle is not among them: the shore no longer knows where it is, and its own
    /// failsafe holds it, then surfaces it). Reported either way.
    fn take_over(&mut self, lost: &VehicleId, out: &mut Vec<Action>) {
        let Phase::Running { epoch_s } = self.phase else {
            return;
        };
        if self.mission.spares.is_empty() {
            return;
        }
        let Some(slot) = self.slots.get(lost) else {
            return;
        };
        if slot.done
            || slot.aborted
            || slot.taken_over_by.is_some()
            || !matches!(slot.assign, Assign::Pending | Assign::Acked)
        {
            return;
        }
        let duration_s = self.mission.vehicles[slot.index].duration_s;
        let tau_s = slot
            .paused_tau_s
            .unwrap_or(self.now_s - slot.planned_start_s(epoch_s))
            .clamp(0.0, duration_s);
        let free: Vec<VehicleId> = self
            .mission
            .spares
            .iter()
            .map(|s| s.id.clone())
            .filter(|id| !self.slots.contains_key(id) && self.present(id))
            .collect();
        // Where the lost vehicle was last seen: its failsafe holds it there, then takes it up
        // (and one whose agent died sinks there if heavier than water), so the spare keeps
        // clear of that column, leaving out a lane that passes through it.
        let off = self.mission.deconfliction.strategy == crate::deconflict::Strategy::Off;
        let column = self
            .registry
            .get(lost)
            .and_then(|e| e.pose)
            .filter(|_| !off)
            .and_then(|p| {
                let (n, e) = (p.north_m?, p.east_m?);
                let r = self.mission.vehicle(lost)?.hull_radius_m;
                Some(([n, e], r))
            });
        let mut why = Vec::new();
        for spare in free {
            let from = self.where_is(&spare);
            let mut planned = None;
            for skipped_lanes in 0.. {
                let t = JournalTakeover {
                    of: lost.clone(),
                    tau_s,
                    skipped_lanes,
                    from_ned_m: from.ned_m,
                    from_yaw_rad: from.yaw_rad,
                };
                let p = match self.plan_takeover(&spare, &t) {
                    Ok(p) => p,
                    Err(e) => {
                        why.push(format!("{spare}: {e}"));
                        break;
                    }
                };
                match column.and_then(|c| self.through_column(&p.planned, c)) {
                    None => {
                        planned = Some((t, p));
                        break;
                    }
                    Some(d) => why.push(format!(
                        "{spare}: lane {} passes {d:.2} m from where {lost} was last seen",
                        p.first_lane
                    )),
                }
            }
            let Some((t, planned)) = planned else {
                continue;
            };
            let shift_s = match self.spare_shift(&planned.planned, epoch_s) {
                Ok(s) => s,
                Err(e) => {
                    why.push(format!("{spare}: {e}"));
                    continue;
                }
            };
            let start = epoch_s + shift_s;
            let (first_lane, lanes) = (planned.first_lane, planned.lanes);
            let index = self.mission.vehicles.len();
            self.mission.vehicles.push(planned.planned);
            let skipped = t.skipped_lanes;
            let mut slot = Slot::new(index, shift_s);
            slot.takeover = Some(t);
            self.slots.insert(spare.clone(), slot);
            self.slots.get_mut(lost).expect("present").taken_over_by = Some(spare.clone());
            self.dirty = true;
            let left = if skipped > 0 {
                format!(
                    "; {skipped} lane(s) from lane {} left undone ({})",
                    first_lane - skipped,
                    why.join("; ")
                )
            } else {
                String::new()
            };
            self.report(
                out,
                if skipped > 0 { Level::Alarm } else { Level::Warn },
                Some(lost),
                What::TakenOver {
                    by: spare.clone(),
                    first_lane,
                    lanes,
                    skipped_lanes: skipped,
                    start_epoch_s: start,
                },
                format!(
                    "lost at τ = {tau_s:.1} s of its path: spare {spare} mows {lanes} of its remaining lane(s) from lane {first_lane}, starting t = {start:.2} s{left}"
                ),
            );
            self.send(&spare, out);
            return;
        }
        let detail = if why.is_empty() {
            "no spare of the mission is present and free".to_owned()
        } else {
            why.join("; ")
        };
        self.report(
            out,
            Level::Alarm,
            Some(lost),
            What::TakeoverImpossible,
            format!("its remaining lanes stay undone: {detail}"),
        );
    }

    /// The spare's path of takeover `t` ([`Mission::take_over`]).
    fn plan_takeover(
        &self,
        spare: &VehicleId,
        t: &JournalTakeover,
    ) -> Result<crate::mission::Takeover, String> {
        let s = self
            .mission
            .spare(spare)
            .ok_or_else(|| format!("`{spare}` is not a spare of the mission"))?;
        let lost = self
            .mission
            .vehicle(&t.of)
            .ok_or_else(|| format!("`{}` has no path in the mission", t.of))?;
        let from = crate::plan::Start {
            ned_m: t.from_ned_m,
            yaw_rad: t.from_yaw_rad,
        };
        self.mission
            .take_over(lost, t.tau_s, t.skipped_lanes, s, from)
    }

    /// The closest the path comes, horizontally, to a vertical column at `center` (the
    /// lost vehicle's last x-y, `radius` its hull), when closer than both hulls and the safety
    /// distance: sampled every 50 ms, less what the path can move between samples.
    fn through_column(
        &self,
        path: &crate::mission::PlannedVehicle,
        (center, radius): ([f64; 2], f64),
    ) -> Option<f64> {
        let keep = radius + path.hull_radius_m + self.mission.deconfliction.safety_distance_m;
        let dt = 0.05;
        let slack = 0.5 * path.max_speed_m_s * dt;
        let n = (path.duration_s / dt).ceil() as usize;
        let closest = (0..=n)
            .map(|k| {
                let s = path.references.sample((k as f64 * dt).min(path.duration_s));
                (s.axes[0].value - center[0]).hypot(s.axes[1].value - center[1])
            })
            .fold(f64::INFINITY, f64::min);
        (closest - slack < keep).then_some(closest)
    }

    /// Where a vehicle last said it was, else where the mission says its spare waits.
    fn where_is(&self, id: &VehicleId) -> crate::plan::Start {
        let pose = self.registry.get(id).and_then(|e| e.pose);
        match pose {
            Some(shoal_msgs::Pose {
                north_m: Some(n),
                east_m: Some(e),
                depth_m,
                yaw_rad,
                ..
            }) => crate::plan::Start {
                ned_m: Some([n, e, depth_m.max(0.0)]),
                yaw_rad: Some(yaw_rad),
            },
            _ => self
                .mission
                .spare(id)
                .map(|s| s.start())
                .unwrap_or_default(),
        }
    }

    /// The spare's delay after the common epoch: from `start_lead_s` ahead of now, then in
    /// `shift_step_s` steps up to `max_shift_s` more under `time-shift` until it keeps clear of
    /// every other vehicle that still has a path (done ones hold their end); `reject` refuses a
    /// conflict, `off` does not look.
    fn spare_shift(
        &self,
        planned: &crate::mission::PlannedVehicle,
        epoch_s: f64,
    ) -> Result<f64, String> {
        let earliest = (self.now_s + self.mission.start_lead_s - epoch_s).max(0.0);
        let settings = Settings::from(&self.mission.deconfliction);
        if settings.strategy == crate::deconflict::Strategy::Off {
            return Ok(earliest);
        }
        let mut tracks = Vec::new();
        let mut shifts = Vec::new();
        for (id, s) in &self.slots {
            let gone = self.registry.get(id).is_none_or(|e| e.lost || !e.alive);
            if s.aborted || s.taken_over_by.is_some() || gone {
                continue;
            }
            tracks.push(Track::from(&self.mission.vehicles[s.index]));
            shifts.push(s.shift_s + s.lag_s);
        }
        tracks.push(Track::from(planned));
        let now_rel = self.now_s - epoch_s;
        let max_extra = match settings.strategy {
            crate::deconflict::Strategy::TimeShift => settings.max_shift_s,
            _ => 0.0,
        };
        let mut extra = 0.0;
        loop {
            shifts.push(earliest + extra);
            // What already happened is not a conflict: the spare waited at its start then.
            let c = crate::deconflict::conflicts(&tracks, &shifts, &settings)
                .into_iter()
                .find(|c| c.b == planned.id && c.t_s >= now_rel);
            shifts.pop();
            let Some(c) = c else {
                return Ok(earliest + extra);
            };
            extra += settings.shift_step_s;
            if extra > max_extra + 1e-9 {
                return Err(format!("deconfliction: {c}"));
            }
        }
    }

    /// A vehicle whose lanes went to a spare is back: it must not mow them too, so it surfaces.
    fn surface_if_taken_over(&mut self, vehicle: &VehicleId, out: &mut Vec<Action>) {
        let Some(by) = self
            .slots
            .get(vehicle)
            .and_then(|s| s.taken_over_by.clone())
        else {
            return;
        };
        self.report(
            out,
            Level::Warn,
            Some(vehicle),
            What::BackAfterTakeover { by: by.clone() },
            format!("back, but its lanes went to spare {by}: told to surface"),
        );
        self.order(vehicle, CommandKind::Surface, out);
    }

    fn retries(&mut self, out: &mut Vec<Action>) {
        let now = self.now_s;
        let a = self.mission.assignment.clone();
        let due: Vec<VehicleId> = self
            .slots
            .iter()
            .filter(|(id, s)| {
                s.assign == Assign::Pending
                    && !s.aborted
                    && self.present(id)
                    && s.last_sent_s.is_none_or(|t| now - t >= a.retry_interval_s)
            })
            .map(|(id, _)| id.clone())
            .collect();
        for id in due {
            let slot = self.slots.get_mut(&id).expect("present");
            if slot.attempts >= a.max_attempts {
                slot.assign = Assign::Unacknowledged;
                self.dirty = true;
                let attempts = slot.attempts;
                self.report(
                    out,
                    Level::Alarm,
                    Some(&id),
                    What::Unacknowledged { attempts },
                    format!("no acknowledgement after {attempts} attempts"),
                );
            } else {
                self.send(&id, out);
            }
        }
    }

    fn end(&mut self, epoch_s: f64, out: &mut Vec<Action>) {
        let settled = self.slots.values().all(|s| {
            s.done
                || s.aborted
                || s.taken_over_by.is_some()
                || matches!(
                    s.assign,
                    Assign::Refused | Assign::Unacknowledged | Assign::Over
                )
        });
        // A vehicle the operator paused keeps the mission open until resumed or aborted.
        let last_end = self
            .slots
            .values()
            .map(|s| {
                if s.taken_over_by.is_some() {
                    epoch_s
                } else if s.paused_tau_s.is_some() && !s.aborted {
                    f64::INFINITY
                } else {
                    s.planned_start_s(epoch_s) + self.mission.vehicles[s.index].duration_s
                }
            })
            .fold(epoch_s, f64::max);
        if settled || self.now_s >= last_end + self.mission.monitor.finish_grace_s {
            self.finish(out);
        }
    }

    fn finish(&mut self, out: &mut Vec<Action>) {
        let summary = self.summary();
        self.phase = Phase::Finished;
        self.finished = Some(summary.clone());
        self.dirty = true;
        let done = summary
            .vehicles
            .iter()
            .filter(|v| v.outcome == Outcome::Completed)
            .count();
        let detail = format!(
            "{done} of {} vehicle(s) completed their path",
            summary.vehicles.len()
        );
        let level = if summary.success {
            Level::Info
        } else {
            Level::Warn
        };
        self.report(
            out,
            level,
            None,
            What::MissionComplete {
                success: summary.success,
            },
            detail,
        );
        out.push(Action::Finished(summary));
    }

    /// The summary as it stands now (once finished, the one [`Action::Finished`] carried).
    pub fn summary(&self) -> Summary {
        if let Some(s) = &self.finished {
            return s.clone();
        }
        let vehicles: Vec<VehicleSummary> = self
            .mission
            .vehicles
            .iter()
            .map(|v| {
                let e = self.registry.get(&v.id);
                let slot = self.slots.get(&v.id);
                let outcome = match (slot, self.phase) {
                    (None, Phase::Running { .. }) => Outcome::NotDiscovered,
                    (None, _) => Outcome::NotStarted,
                    (Some(s), _) if s.aborted => Outcome::Aborted,
                    (Some(s), _) if s.done => Outcome::Completed,
                    (Some(s), _) if s.taken_over_by.is_some() => Outcome::TakenOver,
                    (Some(s), _) if s.assign == Assign::Refused => Outcome::Refused,
                    (Some(s), _) if s.assign == Assign::Unacknowledged => Outcome::Unacknowledged,
                    // No entry: not seen since a resume.
                    _ if e.is_none_or(|e| e.lost || !e.alive) => Outcome::Lost,
                    // A shore that resumed late knows the failsafe from the states alone.
                    _ if e.is_some_and(|e| {
                        e.failsafe != FailsafeMode::Nominal || e.mode == Some(AgentMode::Failsafe)
                    }) =>
                    {
                        Outcome::Failsafe
                    }
                    _ => Outcome::Unfinished,
                };
                let errors = slot
                    .map(|s| {
                        Axis::ALL
                            .into_iter()
                            .filter(|&a| s.stats[a.index()].n > 0)
                            .map(|axis| {
                                let st = s.stats[axis.index()];
                                AxisError {
                                    axis,
                                    rms: (st.sum_sq / st.n as f64).sqrt(),
                                    max_abs: st.max_abs,
                                    samples: st.n,
                                }
                            })
                            .collect()
                    })
                    .unwrap_or_default();
                VehicleSummary {
                    vehicle: v.id.clone(),
                    outcome,
                    start_epoch_s: slot.and_then(|s| s.active.as_ref().map(|a| a.start_epoch_s)),
                    shift_s: slot.map_or(0.0, |s| s.shift_s),
                    attempts: slot.map_or(0, |s| s.attempts),
                    nacks: slot.map_or(0, |s| s.nacks),
                    times_lost: slot.map_or(0, |s| s.prior_lost) + e.map_or(0, |e| e.times_lost),
                    rejoins: slot.map_or(0, |s| s.prior_rejoins) + e.map_or(0, |e| e.rejoins),
                    state_messages: e.map_or(0, |e| e.state_messages),
                    errors,
                    taken_over_by: slot.and_then(|s| s.taken_over_by.clone()),
                }
            })
            .collect();
        // A part is done when its vehicle completed it, or the spare that took it over did.
        let done = |v: &VehicleSummary| {
            let mut v = v;
            for _ in 0..=vehicles.len() {
                if v.outcome == Outcome::Completed {
                    return true;
                }
                let Some(by) = &v.taken_over_by else {
                    return false;
                };
                let Some(next) = vehicles.iter().find(|w| &w.vehicle == by) else {
                    return false;
                };
                v = next;
            }
            false
        };
        // Lanes a takeover had to leave out were not mown.
        let left_out = self
            .slots
            .values()
            .any(|s| s.takeover.as_ref().is_some_and(|t| t.skipped_lanes > 0));
        let success = vehicles.iter().all(done) && !left_out;
        Summary {
            mission: self.mission.id.clone(),
            t_s: self.now_s,
            start_epoch_s: self.start_epoch_s(),
            success,
            vehicles,
            bad_messages: self.bad_messages,
        }
    }
}

fn axes_of(axes: &PathAxes) -> Vec<Axis> {
    axes.iter().map(|(a, _)| a).collect()
}

#[cfg(test)]
#[path = "shore_tests.rs"]
mod tests;

//! A recording played back in the console: the shore's MCAP file
//! ([`shoal_shore::record`]) read into the same [`FleetView`] and [`Report`]s the live page
//! gets, at any fleet time.
//!
//! Each message is decoded once ([`Recording::from_messages`]), by its key: liveliness
//! (`…/alive`), `state`, `telemetry`, `failsafe`, the shore's path and command queries on
//! `path` and `cmd` and the vehicles' answers there (told apart by their envelope's kind). The
//! time of a message is the fleet time the shore received it (the MCAP `publish_time`).
//!
//! Tracking errors are worked out as the shore does live: e = x_d − x from each `state` while
//! the vehicle tracks, against the last path it acknowledged, at τ = t − start epoch (angles
//! wrapped); the row shows the largest |e| over the position axes (m) and over the angles (rad).
//! The story of the whole recording — every report, and per vehicle the depth, the planned
//! depth and both errors over time — goes to the page once, for the post-mission plots.
//!
//! Reports are rebuilt from what the recording holds (liveliness, failsafe transitions, path
//! and command queries and their answers, a vehicle's first `done`); what only the shore's
//! log says (its alerts on tracking error, its plan) is not in the file.

use std::collections::{BTreeMap, HashMap};

use serde::Serialize;
use shoal_control::ReferenceSet;
use shoal_control::reference::angle_error;
use shoal_msgs::{
    Ack, AgentMode, Axis, Command, CommandKind, FailsafeMode, FailsafeTransition, Key, Kind,
    PathAssignment, Pose, Telemetry, VehicleId, VehicleState, VehicleTopic, decode,
};
use shoal_shore::node::FleetView;
use shoal_shore::record::Recorded;
use shoal_shore::shore::{FleetRow, LostCause};
use shoal_shore::{Level, Report, What};

use crate::wire::PlannedPath;

/// Points per vehicle in the story's series, at most (a long recording is thinned evenly in
/// time, so the page gets the whole mission in a few hundred kB).
pub const MAX_SERIES_POINTS: usize = 2000;

/// One decoded change.
#[derive(Debug, Clone)]
enum Change {
    Alive(bool),
    State(VehicleState),
    Telemetry(Telemetry),
    Failsafe(FailsafeTransition),
    PathSent { seq: u64, path: PathAssignment },
    PathAnswer(Ack),
    CommandSent { seq: u64, command: CommandKind },
    CommandAnswer(Ack),
}

#[derive(Debug, Clone)]
struct Update {
    t_s: f64,
    vehicle: usize,
    change: Change,
}

/// A path as the vehicle follows it.
#[derive(Debug, Clone)]
struct Active {
    references: ReferenceSet,
    axes: Vec<Axis>,
    start_epoch_s: f64,
    duration_s: f64,
}

impl Active {
    fn of(p: &PathAssignment) -> Option<Self> {
        let references = shoal_agent::path::to_reference_set(&p.axes).ok()?;
        Some(Self {
            references,
            axes: Axis::ALL
                .into_iter()
                .filter(|a| p.axes.get(*a).is_some())
                .collect(),
            start_epoch_s: p.start_epoch_s,
            duration_s: p.duration_s,
        })
    }

    fn tau(&self, t_s: f64) -> f64 {
        (t_s - self.start_epoch_s).clamp(0.0, self.duration_s)
    }

    /// e = x_d − x per tracked axis the pose has (angles wrapped).
    fn errors(&self, t_s: f64, pose: &Pose) -> Vec<(Axis, f64)> {
        let targets = self.references.sample(self.tau(t_s));
        self.axes
            .iter()
            .filter_map(|&axis| {
                let x = match axis {
                    Axis::X => pose.north_m?,
                    Axis::Y => pose.east_m?,
                    Axis::Z => pose.depth_m,
                    Axis::Roll => pose.roll_rad,
                    Axis::Pitch => pose.pitch_rad,
                    Axis::Yaw => pose.yaw_rad,
                };
                let xd = targets.axes[axis.index()].value;
                Some((
                    axis,
                    if axis.is_angle() {
                        angle_error(xd, x)
                    } else {
                        xd - x
                    },
                ))
            })
            .collect()
    }
}

/// What is known of one vehicle at the playback time.
#[derive(Debug, Clone)]
struct Slot {
    seen: bool,
    alive: bool,
    mode: Option<AgentMode>,
    failsafe: FailsafeMode,
    pose: Option<Pose>,
    last_state_t_s: Option<f64>,
    thrust_n: Vec<f64>,
    sent: BTreeMap<u64, PathAssignment>,
    path_attempts: u32,
    active: Option<Active>,
    error_m: Option<f64>,
    error_rad: Option<f64>,
    /// The last command sent, its seq, and whether it is still unanswered.
    command: Option<(CommandKind, u64, bool)>,
    command_attempts: HashMap<CommandKind, u32>,
    aborted: bool,
    done: bool,
}

impl Default for Slot {
    fn default() -> Self {
        Self {
            seen: false,
            alive: false,
            mode: None,
            failsafe: FailsafeMode::Nominal,
            pose: None,
            last_state_t_s: None,
            thrust_n: Vec::new(),
            sent: BTreeMap::new(),
            path_attempts: 0,
            active: None,
            error_m: None,
            error_rad: None,
            command: None,
            command_attempts: HashMap::new(),
            aborted: false,
            done: false,
        }
    }
}

/// A recording's whole story, sent to the page once.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Story {
    pub t0_s: f64,
    pub t1_s: f64,
    pub reports: Vec<Report>,
    /// Per vehicle: `[t, depth, planned depth, largest |e| position (m), largest |e| angle
    /// (rad)]`, `null` where unknown.
    pub series: BTreeMap<VehicleId, Vec<[Option<f64>; 5]>>,
}

/// Where playback is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Playback {
    pub t_s: f64,
    pub t0_s: f64,
    pub t1_s: f64,
    pub speed: f64,
    pub playing: bool,
}

/// Why a recording cannot be played.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("the recording holds no message of a vehicle (state, telemetry, path, …)")]
    Empty,
}

/// A recording, decoded.
#[derive(Debug, Clone)]
pub struct Recording {
    updates: Vec<Update>,
    vehicles: Vec<VehicleId>,
    pub mission: String,
    pub fleet: String,
    /// Each vehicle's first path as sent (what the plan view draws).
    pub paths: BTreeMap<VehicleId, PlannedPath>,
    pub story: Story,
    /// Messages that did not decode (kept out of the playback), with the first one's topic.
    pub skipped: (usize, Option<String>),
}

impl Recording {
    /// Decodes the messages of a recording (file order; see the module docs).
    pub fn from_messages(messages: &[Recorded]) -> Result<Self, ReplayError> {
        let mut vehicles: Vec<VehicleId> = Vec::new();
        let mut updates = Vec::new();
        let mut fleet = String::new();
        let mut mission = String::new();
        let mut skipped = (0usize, None::<String>);
        for m in messages {
            let Ok(key) = Key::parse(&m.topic) else {
                continue; // not a shoal key: nothing the console shows
            };
            let Key::Vehicle {
                fleet: f,
                vehicle,
                topic,
            } = key
            else {
                continue; // clock, shore heartbeat, tank traffic
            };
            let t_s = m.publish_time_ns as f64 * 1e-9;
            let change = match decode_change(topic, &m.payload) {
                Some(Ok(c)) => c,
                Some(Err(())) => {
                    skipped.0 += 1;
                    skipped.1.get_or_insert_with(|| m.topic.clone());
                    continue;
                }
                None => continue,
            };
            if let Change::PathSent { path, .. } = &change
                && mission.is_empty()
            {
                mission = path.mission_id.to_string();
            }
            if fleet.is_empty() {
                fleet = f.to_string();
            }
            let index = match vehicles.iter().position(|v| *v == vehicle) {
                Some(i) => i,
                None => {
                    vehicles.push(vehicle);
                    vehicles.len() - 1
                }
            };
            updates.push(Update {
                t_s,
                vehicle: index,
                change,
            });
        }
        if updates.is_empty() {
            return Err(ReplayError::Empty);
        }
        updates.sort_by(|a, b| a.t_s.total_cmp(&b.t_s)); // stable: file order within a time
        let mut rec = Self {
            updates,
            vehicles,
            mission,
            fleet,
            paths: BTreeMap::new(),
            story: Story::default(),
            skipped,
        };
        rec.tell();
        Ok(rec)
    }

    pub fn vehicles(&self) -> &[VehicleId] {
        &self.vehicles
    }

    /// First and last message times, s.
    pub fn span_s(&self) -> (f64, f64) {
        (self.story.t0_s, self.story.t1_s)
    }

    /// One pass over everything: the reports, the series, the first paths.
    fn tell(&mut self) {
        let mut player = Player::new(self.vehicles.len());
        let mut reports = Vec::new();
        let mut series: Vec<Vec<[Option<f64>; 5]>> = vec![Vec::new(); self.vehicles.len()];
        let t0 = self.updates.first().map_or(0.0, |u| u.t_s);
        let t1 = self.updates.last().map_or(0.0, |u| u.t_s);
        let min_step = (t1 - t0) / MAX_SERIES_POINTS as f64;
        for u in &self.updates {
            let id = &self.vehicles[u.vehicle];
            if let Change::PathSent { path, .. } = &u.change
                && !self.paths.contains_key(id)
                && let Ok(references) = shoal_agent::path::to_reference_set(&path.axes)
            {
                self.paths.insert(
                    id.clone(),
                    PlannedPath {
                        references,
                        duration_s: path.duration_s,
                        station_ne_m: None,
                    },
                );
            }
            player.apply(u, id, Some(&mut reports));
            if matches!(u.change, Change::State(_)) {
                let s = &player.slots[u.vehicle];
                let points = &mut series[u.vehicle];
                let due = points
                    .last()
                    .and_then(|p| p[0])
                    .is_none_or(|last| u.t_s - last >= min_step);
                if due && let Some(pose) = &s.pose {
                    let planned = s
                        .active
                        .as_ref()
                        .and_then(|a| a.references.z.as_ref().map(|z| (a, z)))
                        .map(|(a, z)| z.sample(a.tau(u.t_s)).value);
                    points.push([
                        Some(u.t_s),
                        Some(pose.depth_m),
                        planned,
                        s.error_m,
                        s.error_rad,
                    ]);
                }
            }
        }
        self.story = Story {
            t0_s: t0,
            t1_s: t1,
            reports,
            series: self.vehicles.iter().cloned().zip(series).collect(),
        };
    }

    /// A player at the start of the recording.
    pub fn player(&self) -> Player {
        Player::new(self.vehicles.len())
    }

    /// The fleet as the console shows it at fleet time `t_s`, from `player` (moved there).
    pub fn view_at(&self, player: &mut Player, t_s: f64) -> FleetView {
        if t_s < player.t_s {
            *player = self.player();
        }
        while let Some(u) = self.updates.get(player.next)
            && u.t_s <= t_s
        {
            player.apply(u, &self.vehicles[u.vehicle], None);
            player.next += 1;
        }
        player.t_s = t_s;
        let start_epoch_s = player
            .slots
            .iter()
            .filter_map(|s| s.active.as_ref().map(|a| a.start_epoch_s))
            .reduce(f64::min);
        FleetView {
            t_s: Some(t_s),
            mission: self.mission.clone(),
            start_epoch_s,
            finished: t_s >= self.story.t1_s,
            vehicles: self
                .vehicles
                .iter()
                .zip(&player.slots)
                .filter(|(_, s)| s.seen)
                .map(|(id, s)| row(id, s, t_s))
                .collect(),
        }
    }
}

fn row(id: &VehicleId, s: &Slot, t_s: f64) -> FleetRow {
    let tracking = s.mode == Some(AgentMode::Tracking);
    FleetRow {
        vehicle: id.clone(),
        in_mission: !s.sent.is_empty(),
        link: if s.alive { "present" } else { "gone" },
        mode: s.mode,
        failsafe: s.failsafe,
        progress: if s.done {
            Some(1.0)
        } else {
            s.active.as_ref().map(|a| a.tau(t_s) / a.duration_s)
        },
        error_m: s.error_m.filter(|_| tracking),
        error_rad: s.error_rad.filter(|_| tracking),
        age_s: s.last_state_t_s.map(|t| (t_s - t).max(0.0)),
        pose: s.pose,
        thrust_n: s.thrust_n.clone(),
        operator: s.command.map(|(c, _, _)| c),
        operator_pending: s.command.is_some_and(|(_, _, pending)| pending),
        paused_tau_s: None,
        done: s.done,
        aborted: s.aborted,
    }
}

/// `Some(Ok)`: a change; `Some(Err)`: a payload that does not decode; `None`: a key the
/// console does not show.
fn decode_change(topic: VehicleTopic, payload: &[u8]) -> Option<Result<Change, ()>> {
    fn kind_of(payload: &[u8]) -> Option<Kind> {
        #[derive(serde::Deserialize)]
        struct Probe {
            kind: Kind,
        }
        serde_json::from_slice::<Probe>(payload)
            .ok()
            .map(|p| p.kind)
    }
    Some(match topic {
        VehicleTopic::Alive => {
            #[derive(serde::Deserialize)]
            struct Alive {
                alive: bool,
            }
            serde_json::from_slice::<Alive>(payload)
                .map(|a| Change::Alive(a.alive))
                .map_err(|_| ())
        }
        VehicleTopic::State => decode::<VehicleState>(payload)
            .map(|e| Change::State(e.body))
            .map_err(|_| ()),
        VehicleTopic::Telemetry => decode::<Telemetry>(payload)
            .map(|e| Change::Telemetry(e.body))
            .map_err(|_| ()),
        VehicleTopic::Failsafe => decode::<FailsafeTransition>(payload)
            .map(|e| Change::Failsafe(e.body))
            .map_err(|_| ()),
        VehicleTopic::Path => match kind_of(payload) {
            Some(Kind::PathAssignment) => decode::<PathAssignment>(payload)
                .map(|e| Change::PathSent {
                    seq: e.header.seq,
                    path: e.body,
                })
                .map_err(|_| ()),
            Some(Kind::Ack) => decode::<Ack>(payload)
                .map(|e| Change::PathAnswer(e.body))
                .map_err(|_| ()),
            _ => Err(()),
        },
        VehicleTopic::Cmd => match kind_of(payload) {
            Some(Kind::Command) => decode::<Command>(payload)
                .map(|e| Change::CommandSent {
                    seq: e.header.seq,
                    command: e.body.command,
                })
                .map_err(|_| ()),
            Some(Kind::Ack) => decode::<Ack>(payload)
                .map(|e| Change::CommandAnswer(e.body))
                .map_err(|_| ()),
            _ => Err(()),
        },
    })
}

/// The fleet's state part-way through a recording.
#[derive(Debug, Clone)]
pub struct Player {
    slots: Vec<Slot>,
    next: usize,
    t_s: f64,
}

impl Player {
    fn new(n: usize) -> Self {
        Self {
            slots: vec![Slot::default(); n],
            next: 0,
            t_s: f64::NEG_INFINITY,
        }
    }

    fn apply(&mut self, u: &Update, id: &VehicleId, mut reports: Option<&mut Vec<Report>>) {
        let t_s = u.t_s;
        let mut say = |level: Level, what: What, detail: String| {
            if let Some(r) = reports.as_deref_mut() {
                r.push(Report {
                    t_s,
                    level,
                    vehicle: Some(id.clone()),
                    what,
                    detail,
                });
            }
        };
        let s = &mut self.slots[u.vehicle];
        s.seen = true;
        match &u.change {
            Change::Alive(alive) => {
                match (
                    *alive,
                    s.alive,
                    s.last_state_t_s.is_some() || s.mode.is_some(),
                ) {
                    (true, false, false) => say(
                        Level::Info,
                        What::Discovered { in_mission: true },
                        "liveliness token appeared".into(),
                    ),
                    (true, false, true) => say(Level::Info, What::Rejoined, "token again".into()),
                    (false, true, _) => say(
                        Level::Warn,
                        What::Lost {
                            cause: LostCause::Liveliness,
                        },
                        "liveliness token disappeared".into(),
                    ),
                    _ => {}
                }
                s.alive = *alive;
            }
            Change::State(state) => {
                s.alive = true;
                s.mode = Some(state.mode);
                s.pose = Some(state.pose);
                s.last_state_t_s = Some(t_s);
                let (mut em, mut er) = (None::<f64>, None::<f64>);
                if state.mode == AgentMode::Tracking
                    && let Some(a) = &s.active
                {
                    for (axis, e) in a.errors(t_s, &state.pose) {
                        let slot = if axis.is_angle() { &mut er } else { &mut em };
                        *slot = Some(slot.map_or(e.abs(), |m| m.max(e.abs())));
                    }
                }
                s.error_m = em;
                s.error_rad = er;
                if state.mode == AgentMode::Done && !s.done {
                    s.done = true;
                    say(
                        Level::Info,
                        What::VehicleDone,
                        format!("path finished at t = {t_s:.2} s"),
                    );
                }
            }
            Change::Telemetry(t) => {
                s.failsafe = t.failsafe;
                s.thrust_n.clone_from(&t.thrust_n);
            }
            Change::Failsafe(f) => {
                s.failsafe = f.to;
                let level = if f.alarm {
                    Level::Alarm
                } else if f.to == FailsafeMode::Nominal {
                    Level::Info
                } else {
                    Level::Warn
                };
                let what = if f.to == FailsafeMode::Nominal {
                    What::FailsafeCleared { cause: f.cause }
                } else {
                    What::FailsafeEntered {
                        mode: f.to,
                        cause: f.cause,
                        alarm: f.alarm,
                    }
                };
                say(level, what, f.detail.clone());
            }
            Change::PathSent { seq, path } => {
                s.path_attempts += 1;
                s.sent.insert(*seq, path.clone());
                say(
                    Level::Info,
                    What::Assigned {
                        seq: *seq,
                        attempt: s.path_attempts,
                        start_epoch_s: path.start_epoch_s,
                        duration_s: path.duration_s,
                    },
                    format!(
                        "path query #{seq}: start t = {:.2} s for {:.2} s",
                        path.start_epoch_s, path.duration_s
                    ),
                );
            }
            Change::PathAnswer(ack) => {
                let seq = ack.request_seq;
                let Some(path) = s.sent.get(&seq) else {
                    return;
                };
                if ack.accepted {
                    s.active = Active::of(path);
                    s.path_attempts = 0;
                    let start_epoch_s = path.start_epoch_s;
                    say(
                        Level::Info,
                        What::Acked { seq, start_epoch_s },
                        format!("accepted path query #{seq}"),
                    );
                } else if let Some(reason) = ack.reason {
                    say(
                        Level::Warn,
                        What::Nacked {
                            seq,
                            reason,
                            permanent: false,
                        },
                        ack.detail.clone(),
                    );
                }
            }
            Change::CommandSent { seq, command } => {
                let attempt = s.command_attempts.entry(*command).or_insert(0);
                *attempt += 1;
                let attempt = *attempt;
                s.command = Some((*command, *seq, true));
                say(
                    Level::Info,
                    What::CommandSent {
                        command: *command,
                        seq: *seq,
                        attempt,
                    },
                    format!(
                        "{} sent as command #{seq} (attempt {attempt})",
                        shoal_shore::shore::command_name(*command)
                    ),
                );
            }
            Change::CommandAnswer(ack) => {
                let seq = ack.request_seq;
                let Some((command, sent, true)) = s.command else {
                    return;
                };
                if sent != seq {
                    return;
                }
                s.command = Some((command, seq, false));
                s.command_attempts.remove(&command);
                let name = shoal_shore::shore::command_name(command);
                if ack.accepted {
                    if command == CommandKind::Abort {
                        s.aborted = true;
                    }
                    say(
                        Level::Info,
                        What::CommandAccepted { command, seq },
                        format!("{name} carried out (command #{seq})"),
                    );
                } else {
                    say(
                        Level::Warn,
                        What::CommandRefused { command, seq },
                        format!("{name} refused: {}", ack.detail),
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_msgs::{FailsafeCause, NodeId, PathAxes, PoseRate, Reference, Sequencer, encode};
    use shoal_shore::Recorder;

    fn pose(depth_m: f64, yaw_rad: f64) -> Pose {
        Pose {
            north_m: None,
            east_m: None,
            depth_m,
            roll_rad: 0.0,
            pitch_rad: 0.0,
            yaw_rad,
        }
    }

    fn state(mode: AgentMode, depth_m: f64, yaw_rad: f64) -> VehicleState {
        VehicleState {
            mode,
            pose: pose(depth_m, yaw_rad),
            pose_rate: PoseRate {
                north_m_s: None,
                east_m_s: None,
                depth_m_s: None,
                roll_rad_s: None,
                pitch_rad_s: None,
                yaw_rad_s: None,
            },
        }
    }

    /// A recording written by the shore's own recorder: one vehicle assigned a constant depth
    /// of 2 m and heading 0.1 rad from t = 5 s for 10 s, tracking, held by the operator, done.
    fn recording() -> Vec<u8> {
        let mut rec = Recorder::new(std::io::Cursor::new(Vec::new())).unwrap();
        let ns = |t: f64| (t * 1e9) as u64;
        let mut shore = Sequencer::new(NodeId::shore());
        let auv = NodeId::from(VehicleId::new("auv1").unwrap());
        let mut vehicle = Sequencer::new(auv);
        let key = |topic: &str| format!("shoal/lab/auv1/{topic}");
        rec.record_liveliness(&key("alive"), true, 0, ns(0.0))
            .unwrap();
        let axes = PathAxes {
            z: Some(Reference::Constant { value: 2.0 }),
            yaw: Some(Reference::Constant { value: 0.1 }),
            ..Default::default()
        };
        let path = PathAssignment {
            mission_id: shoal_msgs::MissionId::new("m").unwrap(),
            start_epoch_s: 5.0,
            duration_s: 10.0,
            axes,
        };
        let h = shore.next(1.0);
        let seq = h.seq;
        rec.record(&key("path"), &encode(&h, &path).unwrap(), 0, ns(1.0))
            .unwrap();
        let ack = |kind: Kind, seq: u64| Ack {
            request_kind: kind,
            request_seq: seq,
            mission_id: None,
            accepted: true,
            reason: None,
            detail: String::new(),
        };
        let a = ack(Kind::PathAssignment, seq);
        rec.record(
            &key("path"),
            &encode(&vehicle.next(1.1), &a).unwrap(),
            0,
            ns(1.1),
        )
        .unwrap();
        for (t, mode, depth) in [
            (4.0, AgentMode::Waiting, 0.0),
            (6.0, AgentMode::Tracking, 1.5),
            (8.0, AgentMode::Tracking, 1.9),
            (16.0, AgentMode::Done, 2.0),
        ] {
            let s = state(mode, depth, 0.0);
            rec.record(
                &key("state"),
                &encode(&vehicle.next(t), &s).unwrap(),
                0,
                ns(t),
            )
            .unwrap();
        }
        let h = shore.next(9.0);
        let cseq = h.seq;
        let c = Command {
            command: CommandKind::Hold,
        };
        rec.record(&key("cmd"), &encode(&h, &c).unwrap(), 0, ns(9.0))
            .unwrap();
        let f = FailsafeTransition {
            from: FailsafeMode::Nominal,
            to: FailsafeMode::Hold,
            cause: FailsafeCause::OperatorHold,
            alarm: false,
            active: vec![],
            detail: "operator hold".into(),
        };
        rec.record(
            &key("failsafe"),
            &encode(&vehicle.next(9.05), &f).unwrap(),
            0,
            ns(9.05),
        )
        .unwrap();
        let a = ack(Kind::Command, cseq);
        rec.record(
            &key("cmd"),
            &encode(&vehicle.next(9.1), &a).unwrap(),
            0,
            ns(9.1),
        )
        .unwrap();
        rec.record(&key("state"), b"{not json", 0, ns(9.5)).unwrap();
        let (_, cursor) = rec.finish().unwrap();
        cursor.into_inner()
    }

    #[test]
    fn a_recording_plays_back_as_the_shore_saw_it() {
        let messages = shoal_shore::record::read(&recording()).unwrap();
        let rec = Recording::from_messages(&messages).unwrap();
        assert_eq!(rec.mission, "m");
        assert_eq!(rec.fleet, "lab");
        assert_eq!(rec.span_s(), (0.0, 16.0));
        assert_eq!(rec.skipped, (1, Some("shoal/lab/auv1/state".into())));
        assert!(rec.paths.contains_key(&VehicleId::new("auv1").unwrap()));
        let mut player = rec.player();

        let v = rec.view_at(&mut player, 6.5);
        let r = &v.vehicles[0];
        assert_eq!(r.mode, Some(AgentMode::Tracking));
        assert_eq!(v.start_epoch_s, Some(5.0));
        // e_z = 2.0 − 1.5; e_yaw = 0.1 − 0.0; progress τ/d = 1.5/10.
        assert!((r.error_m.unwrap() - 0.5).abs() < 1e-12, "{r:?}");
        assert!((r.error_rad.unwrap() - 0.1).abs() < 1e-12, "{r:?}");
        assert!((r.progress.unwrap() - 0.15).abs() < 1e-12);
        assert!((r.age_s.unwrap() - 0.5).abs() < 1e-9);
        assert!(!v.finished);

        let v = rec.view_at(&mut player, 9.2);
        let r = &v.vehicles[0];
        assert_eq!(r.failsafe, FailsafeMode::Hold);
        assert_eq!(r.operator, Some(CommandKind::Hold));
        assert!(!r.operator_pending);

        // Backwards: the command is not sent yet.
        let v = rec.view_at(&mut player, 8.5);
        assert_eq!(v.vehicles[0].operator, None);
        assert_eq!(v.vehicles[0].failsafe, FailsafeMode::Nominal);

        let v = rec.view_at(&mut player, 20.0);
        assert!(v.finished && v.vehicles[0].done);
        assert_eq!(v.vehicles[0].progress, Some(1.0));

        let events: Vec<String> = rec
            .story
            .reports
            .iter()
            .map(|r| {
                serde_json::to_value(r).unwrap()["event"]
                    .as_str()
                    .unwrap()
                    .to_owned()
            })
            .collect();
        assert_eq!(
            events,
            [
                "discovered",
                "assigned",
                "acked",
                "command_sent",
                "failsafe_entered",
                "command_accepted",
                "vehicle_done"
            ]
        );
        let series = &rec.story.series[&VehicleId::new("auv1").unwrap()];
        assert_eq!(series.len(), 4);
        assert_eq!(series[1][2], Some(2.0)); // planned depth
        assert_eq!(series[2][3].map(|e| (e * 1e9).round() / 1e9), Some(0.1));
    }

    #[test]
    fn a_recording_without_vehicles_is_an_error() {
        let rec = Recorder::new(std::io::Cursor::new(Vec::new())).unwrap();
        let (_, cursor) = rec.finish().unwrap();
        let messages = shoal_shore::record::read(&cursor.into_inner()).unwrap();
        assert!(matches!(
            Recording::from_messages(&messages),
            Err(ReplayError::Empty)
        ));
    }
}

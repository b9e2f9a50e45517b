//! The operator's commands and the fleet at a glance: a child of [`crate::shore`], so it works
//! on the core's own state.
//!
//! **Commands.** `hold`, `surface`, `abort` and `resume`, for one vehicle or the whole fleet,
//! go to each vehicle as a `command` query on `shoal/<fleet>/<vehicle>/cmd`, retried every
//! `assignment.retry_interval_s` until answered, up to `assignment.max_attempts` (a newer
//! command to the same vehicle replaces an unanswered one). The vehicle's failsafe carries them
//! out or refuses them with its reason (an operator cannot make a vehicle less safe than its
//! faults require); both are reported.
//!
//! **Pause and resume.** A `hold` or `surface` pauses the vehicle's mission path where it is
//! (τ_p, the path time when the command was sent). A `resume` that the vehicle accepts sends
//! the rest of the path from τ_p, starting `start_lead_s` ahead — the vehicle goes on from where
//! it stopped, not from where the clock says; its path now runs `lag_s` later than planned.
//! A paused vehicle keeps the mission open. A resume of a vehicle the operator did not pause
//! (an automatic failsafe, e.g. a surfaced vehicle whose shore link came back) sends nothing
//! more: the agent kept its path and goes on with the rest of it.
//!
//! **Abort** stops the vehicle's thrusters (positive buoyancy brings it up) and ends its part
//! of the mission: outcome `aborted`.

use shoal_msgs::{Ack, AgentMode, Axis, Command, CommandKind, FailsafeMode, Key, Kind, NodeId};
use shoal_msgs::{Sequencer, VehicleId, VehicleTopic, encode};

use super::{Action, Assign, Level, Phase, Shore, Target, What};

/// A command sent and not yet answered.
#[derive(Debug, Clone)]
pub(super) struct PendingCommand {
    command: CommandKind,
    seq: u64,
    attempts: u32,
    last_sent_s: f64,
}

/// One vehicle, as the operator's fleet table shows it ([`Shore::fleet_table`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FleetRow {
    pub vehicle: VehicleId,
    pub in_mission: bool,
    /// `present`, `lost` or `gone` (token down).
    pub link: &'static str,
    pub mode: Option<AgentMode>,
    pub failsafe: FailsafeMode,
    /// Fraction of its path done, in [0, 1] (mission vehicles with a plan).
    pub progress: Option<f64>,
    /// The largest |e| over its tracked position axes (m) and angles (rad), from its last
    /// state while tracking.
    pub error_m: Option<f64>,
    pub error_rad: Option<f64>,
    /// Fleet time since its last state, s.
    pub age_s: Option<f64>,
    pub pose: Option<shoal_msgs::Pose>,
    /// Last commanded thrust per thruster, N (from telemetry).
    pub thrust_n: Vec<f64>,
    /// What the operator last asked of it, and whether it is still unanswered.
    pub operator: Option<CommandKind>,
    pub operator_pending: bool,
    /// Paused by the operator at this τ of its path, s.
    pub paused_tau_s: Option<f64>,
    pub done: bool,
    pub aborted: bool,
}

impl Shore {
    pub(super) fn operator(&mut self, target: Target, command: CommandKind, out: &mut Vec<Action>) {
        let vehicles: Vec<VehicleId> = match &target {
            Target::Fleet => {
                let mut v: Vec<VehicleId> = self.slots.keys().cloned().collect();
                if v.is_empty() {
                    // Not planned yet: every mission vehicle that is present.
                    v = self
                        .mission
                        .vehicles
                        .iter()
                        .map(|m| m.id.clone())
                        .filter(|id| self.registry.contains_key(id))
                        .collect();
                }
                v
            }
            Target::Vehicle(v) => vec![v.clone()],
        };
        self.report(
            out,
            Level::Info,
            None,
            What::OperatorCommand {
                command,
                target: target.clone(),
            },
            format!(
                "operator: {} {target} ({} vehicle(s))",
                name(command),
                vehicles.len()
            ),
        );
        for id in vehicles {
            if !self.registry.contains_key(&id) {
                self.report(
                    out,
                    Level::Warn,
                    Some(&id),
                    What::CommandRefused { command, seq: 0 },
                    format!("{}: no such vehicle has been seen", name(command)),
                );
                continue;
            }
            if let Some(slot) = self.slots.get(&id)
                && (slot.aborted || slot.done)
                && command != CommandKind::Abort
            {
                let why = if slot.aborted { "aborted" } else { "done" };
                self.report(
                    out,
                    Level::Warn,
                    Some(&id),
                    What::CommandRefused { command, seq: 0 },
                    format!("{}: its part of the mission is {why}", name(command)),
                );
                continue;
            }
            if matches!(command, CommandKind::Hold | CommandKind::Surface) {
                self.pause(&id);
            }
            self.commands.insert(
                id.clone(),
                PendingCommand {
                    command,
                    seq: 0,
                    attempts: 0,
                    last_sent_s: self.now_s,
                },
            );
            self.send_command(&id, out);
        }
    }

    /// The shore's own command to one vehicle (not an operator's): sent and retried as one.
    pub(super) fn order(&mut self, id: &VehicleId, command: CommandKind, out: &mut Vec<Action>) {
        if matches!(command, CommandKind::Hold | CommandKind::Surface) {
            self.pause(id);
        }
        self.commands.insert(
            id.clone(),
            PendingCommand {
                command,
                seq: 0,
                attempts: 0,
                last_sent_s: self.now_s,
            },
        );
        self.send_command(id, out);
    }

    /// Notes where the path stands (τ_p), once: a second hold keeps the first pause.
    fn pause(&mut self, id: &VehicleId) {
        let Phase::Running { epoch_s } = self.phase else {
            return;
        };
        let now = self.now_s;
        let Some(slot) = self.slots.get_mut(id) else {
            return;
        };
        if slot.paused_tau_s.is_some() || slot.done {
            return;
        }
        let duration_s = self.mission.vehicles[slot.index].duration_s;
        slot.paused_tau_s = Some((now - slot.planned_start_s(epoch_s)).clamp(0.0, duration_s));
        self.dirty = true;
    }

    fn send_command(&mut self, id: &VehicleId, out: &mut Vec<Action>) {
        let now = self.now_s;
        let Some(pending) = self.commands.get(id) else {
            return;
        };
        let command = pending.command;
        let header = self
            .cmd_seq
            .entry(id.clone())
            .or_insert_with(|| Sequencer::new(NodeId::shore()))
            .next(now);
        let seq = header.seq;
        let Ok(payload) = encode(&header, &Command { command }) else {
            return; // a two-field enum always encodes
        };
        let pending = self.commands.get_mut(id).expect("present");
        pending.seq = seq;
        pending.attempts += 1;
        pending.last_sent_s = now;
        let attempt = pending.attempts;
        out.push(Action::Command {
            vehicle: id.clone(),
            key: Key::vehicle(&self.mission.fleet, id, VehicleTopic::Cmd).to_string(),
            seq,
            payload,
        });
        self.report(
            out,
            Level::Info,
            Some(id),
            What::CommandSent {
                command,
                seq,
                attempt,
            },
            format!(
                "{} sent as command #{seq} (attempt {attempt})",
                name(command)
            ),
        );
    }

    /// Commands unanswered for `retry_interval_s` are sent again, up to `max_attempts`.
    pub(super) fn command_retries(&mut self, out: &mut Vec<Action>) {
        let now = self.now_s;
        let a = self.mission.assignment.clone();
        let due: Vec<VehicleId> = self
            .commands
            .iter()
            .filter(|(_, p)| now - p.last_sent_s >= a.retry_interval_s)
            .map(|(id, _)| id.clone())
            .collect();
        for id in due {
            let p = &self.commands[&id];
            if p.attempts >= a.max_attempts {
                let (command, attempts) = (p.command, p.attempts);
                self.commands.remove(&id);
                self.report(
                    out,
                    Level::Alarm,
                    Some(&id),
                    What::CommandUnacknowledged { command, attempts },
                    format!("{}: no answer after {attempts} attempts", name(command)),
                );
            } else {
                self.send_command(&id, out);
            }
        }
    }

    pub(super) fn command_reply(
        &mut self,
        vehicle: VehicleId,
        seq: u64,
        reply: Result<Vec<u8>, String>,
        out: &mut Vec<Action>,
    ) {
        let key = Key::vehicle(&self.mission.fleet, &vehicle, VehicleTopic::Cmd).to_string();
        let Ok(payload) = reply else {
            return; // no answer: the retry timer sends again
        };
        let ack: Ack = match self.inbox.receive::<Ack>(&key, &payload, self.now_s) {
            Ok(env) => env.body,
            Err(e) => {
                return self.bad(
                    out,
                    Some(&vehicle),
                    &key,
                    format!("reply to command #{seq}: {e}"),
                );
            }
        };
        if ack.request_kind != Kind::Command || ack.request_seq != seq {
            return self.bad(
                out,
                Some(&vehicle),
                &key,
                format!(
                    "reply to command #{seq} answers a `{}` #{}",
                    ack.request_kind, ack.request_seq
                ),
            );
        }
        let Some(pending) = self.commands.get(&vehicle) else {
            return; // answered already, or replaced and given up
        };
        if pending.seq != seq {
            return; // an earlier attempt's, or a replaced command's, late answer
        }
        let command = pending.command;
        self.commands.remove(&vehicle);
        if !ack.accepted {
            let reason = ack
                .reason
                .map_or("refused".to_owned(), |r| format!("{r:?}"));
            return self.report(
                out,
                Level::Warn,
                Some(&vehicle),
                What::CommandRefused { command, seq },
                format!("{} refused: {reason}: {}", name(command), ack.detail),
            );
        }
        self.report(
            out,
            Level::Info,
            Some(&vehicle),
            What::CommandAccepted { command, seq },
            format!("{} carried out (command #{seq})", name(command)),
        );
        match command {
            CommandKind::Abort => {
                if let Some(slot) = self.slots.get_mut(&vehicle) {
                    slot.aborted = true;
                    self.dirty = true;
                }
            }
            CommandKind::Resume => self.resume_path(&vehicle, out),
            CommandKind::Hold | CommandKind::Surface => {}
        }
    }

    /// After an accepted resume: a vehicle the operator paused gets the rest of its path from
    /// where it paused, `start_lead_s` ahead.
    fn resume_path(&mut self, id: &VehicleId, out: &mut Vec<Action>) {
        let Phase::Running { epoch_s } = self.phase else {
            return;
        };
        let now = self.now_s;
        let lead = self.mission.start_lead_s;
        let Some(slot) = self.slots.get_mut(id) else {
            return;
        };
        let Some(tau_s) = slot.paused_tau_s.take() else {
            return;
        };
        // τ(t) = t − (epoch + shift + lag): τ(now + lead) = τ_p.
        slot.lag_s = (now + lead - tau_s - epoch_s - slot.shift_s).max(slot.lag_s);
        let lag_s = slot.lag_s;
        slot.assign = Assign::Pending;
        slot.attempts = 0;
        slot.sent.clear();
        slot.resend = None;
        slot.confirm = false;
        slot.force_retime = false;
        self.dirty = true;
        self.report(
            out,
            Level::Info,
            Some(id),
            What::PathResumed { tau_s, lag_s },
            format!(
                "the rest of its path from τ = {tau_s:.2} s, starting t = {:.2} s ({lag_s:.2} s later than planned)",
                now + lead
            ),
        );
        self.send(id, out);
    }

    /// Every vehicle seen, mission vehicles first in mission order.
    pub fn fleet_table(&self) -> Vec<FleetRow> {
        let now = self.now_s;
        let epoch = self.start_epoch_s();
        let mut ids: Vec<&VehicleId> = self.mission.vehicles.iter().map(|v| &v.id).collect();
        ids.extend(
            self.registry
                .keys()
                .filter(|id| self.mission.vehicle(id).is_none()),
        );
        ids.into_iter()
            .filter_map(|id| {
                let e = self.registry.get(id)?;
                let slot = self.slots.get(id);
                let progress = match (slot, epoch) {
                    (Some(s), Some(epoch_s)) => {
                        let d = self.mission.vehicles[s.index].duration_s;
                        let tau = s
                            .paused_tau_s
                            .unwrap_or(now - s.planned_start_s(epoch_s))
                            .clamp(0.0, d);
                        Some(if s.done { 1.0 } else { tau / d })
                    }
                    _ => None,
                };
                let largest = |angles: bool| {
                    Axis::ALL
                        .into_iter()
                        .filter(|a| a.is_angle() == angles)
                        .filter_map(|a| e.error.get(a))
                        .map(f64::abs)
                        .reduce(f64::max)
                };
                let tracking = e.mode == Some(AgentMode::Tracking);
                let pending = self.commands.get(id);
                Some(FleetRow {
                    vehicle: id.clone(),
                    in_mission: slot.is_some() || self.mission.vehicle(id).is_some(),
                    link: match (e.alive, e.lost) {
                        (true, false) => "present",
                        (true, true) => "lost",
                        (false, _) => "gone",
                    },
                    mode: e.mode,
                    failsafe: e.failsafe,
                    progress,
                    error_m: largest(false).filter(|_| tracking),
                    error_rad: largest(true).filter(|_| tracking),
                    age_s: e.last_state_rx_s.map(|t| (now - t).max(0.0)),
                    pose: e.pose,
                    thrust_n: e
                        .telemetry
                        .as_ref()
                        .map(|t| t.thrust_n.clone())
                        .unwrap_or_default(),
                    operator: pending.map(|p| p.command).or(slot.and_then(|s| {
                        if s.aborted {
                            Some(CommandKind::Abort)
                        } else if s.paused_tau_s.is_some() {
                            Some(CommandKind::Hold)
                        } else {
                            None
                        }
                    })),
                    operator_pending: pending.is_some(),
                    paused_tau_s: slot.and_then(|s| s.paused_tau_s),
                    done: slot.is_some_and(|s| s.done),
                    aborted: slot.is_some_and(|s| s.aborted),
                })
            })
            .collect()
    }
}

/// The command's wire name (`hold`, …).
pub fn name(c: CommandKind) -> &'static str {
    match c {
        CommandKind::Hold => "hold",
        CommandKind::Surface => "surface",
        CommandKind::Abort => "abort",
        CommandKind::Resume => "resume",
    }
}

/// The fleet table as text, one line per vehicle: who is where and why anyone stopped.
pub fn format_table(t_s: f64, rows: &[FleetRow]) -> String {
    use std::fmt::Write;
    let w = rows
        .iter()
        .map(|r| r.vehicle.as_str().len())
        .max()
        .unwrap_or(7)
        .max(7);
    let mut s = format!(
        "fleet at t = {t_s:.1} s\n{:<w$}  {:<7}  {:<8}  {:<10}  {:>5}  {:>8}  {:>8}  {:>6}  operator\n",
        "vehicle", "link", "mode", "failsafe", "done", "|e| m", "|e| °", "age s"
    );
    for r in rows {
        let opt = |x: Option<f64>, f: &dyn Fn(f64) -> String| x.map_or("-".to_owned(), f);
        let mode = r
            .mode
            .map_or("-".to_owned(), |m| format!("{m:?}").to_lowercase());
        let operator = match (r.operator, r.operator_pending) {
            (Some(c), true) => format!("{} (sent)", name(c)),
            (Some(CommandKind::Hold), false) if r.paused_tau_s.is_some() => "paused".to_owned(),
            (Some(c), false) => name(c).to_owned(),
            (None, _) => String::new(),
        };
        let _ = writeln!(
            s,
            "{:<w$}  {:<7}  {:<8}  {:<10}  {:>5}  {:>8}  {:>8}  {:>6}  {operator}",
            r.vehicle.as_str(),
            r.link,
            mode,
            format!("{:?}", r.failsafe).to_lowercase(),
            opt(r.progress, &|p| format!("{:.0}%", 100.0 * p)),
            opt(r.error_m, &|e| format!("{e:.3}")),
            opt(r.error_rad, &|e| format!("{:.2}", e.to_degrees())),
            opt(r.age_s, &|a| format!("{a:.1}")),
        );
    }
    s
}

//! The agent's logic, sans-I/O: one value that takes sensor samples, control ticks, path
//! assignments, operator commands and shore-link events, and returns what to send.
//!
//! It wires the pieces of this crate together: the [`ControlStack`] computes thrust toward
//! targets; the [`Failsafe`] machine decides who sets the targets (the mission, a hold, an
//! ascent, or nobody: thrusters at zero); an [`Assignment`] (an accepted path) is accepted or refused by the rules of
//! [`crate::mission`] and gives the path's targets from its start epoch on. The shell
//! ([`crate::node`]) calls the same methods whether the loop is clocked by the tank's samples
//! (lockstep) or by its own timer (real time): only the caller of [`Agent::control`] differs.
//!
//! Time is always passed in (`now_s`, `t_s`): the fleet clock, which is sim time in lockstep
//! and the wall clock (Unix time) in real time.

use nalgebra::Vector6;
use shoal_control::reference::axis;
use shoal_control::{RefSample, Targets, TrackingMode};
use shoal_msgs::{
    Ack, Actuation, AgentMode, Command, Envelope, Error as MsgError, FailsafeMode,
    FailsafeTransition, Kind, MissionProgress, NackReason, PathAssignment, Pose, PoseRate,
    SensorSample, Telemetry, ThrustCommand, VehicleState, Wrench,
};

use crate::actuator::{ActuatorMonitor, Input, VehicleModel};
use crate::control::{ControlStack, Output};
use crate::error::Error;
use crate::failsafe::{Action, Directive, Event, Failsafe, FailsafeConfig, Observation};
use crate::mission::{Assignment, MissionConfig, Rejection, ack, nack_for};

/// One control step's results.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// For the thrusters (or the tank).
    pub command: ThrustCommand,
    /// What the law asked for and saw (the tank's control report).
    pub output: Output,
    /// Failsafe transitions of this step, to publish on `failsafe`.
    pub transitions: Vec<FailsafeTransition>,
}

/// When and where the current directive began (the ascent ramp starts from there).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Since {
    t_s: f64,
    pose: Option<Vector6<f64>>,
}

/// See the module docs.
#[derive(Debug, Clone)]
pub struct Agent {
    stack: ControlStack,
    failsafe: Failsafe,
    mission_config: MissionConfig,
    mission: Option<Assignment>,
    directive: Directive,
    since: Since,
    /// The pose held while no path is assigned (captured at the first measurement).
    idle_hold: Option<Vector6<f64>>,
    now_s: f64,
    last_tick: Option<u64>,
    missed_deadlines: u64,
    last_sample_s: Option<f64>,
    last: Option<Output>,
    actuator: ActuatorMonitor,
    /// The tracked axes saturated in the last step.
    saturated_axes: Vec<shoal_msgs::Axis>,
    /// At the surface, hold the pose it surfaced at instead of stopping the thrusters
    /// ([`Agent::hold_at_surface`]).
    hold_at_surface: bool,
}

impl Agent {
    /// An agent at `now_s` with nothing assigned.
    pub fn new(
        stack: ControlStack,
        failsafe: FailsafeConfig,
        mission: MissionConfig,
        now_s: f64,
    ) -> Result<Self, Error> {
        mission.validate()?;
        Ok(Self {
            stack,
            failsafe: Failsafe::new(failsafe, now_s)?,
            mission_config: mission,
            mission: None,
            directive: Directive::Path,
            since: Since {
                t_s: now_s,
                pose: None,
            },
            idle_hold: None,
            now_s,
            last_tick: None,
            missed_deadlines: 0,
            last_sample_s: None,
            last: None,
            actuator: ActuatorMonitor::default(),
            saturated_axes: Vec::new(),
            hold_at_surface: false,
        })
    }

    /// Once `surfaced`, hold `surface_depth_m` (and the heading, and x-y where controlled, it
    /// surfaced with) instead of stopping the thrusters: for a vehicle heavier than water, which sinks back
    /// with its thrusters stopped ([`crate::setup::AgentSetup::agent`] sets it from the model:
    /// the BlueROV2 Heavy's is 0.98 N heavy and sank back from the surface at 2.6 cm/s in the
    /// tank). `stopped` always stops them.
    pub fn hold_at_surface(mut self, hold: bool) -> Self {
        self.hold_at_surface = hold;
        self
    }

    /// The vehicle's model for the actuator monitor's model rule ([`crate::actuator`];
    /// [`crate::setup::AgentSetup::agent`] gives it for a vehicle with thrusters). Without one,
    /// the saturation rule runs alone.
    pub fn with_vehicle_model(mut self, model: Option<VehicleModel>) -> Self {
        self.actuator = ActuatorMonitor::new(model);
        self
    }

    fn advance(&mut self, now_s: f64) {
        if now_s.is_finite() && now_s > self.now_s {
            self.now_s = now_s;
        }
    }

    /// The agent's clock (the latest time it was given).
    pub fn now_s(&self) -> f64 {
        self.now_s
    }

    pub fn stack(&self) -> &ControlStack {
        &self.stack
    }

    pub fn failsafe(&self) -> &Failsafe {
        &self.failsafe
    }

    pub fn mission(&self) -> Option<&Assignment> {
        self.mission.as_ref()
    }

    pub fn missed_deadlines(&self) -> u64 {
        self.missed_deadlines
    }

    /// Carries out the failsafe's actions; returns its transitions (and refusals).
    fn apply(&mut self, actions: Vec<Action>) -> (Vec<FailsafeTransition>, Option<String>) {
        let mut transitions = Vec::new();
        let mut refused = None;
        for a in actions {
            match a {
                Action::Control(d) => {
                    if d != self.directive {
                        self.since = Since {
                            t_s: self.now_s,
                            pose: self.stack.pose(),
                        };
                    }
                    self.directive = d;
                }
                Action::Publish(t) => transitions.push(t),
                Action::Refused { detail, .. } => refused = Some(detail),
            }
        }
        (transitions, refused)
    }

    /// A sensor sample arrived at `now_s`.
    pub fn on_sample(&mut self, sample: &SensorSample, now_s: f64) -> Vec<FailsafeTransition> {
        self.advance(now_s);
        self.stack.observe(sample);
        self.last_sample_s = Some(self.now_s);
        let obs = Observation {
            depth_m: sample.depth_m.or(sample.position_ned_m.map(|p| p[2])),
            yaw_rad: sample.yaw_rad,
            north_m: sample.position_ned_m.map(|p| p[0]),
            east_m: sample.position_ned_m.map(|p| p[1]),
        };
        let actions = self.failsafe.handle(Event::Sensors(obs), self.now_s);
        self.apply(actions).0
    }

    /// A shore heartbeat arrived.
    pub fn on_heartbeat(&mut self, now_s: f64) -> Vec<FailsafeTransition> {
        self.advance(now_s);
        let actions = self.failsafe.handle(Event::ShoreHeartbeat, self.now_s);
        self.apply(actions).0
    }

    /// A shore heartbeat stamped `sent_s` in fleet time arrived at `now_s`: it counts from the
    /// later of the two (lockstep, where the shore's and the samples' clock is the tank's).
    pub fn on_heartbeat_sent(&mut self, sent_s: f64, now_s: f64) -> Vec<FailsafeTransition> {
        self.advance(now_s);
        let actions = self
            .failsafe
            .handle(Event::ShoreHeartbeatSent { sent_s }, self.now_s);
        self.apply(actions).0
    }

    /// The shore's liveliness token appeared or vanished.
    pub fn on_shore_alive(&mut self, alive: bool, now_s: f64) -> Vec<FailsafeTransition> {
        self.advance(now_s);
        let actions = self.failsafe.handle(Event::ShoreAlive(alive), self.now_s);
        self.apply(actions).0
    }

    /// Time passed without anything else happening (the failsafe's timers).
    pub fn on_timer(&mut self, now_s: f64) -> Vec<FailsafeTransition> {
        self.advance(now_s);
        let actions = self.failsafe.handle(Event::Tick, self.now_s);
        self.apply(actions).0
    }

    /// A path assignment (as the shell's [`shoal_msgs::Inbox`] decoded and checked it) at
    /// `now_s`: the ack to reply. An accepted path replaces the current one and is tracked
    /// from its start epoch.
    pub fn on_path(
        &mut self,
        request: Result<Envelope<PathAssignment>, MsgError>,
        now_s: f64,
    ) -> Ack {
        self.advance(now_s);
        let env = match request {
            Ok(env) => env,
            Err(e) => return ack(Kind::PathAssignment, 0, None, Err(&nack_for(&e))),
        };
        let (seq, id) = (env.header.seq, env.body.mission_id.clone());
        if self.failsafe.mode() != FailsafeMode::Nominal {
            let r = Rejection {
                reason: NackReason::Failsafe,
                detail: format!(
                    "in failsafe {:?} (active faults {:?}): send resume first",
                    self.failsafe.mode(),
                    self.failsafe.active()
                ),
            };
            return ack(Kind::PathAssignment, seq, Some(id), Err(&r));
        }
        match Assignment::accept(env.body, &self.mission_config, self.now_s) {
            Ok(m) => {
                self.mission = Some(m);
                ack(Kind::PathAssignment, seq, Some(id), Ok(()))
            }
            Err(r) => ack(Kind::PathAssignment, seq, Some(id), Err(&r)),
        }
    }

    /// An operator command at `now_s`: the ack to reply and the transitions to publish.
    pub fn on_command(
        &mut self,
        request: Result<Envelope<Command>, MsgError>,
        now_s: f64,
    ) -> (Ack, Vec<FailsafeTransition>) {
        self.advance(now_s);
        let env = match request {
            Ok(env) => env,
            Err(e) => return (ack(Kind::Command, 0, None, Err(&nack_for(&e))), Vec::new()),
        };
        let actions = self
            .failsafe
            .handle(Event::Operator(env.body.command), self.now_s);
        let (transitions, refused) = self.apply(actions);
        if env.body.command == shoal_msgs::CommandKind::Resume && refused.is_none() {
            self.actuator.clear();
        }
        let verdict = refused.map(|detail| Rejection {
            reason: NackReason::Failsafe,
            detail,
        });
        (
            ack(
                Kind::Command,
                env.header.seq,
                None,
                verdict.as_ref().map_or(Ok(()), Err),
            ),
            transitions,
        )
    }

    /// One control cycle: tick `tick` at time `t_s` (the sample's time in lockstep). A gap in
    /// the tick numbers is that many missed control deadlines.
    pub fn control(&mut self, tick: u64, t_s: f64) -> Step {
        self.advance(t_s);
        let mut transitions = Vec::new();
        let window = u64::from(self.failsafe.config().deadline_window);
        if let Some(last) = self.last_tick {
            let gap = tick.saturating_sub(last).saturating_sub(1);
            self.missed_deadlines += gap;
            for _ in 0..gap.min(window) {
                let a = self
                    .failsafe
                    .handle(Event::ControlDeadline { met: false }, t_s);
                transitions.extend(self.apply(a).0);
            }
        }
        self.last_tick = Some(tick);
        let a = self
            .failsafe
            .handle(Event::ControlDeadline { met: true }, t_s);
        transitions.extend(self.apply(a).0);

        let targets = self.targets(t_s);
        let output = match &targets {
            Some(targets) => self.stack.step(t_s, targets),
            None => self.stack.zero(),
        };
        transitions.extend(self.check_actuators(t_s, targets.as_ref(), &output));
        // A controller fault (latched in the stack, which then commands zero) or a non-finite
        // number stops the vehicle with an alarm; the failsafe's `resume` cannot restart a
        // faulted law (as in the direct runner: it gives up for good).
        let newly_faulted = output.fault.is_some() && self.failsafe.mode() != FailsafeMode::Stopped;
        let finite = output.is_finite() && !newly_faulted;
        let a = self
            .failsafe
            .handle(Event::ControllerOutput { finite }, t_s);
        transitions.extend(self.apply(a).0);
        let output = if output.is_finite() {
            output
        } else {
            self.stack.zero()
        };
        let actuation = if self.stack.is_ideal_wrench() {
            let w = output.achieved_body;
            Actuation::Wrench(Wrench {
                force_body_n: [w[0], w[1], w[2]],
                torque_body_n_m: [w[3], w[4], w[5]],
            })
        } else {
            Actuation::ThrustN(output.thrust_n.clone())
        };
        self.last = Some(output.clone());
        Step {
            command: ThrustCommand {
                tick,
                t_s,
                actuation,
            },
            output,
            transitions,
        }
    }

    /// The actuator monitor's step, every control step (the model rule integrates over all of
    /// them, thrust at zero included): the axes the directive tracks (the path's, or depth and
    /// heading in a hold; none without targets), their errors against the law's pose estimate,
    /// the thrust commanded and the measured pose and body velocity. A body wrench component
    /// is taken for the earth axis of the same index (the paper's vehicles stay level: roll
    /// and pitch near zero).
    fn check_actuators(
        &mut self,
        t_s: f64,
        targets: Option<&Targets>,
        output: &Output,
    ) -> Vec<FailsafeTransition> {
        let mut tracked = [false; 6];
        match (self.directive, &self.mission) {
            _ if targets.is_none() => {}
            (Directive::Path, Some(m)) if m.mode(t_s) == AgentMode::Tracking => {
                for a in m.axes() {
                    tracked[a.index()] = true;
                }
            }
            (Directive::Hold { .. }, _) => {
                tracked[axis::Z] = true;
                tracked[axis::YAW] = true;
            }
            _ => {}
        }
        let measurement = self.stack.measurement();
        if measurement.is_none() {
            tracked = [false; 6];
        }
        let error: [f64; 6] = std::array::from_fn(|i| {
            let Some(targets) = targets else { return 0.0 };
            let (xd, x) = (targets.axes[i].value, output.estimate[i]);
            if shoal_msgs::Axis::ALL[i].is_angle() {
                shoal_control::reference::angle_error(xd, x)
            } else {
                xd - x
            }
        });
        self.saturated_axes = shoal_msgs::Axis::ALL
            .into_iter()
            .filter(|a| tracked[a.index()] && output.saturated[a.index()])
            .collect();
        let config = self.failsafe.config().clone();
        let input = Input {
            t_s,
            tracked,
            saturated: output.saturated,
            error,
            thrust_n: &output.thrust_n,
            pose: self.stack.pose(),
            velocity_body: measurement.and_then(|m| m.nu),
        };
        let Some(fault) = self.actuator.step(&input, &config) else {
            return Vec::new();
        };
        let a = self.failsafe.handle(Event::ActuatorFault(fault.axis), t_s);
        self.apply(a).0
    }

    /// The targets of the current directive at `t_s`; `None`: thrusters at zero.
    fn targets(&mut self, t_s: f64) -> Option<Targets> {
        let pose = self.stack.pose();
        let hold = |p: Vector6<f64>| Targets {
            axes: std::array::from_fn(|i| RefSample::hold(p[i])),
        };
        match self.directive {
            Directive::ThrustersZero
                if self.hold_at_surface && self.failsafe.mode() == FailsafeMode::Surfaced =>
            {
                // At the depth that counts as surfaced (the pose it surfaced with may be an
                // estimate that lags the ascent), its heading and x-y.
                let surface = self.failsafe.config().surface_depth_m;
                self.since.pose.or(pose).map(|mut p| {
                    p[axis::Z] = surface;
                    hold(level(p))
                })
            }
            Directive::ThrustersZero => None,
            Directive::Path => match &self.mission {
                Some(m) => Some(m.targets(t_s)),
                None => {
                    if self.idle_hold.is_none() {
                        self.idle_hold = pose.map(level);
                    }
                    // Before the first measurement the stack commands zero by itself.
                    Some(self.idle_hold.map_or_else(Targets::default, hold))
                }
            },
            Directive::Hold { depth_m, yaw_rad } => {
                let mut p = level(self.since.pose.or(pose).unwrap_or_else(Vector6::zeros));
                p[axis::Z] = depth_m;
                p[axis::YAW] = yaw_rad;
                Some(hold(p))
            }
            Directive::Surface {
                ascent_rate_m_s,
                yaw_rad,
            } => {
                let start = self.since.pose.or(pose).unwrap_or_else(Vector6::zeros);
                let mut p = level(start);
                if let Some(y) = yaw_rad {
                    p[axis::YAW] = y;
                }
                let mut t = hold(p);
                let z = start[axis::Z] - ascent_rate_m_s * (t_s - self.since.t_s).max(0.0);
                t.axes[axis::Z] = if z > 0.0 {
                    RefSample {
                        value: z,
                        rate: -ascent_rate_m_s,
                        accel: 0.0,
                    }
                } else {
                    RefSample::hold(0.0)
                };
                Some(t)
            }
        }
    }

    /// What the agent is doing now.
    pub fn mode(&self) -> AgentMode {
        if self.failsafe.mode() != FailsafeMode::Nominal {
            return AgentMode::Failsafe;
        }
        match &self.mission {
            Some(m) => m.mode(self.now_s),
            None => AgentMode::Idle,
        }
    }

    /// The state report (`None` until depth and heading were read).
    pub fn state(&self) -> Option<VehicleState> {
        let m = self.stack.measurement()?;
        let six = self.stack.mode() == TrackingMode::SixDof;
        let rate = self.last.as_ref().map(|o| o.rate);
        let r = |i: usize| if six { rate.map(|r| r[i]) } else { None };
        Some(VehicleState {
            mode: self.mode(),
            pose: Pose {
                north_m: m.eta.map(|e| e[0]),
                east_m: m.eta.map(|e| e[1]),
                depth_m: m.depth_m,
                roll_rad: m.roll_rad,
                pitch_rad: m.pitch_rad,
                yaw_rad: m.yaw_rad,
            },
            pose_rate: PoseRate {
                north_m_s: r(0),
                east_m_s: r(1),
                depth_m_s: m.depth_rate_m_s,
                roll_rad_s: r(3),
                pitch_rad_s: r(4),
                yaw_rad_s: m.yaw_rate_rad_s,
            },
        })
    }

    /// The telemetry report, with the mission's progress.
    pub fn telemetry(&self) -> Telemetry {
        let progress: Option<MissionProgress> = match (&self.mission, self.state()) {
            (Some(m), Some(s)) => Some(m.progress(self.now_s, &s.pose)),
            _ => None,
        };
        Telemetry {
            mode: self.mode(),
            failsafe: self.failsafe.mode(),
            mission: progress,
            thrust_n: self
                .last
                .as_ref()
                .map(|o| o.thrust_n.clone())
                .unwrap_or_default(),
            missed_deadlines: self.missed_deadlines,
            sensor_age_s: self.last_sample_s.map(|t| (self.now_s - t).max(0.0)),
            saturated_axes: self.saturated_axes.clone(),
            actuator_fault: self.actuator.fault().cloned(),
        }
    }
}

/// A pose with roll and pitch levelled (what a hold keeps).
fn level(mut p: Vector6<f64>) -> Vector6<f64> {
    p[axis::ROLL] = 0.0;
    p[axis::PITCH] = 0.0;
    p
}

//! The failsafe state machine, sans-I/O: [`Failsafe::handle`] takes an event and the time and
//! returns what to do. No clock, no thread, no Zenoh — the agent's shell feeds it heartbeats,
//! liveliness changes, sensor samples, control-loop outcomes and operator commands, and
//! carries out the actions.
//!
//! ```text
//!             fault with response hold           hold_before_surface_s
//!   Nominal ───────────────────────────► Hold ─────────────────────────► Surfacing ──► Surfaced
//!      ▲  ◄─── link restored (auto) ─────┘ │       fault: surface             │ depth ≤ surface_depth_m
//!      │                                   └──────────────────────────────────┤
//!      │                      fault: stop, non-finite output, operator abort  ▼
//!      └──────────────────── operator resume (no fault active) ──────────── Stopped (alarm)
//! ```
//!
//! Rules:
//! - States are ordered by severity: Nominal < Hold < Surfacing = Surfaced < Stopped. A fault
//!   moves the machine to its configured response only if that is more severe than where it
//!   is; nothing but an operator `resume` (or, for a link-loss hold, the link coming back)
//!   makes it less severe.
//! - A non-finite controller output always commands thrusters to zero and enters Stopped with
//!   an alarm, whatever the state; it stays latched until `resume`.
//! - An automatic hold surfaces after `hold_before_surface_s`; an operator hold lasts until
//!   `resume` (or until a fault escalates it).
//! - Operator commands cannot make the vehicle less safe than its active faults require:
//!   such a command is refused with the faults named.
//! - Every change of state is one [`FailsafeTransition`] (the exit from one state and the entry
//!   into the next), returned as [`Action::Publish`] for the `failsafe` key.
//!
//! Defaults follow ArduSub's and DUNE's practice: ArduSub's ground-station failsafe
//! (`FS_GCS_ENABLE`, `FS_GCS_TIMEOUT` = 5 s, action "depth hold" or "surface") and DUNE's
//! "hold, then surface" on a lost link.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};
use shoal_msgs::{CommandKind, FailsafeCause, FailsafeMode, FailsafeTransition, SensorSample};

use crate::error::{Error, check_positive};

/// What a fault makes the vehicle do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Response {
    /// Hold depth and heading, then surface after `hold_before_surface_s`.
    Hold,
    /// Ascend at `ascent_rate_m_s`.
    Surface,
    /// Thrusters to zero, alarm (the vehicle's positive buoyancy brings it up).
    Stop,
}

/// What an actuator fault ([`crate::actuator`]) makes the vehicle do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorResponse {
    /// Flag it (telemetry, the shore's alert) and go on with the path, degraded.
    CarryOn,
    Hold,
    Surface,
    Stop,
}

impl ActuatorResponse {
    fn response(self) -> Option<Response> {
        match self {
            ActuatorResponse::CarryOn => None,
            ActuatorResponse::Hold => Some(Response::Hold),
            ActuatorResponse::Surface => Some(Response::Surface),
            ActuatorResponse::Stop => Some(Response::Stop),
        }
    }
}

/// An earth-frame box the vehicle must stay in (NED, m). Axes without a position fix (no x-y
/// on LIRMIA III) are not checked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geofence {
    /// [min, max] north.
    pub north_m: [f64; 2],
    /// [min, max] east.
    pub east_m: [f64; 2],
    /// [min, max] depth (down positive).
    pub depth_m: [f64; 2],
}

impl Geofence {
    /// Is the known part of a position inside? Unknown coordinates count as inside.
    pub fn contains(
        &self,
        north_m: Option<f64>,
        east_m: Option<f64>,
        depth_m: Option<f64>,
    ) -> bool {
        let inside =
            |range: [f64; 2], v: Option<f64>| v.is_none_or(|v| range[0] <= v && v <= range[1]);
        inside(self.north_m, north_m)
            && inside(self.east_m, east_m)
            && inside(self.depth_m, depth_m)
    }
}

/// Failsafe settings (a `[failsafe]` table of the agent's configuration). Every field has a
/// default; unknown fields are refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FailsafeConfig {
    /// Shore heartbeat silence after which the link counts as lost, s (ArduSub
    /// `FS_GCS_TIMEOUT`: 5 s). The liveliness token's loss counts at once.
    pub link_timeout_s: f64,
    pub on_link_loss: Response,
    /// Leave a link-loss hold by itself when the link comes back.
    pub resume_on_link_restored: bool,
    /// How long an automatic hold lasts before surfacing, s.
    pub hold_before_surface_s: f64,
    /// Depth or heading silence (dropouts included) after which sensors count as lost, s.
    pub sensor_timeout_s: f64,
    pub on_sensor_timeout: Response,
    /// Control cycles in the sliding window for missed deadlines.
    pub deadline_window: u32,
    /// Misses tolerated within the window; one more is a fault.
    pub deadline_miss_budget: u32,
    pub on_deadline_misses: Response,
    /// Deepest allowed depth, m.
    pub max_depth_m: f64,
    /// The depth fault clears once the vehicle is this far above `max_depth_m`, m.
    pub depth_hysteresis_m: f64,
    pub on_depth_limit: Response,
    /// The tank or operating-area box, if any.
    pub geofence: Option<Geofence>,
    pub on_geofence: Response,
    /// Ascent rate while surfacing, m/s.
    pub ascent_rate_m_s: f64,
    /// Depth at which surfacing is complete, m.
    pub surface_depth_m: f64,
    /// Actuator faults ([`crate::actuator`]): the window over which an axis must stay
    /// saturated while its error grows, s.
    pub actuator_window_s: f64,
    /// Fraction of the window's control steps the axis must be saturated in, (0, 1].
    pub actuator_saturated_fraction: f64,
    /// Smallest growth of |e| over the window that counts, m (x, y, z) and rad (roll, pitch,
    /// yaw).
    pub actuator_min_error_m: f64,
    pub actuator_min_error_rad: f64,
    /// The model rule ([`crate::actuator`]): the smallest thrust a thruster must have lost,
    /// over the window, for its loss to count, N.
    pub actuator_min_lost_thrust_n: f64,
    /// The model rule: the smallest share of its mean command a thruster must have lost, (0, 1].
    pub actuator_min_loss_fraction: f64,
    /// The model rule: the smallest share of the unexplained wrench (weighted norm²) one
    /// thruster's loss must explain, (0, 1].
    pub actuator_min_fit: f64,
    pub on_actuator_fault: ActuatorResponse,
}

impl Default for FailsafeConfig {
    fn default() -> Self {
        Self {
            link_timeout_s: 5.0,
            on_link_loss: Response::Hold,
            resume_on_link_restored: true,
            hold_before_surface_s: 60.0,
            sensor_timeout_s: 1.0,
            on_sensor_timeout: Response::Stop,
            deadline_window: 20,
            deadline_miss_budget: 3,
            on_deadline_misses: Response::Surface,
            max_depth_m: 10.0,
            depth_hysteresis_m: 0.25,
            on_depth_limit: Response::Surface,
            geofence: None,
            on_geofence: Response::Surface,
            ascent_rate_m_s: 0.25,
            surface_depth_m: 0.3,
            actuator_window_s: 5.0,
            actuator_saturated_fraction: 0.9,
            actuator_min_error_m: 0.1,
            actuator_min_error_rad: 0.1,
            actuator_min_lost_thrust_n: 2.0,
            actuator_min_loss_fraction: 0.5,
            actuator_min_fit: 0.8,
            // Flag only: a vehicle that cannot follow its path for another reason (a delay
            // with a large model error, measured by `shoal sweep`) trips the same rule, and its
            // mission should not end on a guess. A deployment picks hold or surface.
            on_actuator_fault: ActuatorResponse::CarryOn,
        }
    }
}

impl FailsafeConfig {
    /// Checks every number; errors name the field.
    pub fn validate(&self) -> Result<(), Error> {
        check_positive("failsafe.link_timeout_s", self.link_timeout_s)?;
        check_positive("failsafe.hold_before_surface_s", self.hold_before_surface_s)?;
        check_positive("failsafe.sensor_timeout_s", self.sensor_timeout_s)?;
        check_positive("failsafe.max_depth_m", self.max_depth_m)?;
        check_positive("failsafe.ascent_rate_m_s", self.ascent_rate_m_s)?;
        check_positive("failsafe.actuator_window_s", self.actuator_window_s)?;
        let f = self.actuator_saturated_fraction;
        if !(f > 0.0 && f <= 1.0) {
            return Err(Error::config(
                "failsafe.actuator_saturated_fraction",
                format!("must be in (0, 1], got {f}"),
            ));
        }
        for (name, v) in [
            (
                "actuator_min_loss_fraction",
                self.actuator_min_loss_fraction,
            ),
            ("actuator_min_fit", self.actuator_min_fit),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(Error::config(
                    format!("failsafe.{name}"),
                    format!("must be in (0, 1], got {v}"),
                ));
            }
        }
        for (name, v) in [
            ("actuator_min_error_m", self.actuator_min_error_m),
            ("actuator_min_error_rad", self.actuator_min_error_rad),
            (
                "actuator_min_lost_thrust_n",
                self.actuator_min_lost_thrust_n,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::config(
                    format!("failsafe.{name}"),
                    format!("must be a finite number >= 0, got {v}"),
                ));
            }
        }
        if !(self.depth_hysteresis_m.is_finite() && self.depth_hysteresis_m >= 0.0) {
            return Err(Error::config(
                "failsafe.depth_hysteresis_m",
                "must be a finite number >= 0",
            ));
        }
        if !(self.surface_depth_m.is_finite() && self.surface_depth_m >= 0.0) {
            return Err(Error::config(
                "failsafe.surface_depth_m",
                "must be a finite number >= 0",
            ));
        }
        if self.deadline_window == 0 || self.deadline_miss_budget >= self.deadline_window {
            return Err(Error::config(
                "failsafe.deadline_miss_budget",
                format!(
                    "must be below deadline_window ({}) and the window must be > 0, got {}",
                    self.deadline_window, self.deadline_miss_budget
                ),
            ));
        }
        if let Some(g) = &self.geofence {
            for (name, r) in [
                ("north_m", g.north_m),
                ("east_m", g.east_m),
                ("depth_m", g.depth_m),
            ] {
                if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                    return Err(Error::config(
                        format!("failsafe.geofence.{name}"),
                        format!("must be finite [min, max] with min < max, got {r:?}"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The state, with what the state needs to act.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum State {
    Nominal,
    Hold {
        since_s: f64,
        cause: FailsafeCause,
        depth_m: f64,
        yaw_rad: f64,
    },
    Surfacing {
        since_s: f64,
        cause: FailsafeCause,
        /// Heading at entry, held on the way up if known.
        yaw_rad: Option<f64>,
    },
    Surfaced {
        since_s: f64,
        cause: FailsafeCause,
    },
    Stopped {
        since_s: f64,
        cause: FailsafeCause,
    },
}

impl State {
    pub fn mode(&self) -> FailsafeMode {
        match self {
            State::Nominal => FailsafeMode::Nominal,
            State::Hold { .. } => FailsafeMode::Hold,
            State::Surfacing { .. } => FailsafeMode::Surfacing,
            State::Surfaced { .. } => FailsafeMode::Surfaced,
            State::Stopped { .. } => FailsafeMode::Stopped,
        }
    }
}

fn severity(m: FailsafeMode) -> u8 {
    match m {
        FailsafeMode::Nominal => 0,
        FailsafeMode::Hold => 1,
        FailsafeMode::Surfacing | FailsafeMode::Surfaced => 2,
        FailsafeMode::Stopped => 3,
    }
}

fn response_mode(r: Response) -> FailsafeMode {
    match r {
        Response::Hold => FailsafeMode::Hold,
        Response::Surface => FailsafeMode::Surfacing,
        Response::Stop => FailsafeMode::Stopped,
    }
}

/// Depth, heading and position as the failsafe sees them; `None` is a dropout.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observation {
    pub depth_m: Option<f64>,
    pub yaw_rad: Option<f64>,
    pub north_m: Option<f64>,
    pub east_m: Option<f64>,
}

impl From<&SensorSample> for Observation {
    fn from(s: &SensorSample) -> Self {
        Self {
            depth_m: s.depth_m,
            yaw_rad: s.yaw_rad,
            north_m: s.position_ned_m.map(|p| p[0]),
            east_m: s.position_ned_m.map(|p| p[1]),
        }
    }
}

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// Time passed (every control cycle): checks the timers.
    Tick,
    /// A shore heartbeat arrived (it counts from now).
    ShoreHeartbeat,
    /// A shore heartbeat stamped `sent_s` in the machine's own clock arrived (lockstep: the
    /// shore and the samples both keep the tank's time). It counts from the later of `sent_s`
    /// and now: one read before the samples that came with it (a stalled agent catching up)
    /// is not judged late, one from a shore that lags behind counts from when it came.
    ShoreHeartbeatSent { sent_s: f64 },
    /// The shore's liveliness token appeared (`true`) or disappeared (`false`).
    ShoreAlive(bool),
    /// A sensor sample arrived.
    Sensors(Observation),
    /// A control cycle finished; `met` is false when it missed its deadline.
    ControlDeadline { met: bool },
    /// The controller produced an output; `finite` is false if any number in it is NaN or ±∞.
    ControllerOutput { finite: bool },
    /// An operator command, already checked by [`shoal_msgs::Inbox`].
    Operator(CommandKind),
    /// The actuator monitor found a fault on this axis ([`crate::actuator`]).
    ActuatorFault(shoal_msgs::Axis),
}

impl Event {
    /// The controller-output event for an output vector.
    pub fn controller_output(u: &[f64]) -> Self {
        Event::ControllerOutput {
            finite: u.iter().all(|x| x.is_finite()),
        }
    }
}

/// Who is in control of the thrusters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Directive {
    /// The path tracker (or the idle hold when no path is assigned).
    Path,
    /// Hold this depth and heading.
    Hold { depth_m: f64, yaw_rad: f64 },
    /// Ascend at this rate; hold the heading if it is known.
    Surface {
        ascent_rate_m_s: f64,
        yaw_rad: Option<f64>,
    },
    /// Thrusters at zero.
    ThrustersZero,
}

/// What to do.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// From now on, the thrusters follow this.
    Control(Directive),
    /// Publish this on `shoal/<fleet>/<vehicle>/failsafe`.
    Publish(FailsafeTransition),
    /// An operator command was not carried out (the shell nacks it if it came as a query).
    Refused {
        command: CommandKind,
        detail: String,
    },
}

/// Faults, each either active or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Faults {
    link_lost: bool,
    sensor_timeout: bool,
    deadline_misses: bool,
    depth_limit: bool,
    geofence: bool,
    /// Latched until `resume`.
    non_finite: bool,
    /// Latched until `resume`.
    actuator: bool,
}

impl Faults {
    fn list(&self) -> Vec<FailsafeCause> {
        [
            (self.link_lost, FailsafeCause::ShoreLinkLost),
            (self.sensor_timeout, FailsafeCause::SensorTimeout),
            (self.deadline_misses, FailsafeCause::DeadlineMisses),
            (self.depth_limit, FailsafeCause::DepthLimit),
            (self.geofence, FailsafeCause::Geofence),
            (self.non_finite, FailsafeCause::NonFiniteOutput),
            (self.actuator, FailsafeCause::ActuatorFault),
        ]
        .into_iter()
        .filter_map(|(on, c)| on.then_some(c))
        .collect()
    }
}

/// The failsafe state machine of one vehicle.
#[derive(Debug, Clone)]
pub struct Failsafe {
    config: FailsafeConfig,
    state: State,
    faults: Faults,
    now_s: f64,
    /// Shore liveliness as last reported (`None` before the first report).
    shore_alive: Option<bool>,
    last_heartbeat_s: Option<f64>,
    last_depth_s: f64,
    last_yaw_s: f64,
    depth_m: Option<f64>,
    yaw_rad: Option<f64>,
    /// Outcome of the last `deadline_window` control cycles (true = missed).
    cycles: VecDeque<bool>,
    misses: u32,
}

impl Failsafe {
    /// A machine in Nominal at `now_s`. Sensors must report within `sensor_timeout_s` from now;
    /// the shore link is watched from the first heartbeat or liveliness report on.
    pub fn new(config: FailsafeConfig, now_s: f64) -> Result<Self, Error> {
        config.validate()?;
        if !now_s.is_finite() {
            return Err(Error::config(
                "now_s",
                format!("must be finite, got {now_s}"),
            ));
        }
        let window = config.deadline_window as usize;
        Ok(Self {
            config,
            state: State::Nominal,
            faults: Faults::default(),
            now_s,
            shore_alive: None,
            last_heartbeat_s: None,
            last_depth_s: now_s,
            last_yaw_s: now_s,
            depth_m: None,
            yaw_rad: None,
            cycles: VecDeque::with_capacity(window),
            misses: 0,
        })
    }

    pub fn state(&self) -> State {
        self.state
    }

    pub fn mode(&self) -> FailsafeMode {
        self.state.mode()
    }

    pub fn config(&self) -> &FailsafeConfig {
        &self.config
    }

    /// Faults active now.
    pub fn active(&self) -> Vec<FailsafeCause> {
        self.faults.list()
    }

    /// Who controls the thrusters in the current state.
    pub fn directive(&self) -> Directive {
        match self.state {
            State::Nominal => Directive::Path,
            State::Hold {
                depth_m, yaw_rad, ..
            } => Directive::Hold { depth_m, yaw_rad },
            State::Surfacing { yaw_rad, .. } => Directive::Surface {
                ascent_rate_m_s: self.config.ascent_rate_m_s,
                yaw_rad,
            },
            State::Surfaced { .. } | State::Stopped { .. } => Directive::ThrustersZero,
        }
    }

    /// Feeds one event at time `now_s` (the fleet clock; a non-finite or earlier time is
    /// ignored and the last one kept, so the machine's clock never runs backwards).
    pub fn handle(&mut self, event: Event, now_s: f64) -> Vec<Action> {
        if now_s.is_finite() && now_s > self.now_s {
            self.now_s = now_s;
        }
        let mut out = Vec::new();
        let before = self.faults;
        match event {
            Event::Tick => {}
            Event::ShoreHeartbeat => self.last_heartbeat_s = Some(self.now_s),
            Event::ShoreHeartbeatSent { sent_s } => {
                let sent = if sent_s.is_finite() {
                    sent_s
                } else {
                    self.now_s
                };
                let last = self.last_heartbeat_s.map_or(sent, |t| t.max(sent));
                self.last_heartbeat_s = Some(last.max(self.now_s));
            }
            Event::ShoreAlive(alive) => {
                self.shore_alive = Some(alive);
                // A token that reappears counts as a fresh heartbeat.
                if alive && self.last_heartbeat_s.is_some() {
                    self.last_heartbeat_s = Some(self.now_s);
                }
            }
            Event::Sensors(obs) => self.observe(obs),
            Event::ControlDeadline { met } => self.count_cycle(!met),
            Event::ControllerOutput { finite: true } => {}
            Event::ControllerOutput { finite: false } => {
                self.faults.non_finite = true;
                self.enter(
                    FailsafeMode::Stopped,
                    FailsafeCause::NonFiniteOutput,
                    "the controller output is not finite".into(),
                    &mut out,
                );
                // Always, even when already stopped: this output must not reach a thruster.
                if !out.contains(&Action::Control(Directive::ThrustersZero)) {
                    out.push(Action::Control(Directive::ThrustersZero));
                }
                return out;
            }
            Event::Operator(_) => {}
            Event::ActuatorFault(axis) => {
                self.faults.actuator = true;
                if let Some(r) = self.config.on_actuator_fault.response() {
                    self.enter(
                        response_mode(r),
                        FailsafeCause::ActuatorFault,
                        format!("actuator fault on {axis}: saturated without the error shrinking"),
                        &mut out,
                    );
                }
            }
        }
        self.update_faults(before, &mut out);
        if let Event::Operator(cmd) = event {
            self.operator(cmd, &mut out);
        }
        self.timers(&mut out);
        out
    }

    fn observe(&mut self, obs: Observation) {
        let finite = |v: Option<f64>| v.filter(|x| x.is_finite());
        if let Some(d) = finite(obs.depth_m) {
            self.depth_m = Some(d);
            self.last_depth_s = self.now_s;
        }
        if let Some(y) = finite(obs.yaw_rad) {
            self.yaw_rad = Some(y);
            self.last_yaw_s = self.now_s;
        }
        if let Some(d) = finite(obs.depth_m) {
            let limit = self.config.max_depth_m;
            if d > limit {
                self.faults.depth_limit = true;
            } else if d <= limit - self.config.depth_hysteresis_m {
                self.faults.depth_limit = false;
            }
        }
        if let Some(g) = &self.config.geofence {
            self.faults.geofence =
                !g.contains(finite(obs.north_m), finite(obs.east_m), finite(obs.depth_m));
        }
    }

    fn count_cycle(&mut self, missed: bool) {
        if self.cycles.len() == self.config.deadline_window as usize
            && self.cycles.pop_front() == Some(true)
        {
            self.misses -= 1;
        }
        self.cycles.push_back(missed);
        if missed {
            self.misses += 1;
        }
    }

    /// Recomputes the timed faults, then reacts to every fault that changed since `before`.
    fn update_faults(&mut self, before: Faults, out: &mut Vec<Action>) {
        let c = &self.config;
        let now = self.now_s;
        let heartbeat_lost = self
            .last_heartbeat_s
            .is_some_and(|t| now - t > c.link_timeout_s);
        self.faults.link_lost = self.shore_alive == Some(false) || heartbeat_lost;
        self.faults.sensor_timeout = now - self.last_depth_s > c.sensor_timeout_s
            || now - self.last_yaw_s > c.sensor_timeout_s;
        self.faults.deadline_misses = self.misses > c.deadline_miss_budget;

        let raised = [
            (
                !before.link_lost && self.faults.link_lost,
                c.on_link_loss,
                FailsafeCause::ShoreLinkLost,
                "no shore heartbeat",
            ),
            (
                !before.sensor_timeout && self.faults.sensor_timeout,
                c.on_sensor_timeout,
                FailsafeCause::SensorTimeout,
                "no depth or heading reading",
            ),
            (
                !before.deadline_misses && self.faults.deadline_misses,
                c.on_deadline_misses,
                FailsafeCause::DeadlineMisses,
                "too many missed control deadlines",
            ),
            (
                !before.depth_limit && self.faults.depth_limit,
                c.on_depth_limit,
                FailsafeCause::DepthLimit,
                "deeper than the depth limit",
            ),
            (
                !before.geofence && self.faults.geofence,
                c.on_geofence,
                FailsafeCause::Geofence,
                "outside the geofence",
            ),
        ];
        for (now_active, response, cause, what) in raised {
            if now_active {
                let detail = self.describe(cause, what);
                self.enter(response_mode(response), cause, detail, out);
            }
        }
        if before.link_lost && !self.faults.link_lost {
            self.link_restored(out);
        }
    }

    fn describe(&self, cause: FailsafeCause, what: &str) -> String {
        let c = &self.config;
        match cause {
            // Which of the two: a token that went away says nothing about a timeout.
            FailsafeCause::ShoreLinkLost if self.shore_alive == Some(false) => {
                "the shore's liveliness token is gone".to_owned()
            }
            FailsafeCause::ShoreLinkLost => format!("{what} for more than {} s", c.link_timeout_s),
            FailsafeCause::SensorTimeout => {
                format!("{what} for more than {} s", c.sensor_timeout_s)
            }
            FailsafeCause::DeadlineMisses => format!(
                "{what}: {} of the last {} cycles (budget {})",
                self.misses,
                self.cycles.len(),
                c.deadline_miss_budget
            ),
            FailsafeCause::DepthLimit => format!(
                "{what}: {} m > {} m",
                self.depth_m.unwrap_or(f64::NAN),
                c.max_depth_m
            ),
            _ => what.to_owned(),
        }
    }

    fn link_restored(&mut self, out: &mut Vec<Action>) {
        if let State::Hold {
            cause: FailsafeCause::ShoreLinkLost,
            ..
        } = self.state
            && self.config.resume_on_link_restored
            && self.required() == FailsafeMode::Nominal
        {
            self.transition(
                State::Nominal,
                FailsafeCause::ShoreLinkRestored,
                "shore link restored".into(),
                out,
            );
        }
    }

    fn timers(&mut self, out: &mut Vec<Action>) {
        if let State::Hold { since_s, cause, .. } = self.state
            && cause != FailsafeCause::OperatorHold
            && self.now_s >= since_s + self.config.hold_before_surface_s
        {
            let detail = format!(
                "held for {} s after {cause:?}",
                self.config.hold_before_surface_s
            );
            self.transition(
                State::Surfacing {
                    since_s: self.now_s,
                    cause: FailsafeCause::HoldTimeout,
                    yaw_rad: self.yaw_rad,
                },
                FailsafeCause::HoldTimeout,
                detail,
                out,
            );
        }
        if let State::Surfacing { .. } = self.state
            && self
                .depth_m
                .is_some_and(|d| d <= self.config.surface_depth_m)
        {
            self.transition(
                State::Surfaced {
                    since_s: self.now_s,
                    cause: FailsafeCause::ReachedSurface,
                },
                FailsafeCause::ReachedSurface,
                format!("depth {} m", self.depth_m.unwrap_or(f64::NAN)),
                out,
            );
        }
    }

    /// The least severe mode the active faults allow.
    fn required(&self) -> FailsafeMode {
        let c = &self.config;
        let f = &self.faults;
        [
            (f.link_lost, response_mode(c.on_link_loss)),
            (f.sensor_timeout, response_mode(c.on_sensor_timeout)),
            (f.deadline_misses, response_mode(c.on_deadline_misses)),
            (f.depth_limit, response_mode(c.on_depth_limit)),
            (f.geofence, response_mode(c.on_geofence)),
            (f.non_finite, FailsafeMode::Stopped),
            (
                f.actuator && c.on_actuator_fault != ActuatorResponse::CarryOn,
                c.on_actuator_fault
                    .response()
                    .map_or(FailsafeMode::Nominal, response_mode),
            ),
        ]
        .into_iter()
        .filter_map(|(on, m)| on.then_some(m))
        .max_by_key(|m| severity(*m))
        .unwrap_or(FailsafeMode::Nominal)
    }

    /// Moves to `mode` if that is more severe than now; a hold also replaces an operator hold
    /// (so that its timer runs). A hold without a known depth and heading cannot be held and
    /// becomes a stop.
    fn enter(
        &mut self,
        mode: FailsafeMode,
        cause: FailsafeCause,
        detail: String,
        out: &mut Vec<Action>,
    ) {
        let current = self.state.mode();
        let operator_hold = matches!(
            self.state,
            State::Hold {
                cause: FailsafeCause::OperatorHold,
                ..
            }
        );
        let escalates = severity(mode) > severity(current)
            || (mode == FailsafeMode::Hold
                && operator_hold
                && cause != FailsafeCause::OperatorHold);
        if !escalates {
            return;
        }
        let since_s = self.now_s;
        let state = match mode {
            FailsafeMode::Nominal => State::Nominal,
            FailsafeMode::Hold => match (self.depth_m, self.yaw_rad) {
                (Some(depth_m), Some(yaw_rad)) => State::Hold {
                    since_s,
                    cause,
                    depth_m,
                    yaw_rad,
                },
                _ => {
                    let detail = format!("{detail}; no depth and heading known to hold, stopping");
                    return self.transition(State::Stopped { since_s, cause }, cause, detail, out);
                }
            },
            FailsafeMode::Surfacing => State::Surfacing {
                since_s,
                cause,
                yaw_rad: self.yaw_rad,
            },
            FailsafeMode::Surfaced => State::Surfaced { since_s, cause },
            FailsafeMode::Stopped => State::Stopped { since_s, cause },
        };
        self.transition(state, cause, detail, out);
    }

    fn transition(
        &mut self,
        to: State,
        cause: FailsafeCause,
        detail: String,
        out: &mut Vec<Action>,
    ) {
        let from = self.state.mode();
        self.state = to;
        let alarm = matches!(to, State::Stopped { .. });
        out.push(Action::Publish(FailsafeTransition {
            from,
            to: to.mode(),
            cause,
            alarm,
            active: self.faults.list(),
            detail,
        }));
        out.push(Action::Control(self.directive()));
    }

    fn operator(&mut self, cmd: CommandKind, out: &mut Vec<Action>) {
        let current = self.state.mode();
        let required = self.required();
        let refuse = |out: &mut Vec<Action>, detail: String| {
            out.push(Action::Refused {
                command: cmd,
                detail,
            })
        };
        let faults = |s: &Self| format!("{:?}", s.faults.list());
        match cmd {
            CommandKind::Abort => {
                if current == FailsafeMode::Stopped {
                    out.push(Action::Control(Directive::ThrustersZero));
                } else {
                    let since_s = self.now_s;
                    self.transition(
                        State::Stopped {
                            since_s,
                            cause: FailsafeCause::OperatorAbort,
                        },
                        FailsafeCause::OperatorAbort,
                        "operator abort".into(),
                        out,
                    );
                }
            }
            CommandKind::Hold | CommandKind::Surface => {
                let (target, cause) = if cmd == CommandKind::Hold {
                    (FailsafeMode::Hold, FailsafeCause::OperatorHold)
                } else {
                    (FailsafeMode::Surfacing, FailsafeCause::OperatorSurface)
                };
                if severity(required) > severity(target) {
                    return refuse(
                        out,
                        format!("active faults {} require {required:?}", faults(self)),
                    );
                }
                if severity(current) == severity(target) {
                    return; // already there
                }
                if severity(current) > severity(target) {
                    return refuse(out, format!("in {current:?}: send resume first"));
                }
                self.enter(
                    target,
                    cause,
                    format!("operator {cmd:?}").to_lowercase(),
                    out,
                );
            }
            CommandKind::Resume => {
                // Resuming clears the latched faults (non-finite output, actuator): the next
                // outputs are judged afresh.
                let latched = (self.faults.non_finite, self.faults.actuator);
                self.faults.non_finite = false;
                self.faults.actuator = false;
                if self.required() != FailsafeMode::Nominal {
                    (self.faults.non_finite, self.faults.actuator) = latched;
                    return refuse(
                        out,
                        format!("active faults {} do not allow resuming", faults(self)),
                    );
                }
                if current != FailsafeMode::Nominal {
                    self.transition(
                        State::Nominal,
                        FailsafeCause::OperatorResume,
                        "operator resume".into(),
                        out,
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn obs(depth_m: f64, yaw_rad: f64) -> Event {
        Event::Sensors(Observation {
            depth_m: Some(depth_m),
            yaw_rad: Some(yaw_rad),
            ..Observation::default()
        })
    }

    /// A machine that has seen sensors and a heartbeat at t = 0.
    fn armed(config: FailsafeConfig) -> Failsafe {
        let mut f = Failsafe::new(config, 0.0).unwrap();
        assert!(f.handle(obs(2.0, 0.5), 0.0).is_empty());
        assert!(f.handle(Event::ShoreHeartbeat, 0.0).is_empty());
        f
    }

    fn transitions(actions: &[Action]) -> Vec<(FailsafeMode, FailsafeMode, FailsafeCause)> {
        actions
            .iter()
            .filter_map(|a| match a {
                Action::Publish(t) => Some((t.from, t.to, t.cause)),
                _ => None,
            })
            .collect()
    }

    fn controls(actions: &[Action]) -> Vec<Directive> {
        actions
            .iter()
            .filter_map(|a| match a {
                Action::Control(d) => Some(*d),
                _ => None,
            })
            .collect()
    }

    /// Keeps sensors fresh and the link up from `from` to `to` (s), one event per 0.1 s.
    fn feed(f: &mut Failsafe, from: f64, to: f64, depth_m: f64) -> Vec<Action> {
        let mut out = Vec::new();
        let mut t = from;
        while t <= to + 1e-9 {
            out.extend(f.handle(obs(depth_m, 0.5), t));
            out.extend(f.handle(Event::ShoreHeartbeat, t));
            t += 0.1;
        }
        out
    }

    use FailsafeCause as C;
    use FailsafeMode as M;

    #[test]
    fn a_heartbeat_counts_from_when_it_was_sent_not_when_a_stalled_agent_reads_it() {
        let config = FailsafeConfig {
            link_timeout_s: 2.0,
            ..FailsafeConfig::default()
        };
        // A stalled agent catches up: the heartbeats sent at 1.0 … 3.0 s are read first, at
        // its old time 0.0, then the samples of 0.1 … 3.0 s. Sent times: the link holds.
        let mut f = armed(config.clone());
        for sent_s in [1.0, 2.0, 3.0] {
            assert!(
                f.handle(Event::ShoreHeartbeatSent { sent_s }, 0.0)
                    .is_empty()
            );
        }
        for i in 1..=30 {
            let out = f.handle(obs(2.0, 0.5), f64::from(i) * 0.1);
            assert!(transitions(&out).is_empty(), "{out:?}");
        }
        // Counted when read, the same queue is 3 s of silence: hold.
        let mut f = armed(config.clone());
        for _ in 0..3 {
            f.handle(Event::ShoreHeartbeat, 0.0);
        }
        let out: Vec<Action> = (1..=30)
            .flat_map(|i| f.handle(obs(2.0, 0.5), f64::from(i) * 0.1))
            .collect();
        assert_eq!(transitions(&out), [(M::Nominal, M::Hold, C::ShoreLinkLost)]);
        // An old heartbeat does not set the clock back; a NaN one counts when read.
        let mut f = armed(config.clone());
        f.handle(Event::ShoreHeartbeatSent { sent_s: 2.0 }, 0.5);
        f.handle(Event::ShoreHeartbeatSent { sent_s: 0.1 }, 0.6);
        f.handle(Event::ShoreHeartbeatSent { sent_s: f64::NAN }, 0.7);
        assert!(transitions(&f.handle(obs(2.0, 0.5), 4.0)).is_empty());
        assert_eq!(
            transitions(&f.handle(obs(2.0, 0.5), 4.01)),
            [(M::Nominal, M::Hold, C::ShoreLinkLost)]
        );
        // A shore lagging behind the samples: its heartbeat counts from when it came.
        let mut f = armed(config);
        f.handle(obs(2.0, 0.5), 1.0);
        f.handle(obs(2.0, 0.5), 2.0);
        f.handle(Event::ShoreHeartbeatSent { sent_s: 0.5 }, 2.0);
        assert!(transitions(&f.handle(obs(2.0, 0.5), 4.0)).is_empty());
        assert_eq!(
            transitions(&f.handle(obs(2.0, 0.5), 4.01)),
            [(M::Nominal, M::Hold, C::ShoreLinkLost)]
        );
    }

    #[test]
    fn defaults_are_valid_and_config_is_strict() {
        FailsafeConfig::default().validate().unwrap();
        let c: FailsafeConfig =
            toml::from_str("link_timeout_s = 2.0\non_link_loss = \"surface\"").unwrap();
        assert_eq!(c.link_timeout_s, 2.0);
        assert_eq!(c.on_link_loss, Response::Surface);
        assert_eq!(c.hold_before_surface_s, 60.0);
        let err = toml::from_str::<FailsafeConfig>("link_timeout = 2.0").unwrap_err();
        assert!(err.to_string().contains("link_timeout"), "{err}");
        for (c, field) in [
            (
                FailsafeConfig {
                    link_timeout_s: f64::NAN,
                    ..Default::default()
                },
                "link_timeout_s",
            ),
            (
                FailsafeConfig {
                    deadline_miss_budget: 20,
                    ..Default::default()
                },
                "deadline_miss_budget",
            ),
            (
                FailsafeConfig {
                    geofence: Some(Geofence {
                        north_m: [1.0, -1.0],
                        east_m: [-1.0, 1.0],
                        depth_m: [0.0, 3.0],
                    }),
                    ..Default::default()
                },
                "geofence.north_m",
            ),
            (
                FailsafeConfig {
                    actuator_min_fit: 0.0,
                    ..Default::default()
                },
                "failsafe.actuator_min_fit",
            ),
            (
                FailsafeConfig {
                    actuator_min_loss_fraction: 1.5,
                    ..Default::default()
                },
                "failsafe.actuator_min_loss_fraction",
            ),
            (
                FailsafeConfig {
                    actuator_min_lost_thrust_n: -1.0,
                    ..Default::default()
                },
                "failsafe.actuator_min_lost_thrust_n",
            ),
        ] {
            let err = c.validate().unwrap_err().to_string();
            assert!(err.contains(field), "{err}");
        }
    }

    #[test]
    fn an_actuator_fault_gets_its_configured_response_and_resume_clears_it() {
        // Default: flagged only, no transition.
        let mut f = armed(FailsafeConfig::default());
        f.handle(obs(2.0, 0.5), 0.1);
        let out = f.handle(Event::ActuatorFault(shoal_msgs::Axis::Z), 0.2);
        assert!(transitions(&out).is_empty(), "{out:?}");
        assert_eq!(f.active(), [C::ActuatorFault]);
        // Configured to surface: it surfaces, and a hold cannot undo it.
        let mut f = armed(FailsafeConfig {
            on_actuator_fault: ActuatorResponse::Surface,
            ..FailsafeConfig::default()
        });
        f.handle(obs(2.0, 0.5), 0.1);
        let out = f.handle(Event::ActuatorFault(shoal_msgs::Axis::Z), 0.2);
        assert_eq!(
            transitions(&out),
            [(M::Nominal, M::Surfacing, C::ActuatorFault)]
        );
        let out = f.handle(Event::Operator(CommandKind::Hold), 0.3);
        assert!(matches!(&out[..], [Action::Refused { .. }]), "{out:?}");
        // The operator's resume clears the latch: carry on, degraded.
        let out = f.handle(Event::Operator(CommandKind::Resume), 0.4);
        assert_eq!(
            transitions(&out),
            [(M::Surfacing, M::Nominal, C::OperatorResume)]
        );
        assert!(f.active().is_empty());
    }

    #[test]
    fn a_lost_link_says_whether_the_token_went_or_the_heartbeats_stopped() {
        let details = |actions: &[Action]| -> Vec<String> {
            (actions.iter())
                .filter_map(|a| match a {
                    Action::Publish(t) => Some(t.detail.clone()),
                    _ => None,
                })
                .collect()
        };
        let mut f = armed(FailsafeConfig::default());
        let out = f.handle(Event::ShoreAlive(false), 0.1);
        assert_eq!(transitions(&out), [(M::Nominal, M::Hold, C::ShoreLinkLost)]);
        assert_eq!(details(&out), ["the shore's liveliness token is gone"]);
        let mut f = armed(FailsafeConfig::default());
        let timeout = f.config().link_timeout_s;
        let out: Vec<Action> = (1..=51)
            .flat_map(|k| f.handle(obs(2.0, 0.5), k as f64 * 0.1))
            .collect();
        assert_eq!(
            details(&out),
            [format!("no shore heartbeat for more than {timeout} s")]
        );
    }

    #[test]
    fn heartbeat_timeout_holds_then_surfaces_then_surfaced() {
        let mut f = armed(FailsafeConfig::default());
        // Sensors keep coming, heartbeats stop after t = 0.
        let mut out = Vec::new();
        for k in 1..=51 {
            out.extend(f.handle(obs(2.0, 0.5), k as f64 * 0.1));
        }
        assert_eq!(transitions(&out), [(M::Nominal, M::Hold, C::ShoreLinkLost)]);
        assert_eq!(
            controls(&out),
            [Directive::Hold {
                depth_m: 2.0,
                yaw_rad: 0.5
            }]
        );
        let State::Hold { since_s, .. } = f.state() else {
            panic!("{:?}", f.state())
        };
        assert!((since_s - 5.1).abs() < 1e-9);
        // 60 s later it surfaces.
        let out = f.handle(obs(2.0, 0.5), since_s + 59.9);
        assert!(out.is_empty(), "{out:?}");
        let out = f.handle(obs(2.0, 0.5), since_s + 60.0);
        assert_eq!(transitions(&out), [(M::Hold, M::Surfacing, C::HoldTimeout)]);
        assert_eq!(
            controls(&out),
            [Directive::Surface {
                ascent_rate_m_s: 0.25,
                yaw_rad: Some(0.5)
            }]
        );
        // Reaching the surface: thrusters zero.
        let out = f.handle(obs(0.2, 0.5), since_s + 70.0);
        assert_eq!(
            transitions(&out),
            [(M::Surfacing, M::Surfaced, C::ReachedSurface)]
        );
        assert_eq!(controls(&out), [Directive::ThrustersZero]);
        assert!(transitions(&out).iter().all(|t| t.1 != M::Stopped));
    }

    #[test]
    fn link_restored_during_hold_resumes() {
        let mut f = armed(FailsafeConfig::default());
        let out = f.handle(Event::ShoreAlive(false), 1.0);
        assert_eq!(transitions(&out), [(M::Nominal, M::Hold, C::ShoreLinkLost)]);
        assert!(f.handle(obs(2.0, 0.5), 2.0).is_empty());
        let out = f.handle(Event::ShoreAlive(true), 2.0);
        assert_eq!(
            transitions(&out),
            [(M::Hold, M::Nominal, C::ShoreLinkRestored)]
        );
        assert_eq!(controls(&out), [Directive::Path]);
    }

    #[test]
    fn link_restored_does_not_resume_when_configured_not_to_or_after_surfacing() {
        let mut f = armed(FailsafeConfig {
            resume_on_link_restored: false,
            ..Default::default()
        });
        f.handle(Event::ShoreAlive(false), 1.0);
        f.handle(obs(2.0, 0.5), 2.0);
        assert!(f.handle(Event::ShoreAlive(true), 2.0).is_empty());
        assert_eq!(f.mode(), M::Hold);

        let mut f = armed(FailsafeConfig::default());
        f.handle(Event::ShoreAlive(false), 1.0);
        feed(&mut f, 1.0, 62.0, 2.0);
        assert_eq!(f.mode(), M::Surfacing);
        f.handle(Event::ShoreAlive(true), 63.0);
        assert_eq!(f.mode(), M::Surfacing);
    }

    #[test]
    fn link_is_not_watched_before_first_contact() {
        let mut f = Failsafe::new(FailsafeConfig::default(), 0.0).unwrap();
        for k in 0..200 {
            assert!(f.handle(obs(1.0, 0.0), k as f64 * 0.1).is_empty());
        }
        assert_eq!(f.mode(), M::Nominal);
    }

    #[test]
    fn sensor_timeout_stops_with_alarm_and_names_the_cause() {
        let mut f = armed(FailsafeConfig::default());
        let out = f.handle(Event::Tick, 1.0);
        assert!(out.is_empty());
        // Depth drops out; heading keeps coming.
        let dropout = Event::Sensors(Observation {
            depth_m: None,
            yaw_rad: Some(0.5),
            ..Observation::default()
        });
        f.handle(Event::ShoreHeartbeat, 1.0);
        let out = f.handle(dropout, 1.01);
        let [
            Action::Publish(t),
            Action::Control(Directive::ThrustersZero),
        ] = &out[..]
        else {
            panic!("{out:?}")
        };
        assert_eq!(
            (t.from, t.to, t.cause, t.alarm),
            (M::Nominal, M::Stopped, C::SensorTimeout, true)
        );
        assert_eq!(t.active, [C::SensorTimeout]);
        assert!(t.detail.contains("1 s"), "{}", t.detail);
    }

    #[test]
    fn sensors_must_arrive_within_the_timeout_after_start() {
        let mut f = Failsafe::new(FailsafeConfig::default(), 10.0).unwrap();
        assert!(f.handle(Event::Tick, 10.9).is_empty());
        let out = f.handle(Event::Tick, 11.1);
        assert_eq!(
            transitions(&out),
            [(M::Nominal, M::Stopped, C::SensorTimeout)]
        );
    }

    #[test]
    fn deadline_misses_over_the_window() {
        let mut f = armed(FailsafeConfig::default());
        let mut t = 0.0;
        let mut cycle = |f: &mut Failsafe, met: bool| {
            t += 0.05;
            let mut out = f.handle(obs(2.0, 0.5), t);
            out.extend(f.handle(Event::ShoreHeartbeat, t));
            out.extend(f.handle(Event::ControlDeadline { met }, t));
            out
        };
        // Three misses spread over more than a window never trip.
        for k in 0..100 {
            assert!(cycle(&mut f, k % 7 != 0).is_empty(), "cycle {k}");
        }
        // Four misses within 20 cycles do.
        for _ in 0..20 {
            assert!(cycle(&mut f, true).is_empty());
        }
        for _ in 0..3 {
            assert!(cycle(&mut f, false).is_empty());
        }
        let out = cycle(&mut f, false);
        assert_eq!(
            transitions(&out),
            [(M::Nominal, M::Surfacing, C::DeadlineMisses)]
        );
        let Action::Publish(t) = &out[0] else {
            panic!()
        };
        assert!(t.detail.contains("4 of the last 20"), "{}", t.detail);
    }

    #[test]
    fn depth_limit_surfaces_with_hysteresis() {
        let mut f = armed(FailsafeConfig {
            max_depth_m: 5.0,
            ..Default::default()
        });
        assert!(f.handle(obs(5.0, 0.0), 0.1).is_empty());
        let out = f.handle(obs(5.01, 0.0), 0.2);
        assert_eq!(
            transitions(&out),
            [(M::Nominal, M::Surfacing, C::DepthLimit)]
        );
        assert_eq!(f.active(), [C::DepthLimit]);
        // Resume refused while still inside the hysteresis band...
        f.handle(obs(4.9, 0.0), 0.3);
        let out = f.handle(Event::Operator(CommandKind::Resume), 0.3);
        assert!(
            matches!(&out[..], [Action::Refused { command: CommandKind::Resume, detail }] if detail.contains("DepthLimit")),
            "{out:?}"
        );
        // ...accepted once clear.
        f.handle(obs(4.7, 0.0), 0.4);
        let out = f.handle(Event::Operator(CommandKind::Resume), 0.4);
        assert_eq!(
            transitions(&out),
            [(M::Surfacing, M::Nominal, C::OperatorResume)]
        );
    }

    #[test]
    fn geofence_checks_only_known_coordinates() {
        let mut f = armed(FailsafeConfig {
            geofence: Some(Geofence {
                north_m: [-5.0, 5.0],
                east_m: [-5.0, 5.0],
                depth_m: [0.0, 4.0],
            }),
            ..Default::default()
        });
        // No x-y fix: only depth is checked.
        assert!(f.handle(obs(3.0, 0.0), 0.1).is_empty());
        let out = f.handle(
            Event::Sensors(Observation {
                depth_m: Some(3.0),
                yaw_rad: Some(0.0),
                north_m: Some(5.5),
                east_m: Some(0.0),
            }),
            0.2,
        );
        assert_eq!(transitions(&out), [(M::Nominal, M::Surfacing, C::Geofence)]);
    }

    #[test]
    fn non_finite_output_stops_at_once_and_latches_until_resume() {
        let mut f = armed(FailsafeConfig::default());
        let out = f.handle(Event::controller_output(&[1.0, f64::NAN]), 0.1);
        assert_eq!(
            transitions(&out),
            [(M::Nominal, M::Stopped, C::NonFiniteOutput)]
        );
        assert_eq!(controls(&out), [Directive::ThrustersZero]);
        let Action::Publish(t) = &out[0] else {
            panic!()
        };
        assert!(t.alarm);
        // Again while stopped: still thrusters zero, no new transition.
        let out = f.handle(Event::controller_output(&[f64::INFINITY]), 0.2);
        assert_eq!(out, [Action::Control(Directive::ThrustersZero)]);
        // Finite outputs do not clear it; resume does.
        assert!(f.handle(Event::controller_output(&[0.0]), 0.3).is_empty());
        assert_eq!(f.mode(), M::Stopped);
        let out = f.handle(Event::Operator(CommandKind::Resume), 0.3);
        assert_eq!(
            transitions(&out),
            [(M::Stopped, M::Nominal, C::OperatorResume)]
        );
    }

    #[test]
    fn operator_commands() {
        let mut f = armed(FailsafeConfig::default());
        let out = f.handle(Event::Operator(CommandKind::Hold), 0.1);
        assert_eq!(transitions(&out), [(M::Nominal, M::Hold, C::OperatorHold)]);
        // An operator hold does not time out.
        feed(&mut f, 0.1, 100.0, 2.0);
        assert_eq!(f.mode(), M::Hold);
        // Hold again: nothing to do.
        assert!(
            f.handle(Event::Operator(CommandKind::Hold), 100.0)
                .is_empty()
        );
        let out = f.handle(Event::Operator(CommandKind::Surface), 100.0);
        assert_eq!(
            transitions(&out),
            [(M::Hold, M::Surfacing, C::OperatorSurface)]
        );
        // Hold is less safe than surfacing: refused until resume.
        let out = f.handle(Event::Operator(CommandKind::Hold), 100.0);
        assert!(matches!(&out[..], [Action::Refused { .. }]), "{out:?}");
        let out = f.handle(Event::Operator(CommandKind::Abort), 100.0);
        assert_eq!(
            transitions(&out),
            [(M::Surfacing, M::Stopped, C::OperatorAbort)]
        );
        assert_eq!(controls(&out), [Directive::ThrustersZero]);
        let out = f.handle(Event::Operator(CommandKind::Abort), 100.0);
        assert_eq!(out, [Action::Control(Directive::ThrustersZero)]);
        let out = f.handle(Event::Operator(CommandKind::Resume), 100.0);
        assert_eq!(
            transitions(&out),
            [(M::Stopped, M::Nominal, C::OperatorResume)]
        );
        assert_eq!(controls(&out), [Directive::Path]);
        assert!(
            f.handle(Event::Operator(CommandKind::Resume), 100.0)
                .is_empty()
        );
    }

    #[test]
    fn a_fault_takes_over_an_operator_hold_so_it_times_out() {
        let mut f = armed(FailsafeConfig::default());
        f.handle(Event::Operator(CommandKind::Hold), 0.1);
        let out = f.handle(Event::ShoreAlive(false), 1.0);
        assert_eq!(transitions(&out), [(M::Hold, M::Hold, C::ShoreLinkLost)]);
        let out = f.handle(obs(2.0, 0.5), 61.0);
        assert_eq!(transitions(&out), [(M::Hold, M::Surfacing, C::HoldTimeout)]);
    }

    #[test]
    fn hold_without_known_depth_stops() {
        let mut f = Failsafe::new(FailsafeConfig::default(), 0.0).unwrap();
        let out = f.handle(Event::Operator(CommandKind::Hold), 0.1);
        assert_eq!(
            transitions(&out),
            [(M::Nominal, M::Stopped, C::OperatorHold)]
        );
        let Action::Publish(t) = &out[0] else {
            panic!()
        };
        assert!(t.detail.contains("no depth"), "{}", t.detail);
    }

    #[test]
    fn a_more_severe_fault_escalates_a_less_severe_one_does_not() {
        let mut f = armed(FailsafeConfig::default());
        f.handle(obs(11.0, 0.0), 0.1); // depth limit: surface
        assert_eq!(f.mode(), M::Surfacing);
        let out = f.handle(Event::ShoreAlive(false), 0.2); // hold: less severe
        assert!(transitions(&out).is_empty());
        let out = f.handle(Event::Operator(CommandKind::Surface), 0.2);
        assert!(out.is_empty(), "{out:?}");
        let out = f.handle(Event::Tick, 1.5); // sensor timeout: stop
        assert_eq!(
            transitions(&out),
            [(M::Surfacing, M::Stopped, C::SensorTimeout)]
        );
        assert_eq!(
            f.active(),
            [C::ShoreLinkLost, C::SensorTimeout, C::DepthLimit]
        );
    }

    #[test]
    fn time_never_runs_backwards() {
        let mut f = armed(FailsafeConfig::default());
        f.handle(obs(2.0, 0.5), 0.5);
        assert!(f.handle(Event::Tick, f64::NAN).is_empty());
        assert!(f.handle(Event::Tick, -100.0).is_empty());
        assert!(f.handle(obs(2.0, 0.5), 0.6).is_empty());
    }

    fn event() -> impl Strategy<Value = Event> {
        let num = prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            -20.0..20.0f64,
            any::<f64>()
        ];
        let opt = proptest::option::of(num.clone());
        prop_oneof![
            Just(Event::Tick),
            Just(Event::ShoreHeartbeat),
            num.clone()
                .prop_map(|sent_s| Event::ShoreHeartbeatSent { sent_s }),
            any::<bool>().prop_map(Event::ShoreAlive),
            (opt.clone(), opt.clone(), opt.clone(), opt).prop_map(|(d, y, n, e)| Event::Sensors(
                Observation {
                    depth_m: d,
                    yaw_rad: y,
                    north_m: n,
                    east_m: e
                }
            )),
            any::<bool>().prop_map(|met| Event::ControlDeadline { met }),
            any::<bool>().prop_map(|finite| Event::ControllerOutput { finite }),
            prop_oneof![
                Just(CommandKind::Hold),
                Just(CommandKind::Surface),
                Just(CommandKind::Abort),
                Just(CommandKind::Resume)
            ]
            .prop_map(Event::Operator),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        /// No event sequence panics; a non-finite output always yields thrusters-zero and
        /// Stopped; every published transition matches the state actually entered; the
        /// directive always agrees with the state.
        #[test]
        fn any_event_sequence_is_safe(
            steps in proptest::collection::vec((event(), prop_oneof![Just(f64::NAN), -1.0..3.0f64]), 0..200),
            geofence in any::<bool>(),
        ) {
            let config = FailsafeConfig {
                geofence: geofence.then_some(Geofence { north_m: [-5.0, 5.0], east_m: [-5.0, 5.0], depth_m: [0.0, 8.0] }),
                ..Default::default()
            };
            let mut f = Failsafe::new(config, 0.0).unwrap();
            let mut t = 0.0;
            for (e, dt) in steps {
                t += dt;
                let before = f.mode();
                let out = f.handle(e, t);
                if let Event::ControllerOutput { finite: false } = e {
                    prop_assert!(out.contains(&Action::Control(Directive::ThrustersZero)), "{out:?}");
                    prop_assert_eq!(f.mode(), M::Stopped);
                }
                let mut mode = before;
                for a in &out {
                    if let Action::Publish(tr) = a {
                        prop_assert_eq!(tr.from, mode);
                        mode = tr.to;
                        prop_assert_eq!(tr.alarm, tr.to == M::Stopped);
                    }
                }
                prop_assert_eq!(mode, f.mode());
                if let Some(Action::Control(d)) = out.iter().rev().find(|a| matches!(a, Action::Control(_))) {
                    prop_assert_eq!(*d, f.directive());
                }
                let directive_ok = match (f.mode(), f.directive()) {
                    (M::Nominal, Directive::Path) => true,
                    (M::Hold, Directive::Hold { depth_m, yaw_rad }) => depth_m.is_finite() && yaw_rad.is_finite(),
                    (M::Surfacing, Directive::Surface { ascent_rate_m_s, .. }) => ascent_rate_m_s > 0.0,
                    (M::Surfaced | M::Stopped, Directive::ThrustersZero) => true,
                    _ => false,
                };
                prop_assert!(directive_ok, "{:?} {:?}", f.mode(), f.directive());
            }
        }
    }
}

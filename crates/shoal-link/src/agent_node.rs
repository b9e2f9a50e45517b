//! The agent's Zenoh shell: it owns the session, the hardware and the timers, and feeds the
//! sans-I/O [`Agent`].
//!
//! Keys (`shoal/<fleet>/<vehicle>/...`, see `shoal_msgs::keys`):
//! - `path` (queryable): a [`PathAssignment`] in the query payload; the reply is an
//!   [`shoal_msgs::Ack`] (accepted, or refused with a reason).
//! - `cmd` (queryable, and subscriber for fire-and-forget puts): an operator [`Command`].
//! - `state`, `telemetry`: published at their configured rates (fleet time).
//! - `failsafe`: every transition of the failsafe machine, reliably.
//! - `alive`: the liveliness token, declared last, once everything else is declared.
//! - `shoal/<fleet>/shore/heartbeat` and the shore's `alive` token feed the shore-link failsafe.
//!
//! The control loop runs on the sensor stream ([`Timing::Lockstep`]: one command per sample,
//! for the sample's tick) or on the agent's own timer ([`Timing::RealTime`], one command per
//! period with the newest readings). Requests are checked by an [`Inbox`] (sender `shore`,
//! increasing sequence numbers, fresh timestamps) before the agent sees them.
//!
//! **Where inputs are handled.** Everything from the shore (paths, commands, heartbeats, its
//! token) is handled where Zenoh delivers it, in the subscriber's and queryable's callbacks,
//! one input at a time under the node's lock, in the order the link delivered them: an abort
//! never waits behind a queue of samples, and an agent that stalled and catches up sees the
//! shore's heartbeats in the order they were sent. A [`Hardware`]'s samples are pulled by the
//! node's task ([`AgentNode::declare`]). On the tank link in lockstep
//! ([`AgentNode::declare_on_tank`]) the samples are handled on arrival too: check, control
//! step, state, failsafe transitions and the thrust command all happen in the sample's
//! callback, with no hop to another task — the hop that cost the most per vehicle and tick
//! (docs/performance.md, "Lockstep over Zenoh").

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::error::LinkError;
use crate::lockstep::{TankLink, TankPort};
use crate::typed::{Outbox, Qos};
use shoal_msgs::{
    Ack, Command, FailsafeTransition, FleetId, Freshness, Inbox, Key, NodeId, PathAssignment,
    SensorSample, Sequencer, ShoreTopic, Telemetry, VehicleId, VehicleState, VehicleTopic, encode,
};
use tokio::sync::Notify;
use zenoh::bytes::Encoding;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::matching::{MatchingListener, MatchingStatus};
use zenoh::pubsub::Subscriber;
use zenoh::query::{Query, Queryable};
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

use shoal_agent::hal::{Hardware, Timing};
use shoal_agent::{Agent, Step};

/// The shell's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConfig {
    pub fleet: FleetId,
    pub vehicle: VehicleId,
    pub timing: Timing,
    /// Control period of the real-time timer, s.
    pub period_s: f64,
    /// How often `state` is published, s of fleet time (0: every control step).
    pub state_period_s: f64,
    /// How often `telemetry` is published, s of fleet time.
    pub telemetry_period_s: f64,
    /// How fresh requests must be.
    pub freshness: Freshness,
}

/// What a node did, when it stops.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeReport {
    pub samples: u64,
    pub commands: u64,
    pub path_requests: u64,
    pub paths_accepted: u64,
    pub operator_commands: u64,
    pub refused: u64,
    pub transitions: Vec<FailsafeTransition>,
    pub missed_deadlines: u64,
}

/// Why a node stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The shutdown future completed.
    Shutdown,
    /// The hardware's sample stream ended.
    SensorsClosed,
}

fn wall_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// A lock that a panicking holder did not leave unusable (nothing here panics; a poisoned
/// lock would otherwise stop a vehicle's shell for good).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn zerr(what: String) -> impl FnOnce(zenoh::Error) -> LinkError {
    move |e| LinkError::Zenoh {
        what,
        message: e.to_string(),
    }
}

/// The node's state, shared by its callbacks and its task.
struct Core {
    config: NodeConfig,
    agent: Agent,
    state: Outbox<VehicleState>,
    telemetry: Outbox<Telemetry>,
    failsafe: Outbox<FailsafeTransition>,
    inbox: Inbox,
    path_key: String,
    cmd_key: String,
    path_acks: Sequencer,
    cmd_acks: Sequencer,
    next_state_s: f64,
    next_telemetry_s: f64,
    report: NodeReport,
    /// The tank link of [`AgentNode::declare_on_tank`], whose samples are handled on arrival.
    tank: Option<OnArrival>,
    /// The first error of a callback: the node's task stops with it.
    failed: Option<LinkError>,
    /// The node has stopped: callbacks that still fire do nothing.
    stopped: bool,
}

/// The lockstep tank link, handled in its sample callback.
struct OnArrival {
    port: TankPort,
    /// Whether the tank's thrust subscriber is known to match (a put before it is lost).
    matched: bool,
    /// Samples that came before it matched, handled in order once it does.
    waiting: VecDeque<SensorSample>,
    /// The sample subscriber is gone (its session closed).
    closed: bool,
}

/// What the callbacks and the task share: the core, and the task's wake-up (a callback failed,
/// the samples stopped, or a sample waits for the tank's subscriber).
struct Shared {
    core: Mutex<Core>,
    wake: Notify,
}

impl Shared {
    /// Runs a handler on the core unless the node stopped; an error stops the node.
    fn handle(&self, f: impl FnOnce(&mut Core) -> Result<(), LinkError>) {
        let mut core = lock(&self.core);
        if core.stopped {
            return;
        }
        if let Err(e) = f(&mut core) {
            tracing::error!("{}: {e}", core.config.vehicle);
            core.failed.get_or_insert(e);
            drop(core);
            self.wake.notify_one();
        }
    }
}

/// Wakes the node's task when the sample callback is dropped (its subscriber undeclared or
/// its session closed): the sensors are gone.
struct OnClose(Arc<Shared>);

impl Drop for OnClose {
    fn drop(&mut self) {
        if let Some(t) = &mut lock(&self.0.core).tank {
            t.closed = true;
        }
        self.0.wake.notify_one();
    }
}

/// Where a node's samples come from.
enum Samples<H> {
    /// Pulled from a [`Hardware`] by the node's task.
    Pull(H),
    /// The tank link's subscriber calls the node (lockstep).
    OnArrival {
        _sensors: Subscriber<()>,
        matching: MatchingListener<FifoChannelHandler<MatchingStatus>>,
        match_timeout: Duration,
    },
}

/// A declared agent node. See the module docs.
pub struct AgentNode<H> {
    shared: Arc<Shared>,
    samples: Samples<H>,
    _path_q: Queryable<()>,
    _cmd_q: Queryable<()>,
    _cmd_sub: Subscriber<()>,
    _heartbeat: Subscriber<()>,
    _shore_alive: Subscriber<()>,
    _token: LivelinessToken,
}

impl<H: Hardware> AgentNode<H> {
    /// Declares everything, the liveliness token last; the hardware's samples are pulled by
    /// [`AgentNode::run`].
    pub async fn declare(
        session: &Session,
        config: NodeConfig,
        agent: Agent,
        hal: H,
    ) -> Result<Self, LinkError> {
        let core = Core::declare(session, config, agent, None).await?;
        Self::declare_inputs(session, core, async |_| Ok(Samples::Pull(hal))).await
    }

    /// The core wrapped, the shore's inputs and the samples declared, the token last.
    async fn declare_inputs(
        session: &Session,
        core: Core,
        samples: impl AsyncFnOnce(&Arc<Shared>) -> Result<Samples<H>, LinkError>,
    ) -> Result<Self, LinkError> {
        let (f, v) = (core.config.fleet.clone(), core.config.vehicle.clone());
        let key = |t: VehicleTopic| Key::vehicle(&f, &v, t).to_string();
        let (path_key, cmd_key) = (core.path_key.clone(), core.cmd_key.clone());
        let shared = Arc::new(Shared {
            core: Mutex::new(core),
            wake: Notify::new(),
        });
        let s = shared.clone();
        let path_q = session
            .declare_queryable(path_key.clone())
            .callback(move |q| s.handle(|c| c.on_path(&q)))
            .await
            .map_err(zerr(format!("declaring the queryable `{path_key}`")))?;
        let s = shared.clone();
        let cmd_q = session
            .declare_queryable(cmd_key.clone())
            .callback(move |q| s.handle(|c| c.on_command_query(&q)))
            .await
            .map_err(zerr(format!("declaring the queryable `{cmd_key}`")))?;
        let s = shared.clone();
        let cmd_sub = session
            .declare_subscriber(cmd_key.clone())
            .callback(move |sample| s.handle(|c| c.on_command_put(&sample)))
            .await
            .map_err(zerr(format!("subscribing to `{cmd_key}`")))?;
        let hb = Key::shore(&f, ShoreTopic::Heartbeat).to_string();
        let s = shared.clone();
        let heartbeat = session
            .declare_subscriber(hb.clone())
            .callback(move |sample| s.handle(|c| c.on_heartbeat(&sample)))
            .await
            .map_err(zerr(format!("subscribing to `{hb}`")))?;
        let sa = Key::shore(&f, ShoreTopic::Alive).to_string();
        let s = shared.clone();
        let shore_alive = session
            .liveliness()
            .declare_subscriber(sa.clone())
            .history(true)
            .callback(move |sample| s.handle(|c| c.on_shore_alive(&sample)))
            .await
            .map_err(zerr(format!("liveliness subscriber on `{sa}`")))?;
        let samples = samples(&shared).await?;
        let alive = key(VehicleTopic::Alive);
        let token = session
            .liveliness()
            .declare_token(alive.clone())
            .await
            .map_err(zerr(format!("declaring the liveliness token `{alive}`")))?;
        Ok(Self {
            shared,
            samples,
            _path_q: path_q,
            _cmd_q: cmd_q,
            _cmd_sub: cmd_sub,
            _heartbeat: heartbeat,
            _shore_alive: shore_alive,
            _token: token,
        })
    }

    /// Runs until `shutdown` completes or the sensors close; returns what it did.
    /// Whatever ends it — the shutdown future, the sensors closing, an error — the hardware
    /// is stopped last (`Hardware::stop`: neutral, then disarm where the backend can).
    pub async fn run(
        mut self,
        shutdown: impl std::future::Future<Output = ()>,
    ) -> Result<(NodeReport, Stop), LinkError> {
        let result = self.serve(shutdown).await;
        let (report, v) = {
            let mut core = lock(&self.shared.core);
            core.stopped = true;
            core.report.missed_deadlines = core.agent.missed_deadlines();
            (
                std::mem::take(&mut core.report),
                core.config.vehicle.clone(),
            )
        };
        let stopped = match &mut self.samples {
            Samples::Pull(hal) => hal.stop().await,
            // The tank's command watchdog stops a vehicle whose commands stop.
            Samples::OnArrival { .. } => Ok(()),
        };
        match (result, stopped) {
            (Ok(stop), Ok(())) => Ok((report, stop)),
            // The link is gone: the stop could not reach the vehicle; its own watchdog acts.
            (Ok(Stop::SensorsClosed), Err(e)) => {
                tracing::warn!("{v}: the hardware link closed; stopping it failed: {e}");
                Ok((report, Stop::SensorsClosed))
            }
            (Ok(_), Err(e)) => Err(e.into()),
            (Err(e), Ok(())) => Err(e),
            (Err(e), Err(s)) => {
                tracing::error!("{v}: stopping the hardware after `{e}` failed too: {s}");
                Err(e)
            }
        }
    }

    async fn serve(
        &mut self,
        shutdown: impl std::future::Future<Output = ()>,
    ) -> Result<Stop, LinkError> {
        let (timing, period_s) = {
            let core = lock(&self.shared.core);
            (core.config.timing, core.config.period_s)
        };
        let realtime = timing == Timing::RealTime;
        let mut timer = tokio::time::interval(Duration::from_secs_f64(period_s.max(1e-3)));
        timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let t0 = wall_s();
        // On the tank link: since when a sample waits for the tank's thrust subscriber.
        let mut waiting_since: Option<tokio::time::Instant> = None;
        tokio::pin!(shutdown);
        let shared = self.shared.clone();
        loop {
            // What the callbacks left for the task: an error, closed sensors, waiting samples.
            {
                let mut core = lock(&shared.core);
                if let Some(e) = core.failed.take() {
                    return Err(e);
                }
                if let Some(t) = &core.tank {
                    if t.closed {
                        return Ok(Stop::SensorsClosed);
                    }
                    if !t.matched && !t.waiting.is_empty() {
                        waiting_since.get_or_insert_with(tokio::time::Instant::now);
                    }
                }
            }
            let (pull, matching, match_timeout) = match &mut self.samples {
                Samples::Pull(hal) => (Some(hal), None, Duration::ZERO),
                Samples::OnArrival {
                    matching,
                    match_timeout,
                    ..
                } => (None, Some(matching), *match_timeout),
            };
            let match_deadline = waiting_since.map(|t| t + match_timeout);
            let has_pull = pull.is_some();
            tokio::select! {
                biased;
                () = &mut shutdown => return Ok(Stop::Shutdown),
                () = shared.wake.notified() => {}
                s = async {
                    match pull {
                        Some(hal) => hal.next_sample().await,
                        None => std::future::pending().await,
                    }
                }, if has_pull => match s {
                    Ok(Some(s)) => {
                        let step = {
                            let mut core = lock(&shared.core);
                            core.on_sample(&s)?;
                            match timing {
                                Timing::Lockstep => Some(core.control(s.tick, s.t_s)?),
                                Timing::RealTime => None,
                            }
                        };
                        if let Some(step) = step {
                            self.actuate(&step).await?;
                        }
                    }
                    Ok(None) => return Ok(Stop::SensorsClosed),
                    Err(e) => return Err(LinkError::Hardware(e)),
                },
                m = async {
                    match matching {
                        Some(m) => m.recv_async().await,
                        None => std::future::pending().await,
                    }
                }, if !has_pull => {
                    let matched = m.map_err(|_| LinkError::Closed("thrust matching listener".into()))?;
                    if matched.matching() {
                        lock(&shared.core).tank_matched()?;
                        waiting_since = None;
                    }
                }
                () = async {
                    match match_deadline {
                        Some(d) => tokio::time::sleep_until(d).await,
                        None => std::future::pending().await,
                    }
                }, if match_deadline.is_some() => {
                    let key = lock(&shared.core).tank.as_ref().map(|t| t.port.thrust_key().to_owned()).unwrap_or_default();
                    return Err(LinkError::timeout(format!("waiting for a subscriber of `{key}`"), match_timeout));
                }
                _ = timer.tick(), if realtime => {
                    let now = wall_s();
                    let tick = ((now - t0) / period_s).floor().max(0.0) as u64;
                    let step = lock(&shared.core).control(tick, now)?;
                    self.actuate(&step).await?;
                }
            }
        }
    }

    /// Drives the hardware with a control step of the task (pulled samples, real-time timer).
    async fn actuate(&mut self, step: &Step) -> Result<(), LinkError> {
        match &mut self.samples {
            Samples::Pull(hal) => hal.actuate(step).await?,
            Samples::OnArrival { .. } => {
                let mut core = lock(&self.shared.core);
                if let Some(t) = &mut core.tank {
                    t.port.send(step)?;
                }
            }
        }
        lock(&self.shared.core).report.commands += 1;
        Ok(())
    }
}

impl AgentNode<TankLink> {
    /// An agent node on the tank link (`shoal/<fleet>/tank/<vehicle>/{sensors,thrust}`, as
    /// [`TankLink`]). In lockstep each sample is handled in its subscriber's callback (see the
    /// module docs); the first thrust command waits up to `match_timeout` for the tank's
    /// subscriber, as [`TankLink::send`] does. In real time the node's timer drives control
    /// and a [`TankLink`] is pulled as any [`Hardware`].
    pub async fn declare_on_tank(
        session: &Session,
        config: NodeConfig,
        agent: Agent,
        match_timeout: Duration,
    ) -> Result<Self, LinkError> {
        if config.timing == Timing::RealTime {
            let link =
                TankLink::declare(session, &config.fleet, &config.vehicle, match_timeout).await?;
            return Self::declare(session, config, agent, link).await;
        }
        let port = TankPort::declare(session, &config.fleet, &config.vehicle).await?;
        let matching = port.matching_listener().await?;
        let matched = port.is_matched()?;
        let sensors_key = port.sensors_key().to_owned();
        let core = Core::declare(
            session,
            config,
            agent,
            Some(OnArrival {
                port,
                matched,
                waiting: VecDeque::new(),
                closed: false,
            }),
        )
        .await?;
        Self::declare_inputs(session, core, async |shared| {
            let s = shared.clone();
            let closer = OnClose(shared.clone());
            let sensors = session
                .declare_subscriber(sensors_key.clone())
                .callback(move |sample| {
                    let _closer = &closer;
                    let mut queued = false;
                    s.handle(|c| {
                        queued = c.on_tank_sample(&sample)?;
                        Ok(())
                    });
                    if queued {
                        s.wake.notify_one();
                    }
                })
                .await
                .map_err(zerr(format!("subscribing to `{sensors_key}`")))?;
            Ok(Samples::OnArrival {
                _sensors: sensors,
                matching,
                match_timeout,
            })
        })
        .await
    }
}

impl Core {
    async fn declare(
        session: &Session,
        config: NodeConfig,
        agent: Agent,
        tank: Option<OnArrival>,
    ) -> Result<Self, LinkError> {
        let (f, v) = (&config.fleet, &config.vehicle);
        let me = NodeId::from(v);
        let key = |t: VehicleTopic| Key::vehicle(f, v, t);
        let state =
            Outbox::declare(session, &key(VehicleTopic::State), me.clone(), Qos::Status).await?;
        let telemetry = Outbox::declare(
            session,
            &key(VehicleTopic::Telemetry),
            me.clone(),
            Qos::Status,
        )
        .await?;
        let failsafe = Outbox::declare(
            session,
            &key(VehicleTopic::Failsafe),
            me.clone(),
            Qos::Control,
        )
        .await?;
        let now = agent.now_s();
        Ok(Self {
            inbox: Inbox::new(f.clone())
                .with_roster([v.clone()])
                .with_freshness(config.freshness),
            path_key: key(VehicleTopic::Path).to_string(),
            cmd_key: key(VehicleTopic::Cmd).to_string(),
            path_acks: Sequencer::new(me.clone()),
            cmd_acks: Sequencer::new(me),
            next_state_s: now,
            next_telemetry_s: now,
            config,
            agent,
            state,
            telemetry,
            failsafe,
            report: NodeReport::default(),
            tank,
            failed: None,
            stopped: false,
        })
    }

    fn now_s(&self) -> f64 {
        match self.config.timing {
            Timing::Lockstep => self.agent.now_s(),
            Timing::RealTime => wall_s(),
        }
    }

    fn on_sample(&mut self, s: &SensorSample) -> Result<(), LinkError> {
        self.report.samples += 1;
        let now = match self.config.timing {
            Timing::Lockstep => s.t_s,
            Timing::RealTime => wall_s(),
        };
        let tr = self.agent.on_sample(s, now);
        self.publish(&tr)
    }

    /// One control step with its state, telemetry and failsafe transitions published; the
    /// step's command is for the hardware. All of it before the thrust: in lockstep the
    /// thrust lets the tank's clock move on, and a shore judging silence by that clock must
    /// not see the clock overtake what the step decided.
    fn control(&mut self, tick: u64, t_s: f64) -> Result<Step, LinkError> {
        let step = self.agent.control(tick, t_s);
        self.status(t_s)?;
        self.publish(&step.transitions)?;
        Ok(step)
    }

    /// A sample of the tank link, in its callback: checked, then handled, or kept for when
    /// the tank's thrust subscriber matches. Returns whether it was kept.
    fn on_tank_sample(&mut self, sample: &Sample) -> Result<bool, LinkError> {
        let Some(t) = &mut self.tank else {
            return Ok(false);
        };
        let s = match t.port.check(sample) {
            Ok(s) => s,
            Err(e) => {
                self.report.refused += 1;
                tracing::warn!("{}: refused a sensor sample: {e}", self.config.vehicle);
                return Ok(false);
            }
        };
        if !t.matched {
            t.matched = t.port.is_matched()?;
        }
        if !t.matched || !t.waiting.is_empty() {
            t.waiting.push_back(s);
            return Ok(true);
        }
        self.tank_step(&s)?;
        Ok(false)
    }

    /// The tank's subscriber matches: the samples that waited for it are handled, in order.
    fn tank_matched(&mut self) -> Result<(), LinkError> {
        let Some(t) = &mut self.tank else {
            return Ok(());
        };
        t.matched = true;
        let waiting = std::mem::take(&mut t.waiting);
        for s in &waiting {
            self.tank_step(s)?;
        }
        Ok(())
    }

    /// A lockstep sample: the agent sees it, steps for its tick and answers the tank.
    fn tank_step(&mut self, s: &SensorSample) -> Result<(), LinkError> {
        self.on_sample(s)?;
        let step = self.control(s.tick, s.t_s)?;
        if let Some(t) = &mut self.tank {
            t.port.send(&step)?;
        }
        self.report.commands += 1;
        Ok(())
    }

    /// State and telemetry, each at its own rate.
    fn status(&mut self, now: f64) -> Result<(), LinkError> {
        if now >= self.next_state_s {
            self.next_state_s = next_due(self.next_state_s, now, self.config.state_period_s);
            if let Some(s) = self.agent.state() {
                self.state.send(now, &s, None)?;
            }
        }
        if now >= self.next_telemetry_s {
            self.next_telemetry_s =
                next_due(self.next_telemetry_s, now, self.config.telemetry_period_s);
            let t = self.agent.telemetry();
            self.telemetry.send(now, &t, None)?;
        }
        Ok(())
    }

    fn publish(&mut self, transitions: &[FailsafeTransition]) -> Result<(), LinkError> {
        for t in transitions {
            // A warning: the log of a vehicle that held, surfaced or stopped says so by default.
            tracing::warn!(
                "{}: failsafe {:?} -> {:?} ({:?}): {}",
                self.config.vehicle,
                t.from,
                t.to,
                t.cause,
                t.detail
            );
            let now = self.now_s();
            self.failsafe.send(now, t, None)?;
            self.report.transitions.push(t.clone());
        }
        Ok(())
    }

    fn on_command_put(&mut self, s: &Sample) -> Result<(), LinkError> {
        let now = self.now_s();
        let req =
            self.inbox
                .receive::<Command>(s.key_expr().as_str(), &s.payload().to_bytes(), now);
        let (ack, tr) = self.agent.on_command(req, now);
        self.count_command(&ack);
        self.publish(&tr)
    }

    fn on_heartbeat(&mut self, s: &Sample) -> Result<(), LinkError> {
        let now = self.now_s();
        let bytes = s.payload().to_bytes();
        match self
            .inbox
            .receive::<shoal_msgs::Heartbeat>(s.key_expr().as_str(), &bytes, now)
        {
            Ok(env) => {
                // Lockstep: the shore stamps fleet time, the samples' clock, so a heartbeat
                // read before the samples that came with it (after a stall) counts from when
                // it was sent. Real time: when it came.
                let tr = match self.config.timing {
                    Timing::Lockstep => self.agent.on_heartbeat_sent(env.header.t_s, now),
                    Timing::RealTime => self.agent.on_heartbeat(now),
                };
                self.publish(&tr)
            }
            Err(e) => {
                self.report.refused += 1;
                tracing::warn!("{}: refused a heartbeat: {e}", self.config.vehicle);
                Ok(())
            }
        }
    }

    fn on_shore_alive(&mut self, s: &Sample) -> Result<(), LinkError> {
        let now = self.now_s();
        // A restarted shore is a new session of its own (`boot`): nothing here resets the
        // sequence guards (a forged token must not).
        let alive = s.kind() == SampleKind::Put;
        let tr = self.agent.on_shore_alive(alive, now);
        self.publish(&tr)
    }

    fn on_path(&mut self, q: &Query) -> Result<(), LinkError> {
        self.report.path_requests += 1;
        let now = self.now_s();
        let bytes = q.payload().map(|p| p.to_bytes()).unwrap_or_default();
        let req = self
            .inbox
            .receive::<PathAssignment>(&self.path_key, &bytes, now);
        let ack = self.agent.on_path(req, now);
        if ack.accepted {
            self.report.paths_accepted += 1;
        } else {
            self.report.refused += 1;
            tracing::warn!(
                "{}: path refused: {:?} {}",
                self.config.vehicle,
                ack.reason,
                ack.detail
            );
        }
        let header = self.path_acks.next(now);
        self.reply(q, &self.path_key, encode(&header, &ack));
        Ok(())
    }

    fn on_command_query(&mut self, q: &Query) -> Result<(), LinkError> {
        let now = self.now_s();
        let bytes = q.payload().map(|p| p.to_bytes()).unwrap_or_default();
        let req = self.inbox.receive::<Command>(&self.cmd_key, &bytes, now);
        let (ack, tr) = self.agent.on_command(req, now);
        self.count_command(&ack);
        let header = self.cmd_acks.next(now);
        self.reply(q, &self.cmd_key, encode(&header, &ack));
        self.publish(&tr)
    }

    fn count_command(&mut self, ack: &Ack) {
        self.report.operator_commands += 1;
        if !ack.accepted {
            self.report.refused += 1;
        }
    }

    fn reply(&self, q: &Query, key: &str, bytes: Result<Vec<u8>, shoal_msgs::Error>) {
        let v = &self.config.vehicle;
        match bytes {
            Ok(b) => {
                let reply = q
                    .reply(key.to_owned(), b)
                    .encoding(Encoding::APPLICATION_JSON)
                    .wait();
                if let Err(e) = reply {
                    tracing::warn!("{v}: could not reply on `{key}`: {e}");
                }
            }
            Err(e) => tracing::error!("{v}: could not encode an ack: {e}"),
        }
    }
}

/// The next publication time after `now` on the grid of `period` from `prev`.
fn next_due(prev: f64, now: f64, period: f64) -> f64 {
    if period <= 0.0 {
        return now;
    }
    let mut next = prev + period;
    if next <= now {
        next = prev + ((now - prev) / period).floor() * period + period;
    }
    next
}

#[cfg(test)]
mod tests {
    use super::next_due;

    #[test]
    fn publication_grid() {
        assert_eq!(next_due(0.0, 0.0, 0.5), 0.5);
        assert_eq!(next_due(0.5, 0.6, 0.5), 1.0);
        assert_eq!(next_due(0.5, 2.2, 0.5), 2.5);
        assert_eq!(next_due(1.0, 1.0, 0.0), 1.0);
    }
}

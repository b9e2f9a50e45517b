//! The tank link: sensor samples from the tank to each agent, thrust commands back.
//!
//! **Tank side** ([`TankServer`]): the time master. At tick k it publishes the fleet
//! [`Clock`] and each vehicle's [`SensorSample`] (stamped t_k, tick k) on
//! `shoal/<fleet>/tank/<vehicle>/sensors`, then collects one [`ThrustCommand`] for tick k per
//! vehicle from `shoal/<fleet>/tank/<vehicle>/thrust`, and steps its [`World`] once every
//! vehicle answered or the deadline passed. A vehicle that did not answer in time is passed
//! as `None` (the world holds its previous command) and counted as a missed deadline; its late
//! answer is counted and dropped. Results therefore never depend on machine speed as long as
//! every agent answers within the deadline (generous in tests: [`TankOptions::lockstep`]).
//! The commands are decoded and checked in the thrust subscriber's callback, on Zenoh's
//! receiving threads as they arrive; the tank's task is woken once a tick, by the last one.
//!
//! In [`Pace::RealTime`] the tank ticks on the wall clock instead (hardware in the loop):
//! it never waits past the period and takes every command of that period, whatever tick it
//! answers, with when it came ([`World::actuate_timed`]): each acts from its arrival, to the
//! physics substep, as a vehicle's autopilot applies a command when it arrives (taking only the
//! newest of a period dropped a command whenever an agent's timer fired twice in one tank
//! period and held one twice when it fired in none: an agent whose timer ran near the tank's
//! tick had a newton or more of thrust, averaged over seconds, that its model could not
//! account for). A vehicle that sent none is passed as an empty list, and the world's command
//! watchdog stops its thrust if that lasts (`shoal_tank::TankConfig::command_timeout_s`).
//!
//! **Agent side** ([`TankLink`]): receives its vehicle's samples (checked by an
//! [`Inbox`]: sender `tank`, increasing sequence numbers) and sends commands with the
//! [`ControlReport`] attached. [`crate::AgentNode::declare_on_tank`] does the same in the
//! samples' callback, without a [`TankLink`].
//!
//! **The shore in the loop.** A shore is not a lockstep participant (it answers no tick), yet
//! it stamps its heartbeats with fleet time and agents judge the link by them: a lockstep
//! tank that runs ten times faster than the wall clock would leave a shore starved of CPU for
//! a moment seconds of fleet time behind, and every agent would hold for a lost link that
//! was only slow. So, in lockstep and while the shore's liveliness token is up, the tank does
//! not step further than [`TankOptions::shore_lead_s`] ahead of the newest shore heartbeat it
//! heard (waiting at most the deadline, then stepping anyway and counting it). A shore's token
//! appearing counts as a heartbeat on that tick (a shore heartbeats on fleet time: it needs
//! the clock to go on to send its next one), and a shore that is gone is not waited for, so
//! nothing deadlocks on a start or a restart.
//!
//! Startup is synchronised on events, never on sleeps: the tank declares its subscriber and
//! publishers, then waits (bounded) for every agent's liveliness token and for a subscriber on
//! every `sensors` key; an agent waits for the tank's `thrust` subscriber before its first
//! command.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use shoal_msgs::{
    Clock, ClockGuard, ControlReport, FleetId, Heartbeat, Inbox, Key, NodeId, SensorSample,
    ShoreTopic, TankTopic, ThrustCommand, VehicleId, VehicleTopic, decode, keys,
};
use tokio::sync::Notify;
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::key_expr::KeyExpr;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use crate::error::LinkError;
use crate::typed::{Outbox, Qos, declare_keys, wait_alive};

/// A command as the tank received it.
#[derive(Debug, Clone, PartialEq)]
pub struct Received {
    /// Real time: how long after the tick's samples were put it came, s (0 in lockstep).
    pub after_s: f64,
    pub command: ThrustCommand,
    /// The attached control report, if any (and valid).
    pub report: Option<ControlReport>,
}

/// What the tank simulates: several vehicles stepped together.
pub trait World {
    /// The current tick k and time t_k.
    fn tick(&self) -> u64;
    fn time_s(&self) -> f64;
    /// The tick period, s.
    fn period_s(&self) -> f64;
    fn is_done(&self) -> bool;
    /// One sample per vehicle, in the order the vehicles were given to
    /// [`TankServer::declare`], stamped with tick k and t_k (all readings `None` when no
    /// sensor had a new one).
    fn sense(&mut self) -> Vec<SensorSample>;
    /// One command per vehicle (`None`: missed the deadline), then physics to t_{k+1}.
    fn actuate(&mut self, commands: Vec<Option<Received>>) -> Result<(), String>;
    /// Real time: every command of the period per vehicle, in arrival order (empty: none
    /// came), each to act from its [`Received::after_s`]; then physics to t_{k+1}. By default
    /// the newest acts for the whole period.
    fn actuate_timed(&mut self, commands: Vec<Vec<Received>>) -> Result<(), String> {
        self.actuate(commands.into_iter().map(|mut c| c.pop()).collect())
    }
}

/// How the tank keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pace {
    /// Wait for every vehicle (up to the deadline), then step: sim time, as fast as the
    /// slowest agent.
    Lockstep,
    /// One tick per period of wall-clock time.
    RealTime,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TankOptions {
    pub pace: Pace,
    /// How long to wait for the commands of one tick (lockstep).
    pub deadline: Duration,
    /// How long to wait for the agents at startup.
    pub startup_timeout: Duration,
    /// Lockstep: how far fleet time may run ahead of the newest heartbeat of a live shore, s
    /// (`None`: never wait for the shore). See the module docs.
    pub shore_lead_s: Option<f64>,
}

/// The default [`TankOptions::shore_lead_s`], s: two shore heartbeat periods (0.5 s each by
/// default), so an agent hears one at least every 1.5 s of fleet time — inside the shortest
/// shore-link timeout the shipped agent files use (2 s; the default is 5 s).
pub const DEFAULT_SHORE_LEAD_S: f64 = 1.0;

impl TankOptions {
    /// Lockstep with deadlines so generous (30 s a tick) that no machine is slow enough to
    /// miss one: what `shoal run --transport zenoh` and the tests use.
    pub fn lockstep() -> Self {
        Self {
            pace: Pace::Lockstep,
            deadline: Duration::from_secs(30),
            startup_timeout: Duration::from_secs(30),
            shore_lead_s: Some(DEFAULT_SHORE_LEAD_S),
        }
    }
}

/// What a run of the tank measured.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TankStats {
    pub ticks: u64,
    /// Vehicle-ticks without a command in time.
    pub missed_deadlines: u64,
    /// Commands that came after their tick was stepped (dropped).
    pub late_commands: u64,
    /// Payloads refused (malformed, wrong sender, replayed, unknown vehicle, bad report).
    pub refused: u64,
    /// Ticks on which the tank waited for a lagging shore ([`TankOptions::shore_lead_s`]).
    pub shore_waits: u64,
    /// Of those, the waits that ended at the deadline (the tank stepped on without it).
    pub shore_wait_timeouts: u64,
    /// Sensor sample put → thrust command received, per command, µs.
    pub latency_us: Vec<u32>,
    pub wall_s: f64,
}

impl TankStats {
    /// The `q`-quantile (0..=1) of the sample → command latency, µs (nearest rank).
    pub fn latency_quantile_us(&self, q: f64) -> Option<u32> {
        if self.latency_us.is_empty() {
            return None;
        }
        let mut v = self.latency_us.clone();
        v.sort_unstable();
        let rank = ((q.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize).clamp(1, v.len());
        Some(v[rank - 1])
    }

    /// Ticks per wall-clock second.
    pub fn ticks_per_s(&self) -> f64 {
        if self.wall_s > 0.0 {
            self.ticks as f64 / self.wall_s
        } else {
            0.0
        }
    }
}

/// The thrust commands of the tick being collected, filled by the thrust subscriber's callback
/// on Zenoh's receiving threads (no hop to the tank's task per command: the tank is woken once,
/// when the last vehicle answered).
struct Collector {
    inbox: Inbox,
    /// `shoal/<fleet>/tank/<vehicle>/thrust` → the vehicle's index.
    index: HashMap<String, usize>,
    pace: Pace,
    /// The tick whose commands are awaited (lockstep) and its time t_k (freshness).
    tick: u64,
    t_s: f64,
    /// Lockstep: whether the tick's commands are still awaited (false once the tank stepped:
    /// whatever comes then is late).
    open: bool,
    /// When the tick's samples were put (latency); real time: when the period began.
    sent: Instant,
    got: Vec<Option<Received>>,
    /// Real time: every command of the period, per vehicle, in arrival order.
    timed: Vec<Vec<Received>>,
    pending: usize,
    refused: u64,
    late: u64,
    latency_us: Vec<u32>,
}

impl Collector {
    /// One thrust sample. Returns whether the tick is now complete (lockstep).
    fn receive(&mut self, sample: &Sample) -> bool {
        let key = sample.key_expr().as_str();
        let bytes = sample.payload().to_bytes();
        let env = match self.inbox.receive::<ThrustCommand>(key, &bytes, self.t_s) {
            Ok(env) => env,
            Err(e) => {
                self.refused += 1;
                tracing::warn!("tank: refused a thrust command: {e}");
                return false;
            }
        };
        let Some(&i) = self.index.get(key) else {
            self.refused += 1;
            return false;
        };
        let report = match sample
            .attachment()
            .map(|a| ControlReport::decode(&a.to_bytes()))
        {
            None => None,
            Some(Ok(r)) => Some(r),
            Some(Err(e)) => {
                self.refused += 1;
                tracing::warn!("tank: {key}: {e}");
                return false;
            }
        };
        let r = Received {
            after_s: match self.pace {
                Pace::Lockstep => 0.0,
                Pace::RealTime => Instant::now()
                    .saturating_duration_since(self.sent)
                    .as_secs_f64(),
            },
            command: env.body,
            report,
        };
        match self.pace {
            Pace::Lockstep => {
                if !self.open || r.command.tick != self.tick || self.got[i].is_some() {
                    self.late += 1;
                    return false;
                }
                self.latency_us
                    .push(self.sent.elapsed().as_micros().min(u32::MAX as u128) as u32);
                self.got[i] = Some(r);
                self.pending -= 1;
                self.pending == 0
            }
            // Every command of the period, whatever tick it answers.
            Pace::RealTime => {
                self.timed[i].push(r);
                false
            }
        }
    }
}

/// What the tank heard of the shore: whether its liveliness token is up, and the fleet time
/// of its newest heartbeat — or of the tick on which its token appeared, which counts as one
/// (a shore heartbeats on fleet time, so it needs the clock to go on before its next one).
#[derive(Debug, Default)]
struct ShoreWatch {
    alive: bool,
    heartbeat_t_s: f64,
    /// The tank's time t_k (when a token appears).
    tank_t_s: f64,
}

impl ShoreWatch {
    /// Whether the tank may step to `t_s` without waiting for the shore.
    fn keeps_up(&self, t_s: f64, lead_s: f64) -> bool {
        !self.alive || t_s - self.heartbeat_t_s <= lead_s
    }

    /// A heartbeat sample: counted if it is the shore's, with a finite time.
    fn heartbeat(&mut self, sample: &Sample) {
        if let Ok(env) = decode::<Heartbeat>(&sample.payload().to_bytes())
            && env.header.sender == NodeId::shore()
        {
            self.heartbeat_at(env.header.t_s);
        }
    }

    fn heartbeat_at(&mut self, t_s: f64) {
        if t_s.is_finite() {
            self.heartbeat_t_s = self.heartbeat_t_s.max(t_s);
        }
    }

    /// The shore's token appeared (`true`) or went (`false`).
    fn token(&mut self, alive: bool) {
        self.alive = alive;
        if alive {
            self.heartbeat_t_s = self.tank_t_s;
        }
    }
}

/// A lock that a panicking holder did not leave unusable (the data are counters and slots,
/// valid after any partial update).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The tank's end of the link. See the module docs.
pub struct TankServer {
    session: Session,
    fleet: FleetId,
    vehicles: Vec<VehicleId>,
    sensors: Vec<Outbox<SensorSample>>,
    clock: Outbox<Clock>,
    collector: Arc<(Mutex<Collector>, Notify)>,
    _thrust: Subscriber<()>,
    shore: Arc<(Mutex<ShoreWatch>, Notify)>,
    _shore_heartbeat: Subscriber<()>,
    _shore_alive: Subscriber<()>,
    /// Each vehicle's thrust key, declared: the subscriber is a wildcard ([`declare_keys`]).
    _thrust_keys: Vec<KeyExpr<'static>>,
    options: TankOptions,
}

impl TankServer {
    /// Declares the thrust subscriber, the clock and one sensors publisher per vehicle.
    pub async fn declare(
        session: &Session,
        fleet: &FleetId,
        vehicles: &[VehicleId],
        options: TankOptions,
    ) -> Result<Self, LinkError> {
        let index = vehicles
            .iter()
            .enumerate()
            .map(|(i, v)| (Key::tank(fleet, v, TankTopic::Thrust).to_string(), i))
            .collect();
        let collector = Arc::new((
            Mutex::new(Collector {
                inbox: Inbox::new(fleet.clone()).with_roster(vehicles.iter().cloned()),
                index,
                pace: options.pace,
                tick: 0,
                t_s: 0.0,
                open: false,
                sent: Instant::now(),
                got: vec![None; vehicles.len()],
                timed: vec![Vec::new(); vehicles.len()],
                pending: vehicles.len(),
                refused: 0,
                late: 0,
                latency_us: Vec::new(),
            }),
            Notify::new(),
        ));
        let thrust_keys = declare_keys(
            session,
            vehicles
                .iter()
                .map(|v| Key::tank(fleet, v, TankTopic::Thrust)),
        )
        .await?;
        let pattern = keys::every_tank_vehicle(fleet, TankTopic::Thrust);
        let c = collector.clone();
        let thrust = session
            .declare_subscriber(pattern.clone())
            .callback(move |sample| {
                let (collector, complete) = &*c;
                if lock(collector).receive(&sample) {
                    complete.notify_one();
                }
            })
            .await
            .map_err(|e| LinkError::zenoh(format!("subscribing to `{pattern}`"), e))?;
        let mut sensors = Vec::new();
        for v in vehicles {
            let key = Key::tank(fleet, v, TankTopic::Sensors);
            sensors.push(Outbox::declare(session, &key, NodeId::tank(), Qos::Lockstep).await?);
        }
        let clock =
            Outbox::declare(session, &Key::clock(fleet), NodeId::tank(), Qos::Lockstep).await?;
        let shore = Arc::new((Mutex::new(ShoreWatch::default()), Notify::new()));
        let hb = Key::shore(fleet, ShoreTopic::Heartbeat).to_string();
        let s = shore.clone();
        let shore_heartbeat = session
            .declare_subscriber(hb.clone())
            .callback(move |sample| {
                lock(&s.0).heartbeat(&sample);
                s.1.notify_one();
            })
            .await
            .map_err(|e| LinkError::zenoh(format!("subscribing to `{hb}`"), e))?;
        let sa = Key::shore(fleet, ShoreTopic::Alive).to_string();
        let s = shore.clone();
        let shore_alive = session
            .liveliness()
            .declare_subscriber(sa.clone())
            .history(true)
            .callback(move |sample| {
                lock(&s.0).token(sample.kind() == SampleKind::Put);
                s.1.notify_one();
            })
            .await
            .map_err(|e| LinkError::zenoh(format!("liveliness subscriber on `{sa}`"), e))?;
        Ok(Self {
            session: session.clone(),
            fleet: fleet.clone(),
            vehicles: vehicles.to_vec(),
            sensors,
            clock,
            collector,
            _thrust: thrust,
            shore,
            _shore_heartbeat: shore_heartbeat,
            _shore_alive: shore_alive,
            _thrust_keys: thrust_keys,
            options,
        })
    }

    pub fn vehicles(&self) -> &[VehicleId] {
        &self.vehicles
    }

    /// The fleet time of the newest heartbeat heard from a live shore (its token's appearance
    /// counts as one); `None` while no shore's token is up.
    pub fn shore_heartbeat_s(&self) -> Option<f64> {
        let w = lock(&self.shore.0);
        w.alive.then_some(w.heartbeat_t_s)
    }

    /// Waits for every vehicle's liveliness token and for a subscriber on every `sensors` key,
    /// at most [`TankOptions::startup_timeout`] in all.
    pub async fn wait_for_agents(&self) -> Result<(), LinkError> {
        let t = self.options.startup_timeout;
        let start = Instant::now();
        let alive: Vec<String> = self
            .vehicles
            .iter()
            .map(|v| Key::vehicle(&self.fleet, v, VehicleTopic::Alive).to_string())
            .collect();
        let pattern = keys::every_vehicle(&self.fleet, VehicleTopic::Alive);
        wait_alive(&self.session, &pattern, &alive, t).await?;
        for s in &self.sensors {
            let left = t.saturating_sub(start.elapsed());
            s.wait_matched(left).await?;
        }
        Ok(())
    }

    /// Real time: every command of the period; the lists start empty again, for the period
    /// that begins at `next` (what the next commands' [`Received::after_s`] count from).
    fn take_timed(&self, next: Instant) -> Vec<Vec<Received>> {
        let mut c = lock(&self.collector.0);
        c.sent = next;
        let n = c.timed.len();
        std::mem::replace(&mut c.timed, vec![Vec::new(); n])
    }

    /// The commands collected so far; the slots start empty again.
    fn take(&self) -> Vec<Option<Received>> {
        let mut c = lock(&self.collector.0);
        c.open = false;
        let n = c.got.len();
        std::mem::replace(&mut c.got, vec![None; n])
    }

    /// Lockstep: before stepping to `t_s`, waits (at most the deadline) until a live shore's
    /// newest heartbeat is no more than `lead_s` behind it.
    async fn wait_for_shore(&self, t_s: f64, lead_s: f64, stats: &mut TankStats) {
        let (watch, heard) = &*self.shore;
        {
            let mut w = lock(watch);
            w.tank_t_s = t_s;
            if w.keeps_up(t_s, lead_s) {
                return;
            }
        }
        stats.shore_waits += 1;
        let deadline = tokio::time::Instant::now() + self.options.deadline;
        // A stale wake-up (a permit of an earlier heartbeat) only means one more look.
        while !lock(watch).keeps_up(t_s, lead_s) {
            if tokio::time::timeout_at(deadline, heard.notified())
                .await
                .is_err()
            {
                stats.shore_wait_timeouts += 1;
                return;
            }
        }
    }

    /// Runs `world` to its end; `progress(tick)` after every tick.
    pub async fn run<W: World>(
        &mut self,
        world: &mut W,
        mut progress: impl FnMut(u64),
    ) -> Result<TankStats, LinkError> {
        let n = self.vehicles.len();
        let mut stats = TankStats::default();
        let start = Instant::now();
        let period = Duration::from_secs_f64(world.period_s());
        let complete = &self.collector.1;
        {
            // A shore already up counts from the world's start.
            let mut w = lock(&self.shore.0);
            w.tank_t_s = world.time_s();
            w.heartbeat_t_s = w.heartbeat_t_s.max(w.tank_t_s);
        }
        while !world.is_done() {
            let (k, t) = (world.tick(), world.time_s());
            self.clock
                .put(
                    t,
                    &Clock {
                        tick: k,
                        t_s: t,
                        dt_s: world.period_s(),
                        lockstep: self.options.pace == Pace::Lockstep,
                    },
                )
                .await?;
            let samples = world.sense();
            if samples.len() != n {
                return Err(LinkError::World(format!(
                    "sense gave {} samples for {n} vehicles",
                    samples.len()
                )));
            }
            let sent = Instant::now();
            {
                let mut c = lock(&self.collector.0);
                c.tick = k;
                c.t_s = t;
                if self.options.pace == Pace::Lockstep || stats.ticks == 0 {
                    // Real time: the period's start, set by `take_timed` at the last tick.
                    c.sent = sent;
                }
                if self.options.pace == Pace::Lockstep {
                    // No command of tick k can be in before its sample is out.
                    c.open = true;
                    c.pending = n;
                }
            }
            for (out, s) in self.sensors.iter_mut().zip(&samples) {
                out.put(t, s).await?;
            }
            let got = match self.options.pace {
                Pace::Lockstep => {
                    let deadline = tokio::time::Instant::from_std(sent + self.options.deadline);
                    // A stale wake-up (a permit of an earlier tick) only means one more look.
                    while lock(&self.collector.0).pending > 0 {
                        if tokio::time::timeout_at(deadline, complete.notified())
                            .await
                            .is_err()
                        {
                            break;
                        }
                    }
                    self.take()
                }
                Pace::RealTime => {
                    let deadline = start + period.mul_f64((stats.ticks + 1) as f64);
                    tokio::time::sleep_until(deadline.into()).await;
                    let timed = self.take_timed(deadline);
                    stats.missed_deadlines += timed.iter().filter(|c| c.is_empty()).count() as u64;
                    world.actuate_timed(timed).map_err(LinkError::World)?;
                    Vec::new()
                }
            };
            // A vehicle without a command this tick gets `None`: the world holds its last one
            // until its actuators' command watchdog zeroes it (no command, no thrust).
            if self.options.pace == Pace::Lockstep {
                stats.missed_deadlines += got.iter().filter(|g| g.is_none()).count() as u64;
                world.actuate(got).map_err(LinkError::World)?;
            }
            stats.ticks += 1;
            progress(world.tick());
            if let (Pace::Lockstep, Some(lead)) = (self.options.pace, self.options.shore_lead_s) {
                self.wait_for_shore(world.time_s(), lead, &mut stats).await;
            }
        }
        stats.wall_s = start.elapsed().as_secs_f64();
        let mut c = lock(&self.collector.0);
        stats.refused = std::mem::take(&mut c.refused);
        stats.late_commands = std::mem::take(&mut c.late);
        stats.latency_us = std::mem::take(&mut c.latency_us);
        Ok(stats)
    }
}

/// The agent's side of the tank link without its sample subscriber: the thrust publisher and
/// the checks every sample passes. [`TankLink`] pulls samples through it;
/// [`crate::AgentNode::declare_on_tank`] calls it from the samples' callback.
pub(crate) struct TankPort {
    sensors_key: String,
    thrust: Outbox<ThrustCommand>,
    inbox: Inbox,
    clock: ClockGuard,
}

impl TankPort {
    pub(crate) async fn declare(
        session: &Session,
        fleet: &FleetId,
        vehicle: &VehicleId,
    ) -> Result<Self, LinkError> {
        let thrust = Outbox::declare(
            session,
            &Key::tank(fleet, vehicle, TankTopic::Thrust),
            NodeId::from(vehicle),
            Qos::Lockstep,
        )
        .await?;
        Ok(Self {
            sensors_key: Key::tank(fleet, vehicle, TankTopic::Sensors).to_string(),
            thrust,
            inbox: Inbox::new(fleet.clone()).with_roster([vehicle.clone()]),
            clock: ClockGuard::new(),
        })
    }

    pub(crate) fn sensors_key(&self) -> &str {
        &self.sensors_key
    }

    pub(crate) fn thrust_key(&self) -> &str {
        self.thrust.key()
    }

    /// A received sample, checked: sender `tank`, increasing sequence numbers, and the
    /// samples are the lockstep clock: forward only, by plausible steps. A new tank run is a
    /// new session of the tank's (`boot`): its samples count from 1 on their own.
    pub(crate) fn check(&mut self, sample: &Sample) -> Result<SensorSample, String> {
        let env = self
            .inbox
            .receive::<SensorSample>(
                sample.key_expr().as_str(),
                &sample.payload().to_bytes(),
                0.0,
            )
            .map_err(|e| e.to_string())?;
        self.clock
            .accept(env.header.boot, env.body.tick, env.body.t_s)?;
        Ok(env.body)
    }

    /// Sends a command (stamped with its sample's time) with its control report, now.
    pub(crate) fn send_command(
        &mut self,
        command: &ThrustCommand,
        report: Option<&ControlReport>,
    ) -> Result<(), LinkError> {
        self.thrust
            .send(command.t_s, command, report.map(ControlReport::encode))?;
        Ok(())
    }

    /// A control step's command and report, now.
    pub(crate) fn send(&mut self, step: &shoal_agent::Step) -> Result<(), LinkError> {
        self.send_command(&step.command, Some(&step.output.report()))
    }

    pub(crate) fn is_matched(&self) -> Result<bool, LinkError> {
        self.thrust.is_matched_now()
    }

    pub(crate) async fn matching_listener(
        &self,
    ) -> Result<
        zenoh::matching::MatchingListener<FifoChannelHandler<zenoh::matching::MatchingStatus>>,
        LinkError,
    > {
        self.thrust.matching_listener().await
    }
}

/// The agent's end of the link: its vehicle's samples in, commands out.
pub struct TankLink {
    sensors: Subscriber<FifoChannelHandler<Sample>>,
    port: TankPort,
    matched: bool,
    match_timeout: Duration,
    /// Samples refused so far.
    pub refused: u64,
}

impl TankLink {
    /// Subscribes to `vehicle`'s samples and declares its thrust publisher. The first
    /// [`TankLink::send`] waits up to `match_timeout` for the tank's subscriber.
    pub async fn declare(
        session: &Session,
        fleet: &FleetId,
        vehicle: &VehicleId,
        match_timeout: Duration,
    ) -> Result<Self, LinkError> {
        let port = TankPort::declare(session, fleet, vehicle).await?;
        let key = port.sensors_key().to_owned();
        let sensors = session
            .declare_subscriber(key.clone())
            .await
            .map_err(|e| LinkError::zenoh(format!("subscribing to `{key}`"), e))?;
        Ok(Self {
            sensors,
            port,
            matched: false,
            match_timeout,
            refused: 0,
        })
    }

    /// The next valid sample; `None` when the subscriber closed. Refused payloads are logged
    /// and skipped.
    pub async fn next_sample(&mut self) -> Result<Option<SensorSample>, LinkError> {
        loop {
            let Ok(sample) = self.sensors.recv_async().await else {
                return Ok(None);
            };
            match self.port.check(&sample) {
                Ok(s) => return Ok(Some(s)),
                Err(e) => {
                    self.refused += 1;
                    tracing::warn!("agent: refused a sensor sample: {e}");
                }
            }
        }
    }

    /// Sends a command (stamped with its sample's time) with its control report.
    pub async fn send(
        &mut self,
        command: &ThrustCommand,
        report: Option<&ControlReport>,
    ) -> Result<(), LinkError> {
        if !self.matched {
            self.port.thrust.wait_matched(self.match_timeout).await?;
            self.matched = true;
        }
        self.port.send_command(command, report)
    }
}

impl shoal_agent::hal::Hardware for TankLink {
    async fn next_sample(&mut self) -> Result<Option<SensorSample>, shoal_agent::hal::HalError> {
        TankLink::next_sample(self)
            .await
            .map_err(|e| shoal_agent::hal::HalError(e.to_string()))
    }

    async fn actuate(
        &mut self,
        step: &shoal_agent::Step,
    ) -> Result<(), shoal_agent::hal::HalError> {
        self.send(&step.command, Some(&step.output.report()))
            .await
            .map_err(|e| shoal_agent::hal::HalError(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::ShoreWatch;

    #[test]
    fn the_tank_waits_for_a_live_shore_only_and_a_new_token_counts_as_a_heartbeat() {
        let lead = 1.0;
        let mut w = ShoreWatch::default();
        // No shore: never waited for.
        assert!(w.keeps_up(50.0, lead));
        // A shore appears at t = 10 s: counts from then.
        w.tank_t_s = 10.0;
        w.token(true);
        assert!(w.keeps_up(11.0, lead));
        assert!(!w.keeps_up(11.18, lead));
        // Its heartbeats move it on; an older or non-finite one does not move it back.
        w.heartbeat_at(10.5);
        assert!(w.keeps_up(11.5, lead));
        w.heartbeat_at(9.0);
        w.heartbeat_at(f64::NAN);
        assert!(w.keeps_up(11.5, lead) && !w.keeps_up(11.6, lead));
        // Gone: not waited for, however far behind it was.
        w.token(false);
        assert!(w.keeps_up(100.0, lead));
        // Back (a restart) at t = 100 s: counts from then, not from its old heartbeats.
        w.tank_t_s = 100.0;
        w.token(true);
        assert!(w.keeps_up(101.0, lead) && !w.keeps_up(101.2, lead));
    }
}

//! The shore's Zenoh shell: it owns the session, the recorder and the timers, and feeds the
//! sans-I/O [`Shore`].
//!
//! Keys (see `shoal_msgs::keys` and `docs/protocol.md`):
//! - subscriber on `shoal/<fleet>/**`: every sample of the fleet, recorded to MCAP and given to
//!   the core (state, telemetry, failsafe transitions; the clock sets fleet time); without
//!   [`NodeOptions::tank_link`], on `shoal/<fleet>/*/*` and `shoal/<fleet>/clock` instead: not
//!   the tank's sensor samples and thrust commands;
//! - liveliness subscriber (with history) on `shoal/<fleet>/*/alive`: discovery and loss;
//! - queries on `shoal/<fleet>/<vehicle>/path` with a `path_assignment` payload, replies
//!   recorded and given to the core;
//! - queries on `shoal/<fleet>/<vehicle>/cmd` with an operator's `command` ([`Controls`]);
//! - publisher of `shoal/<fleet>/shore/heartbeat` (QoS as `docs/protocol.md` §6 says);
//! - the liveliness token `shoal/<fleet>/shore/alive`, declared once everything else is.
//!
//! **Nothing is dropped.** Zenoh callbacks only push into an unbounded channel (they never
//! block Zenoh's receive path and never discard); the main loop writes every item to the MCAP
//! file before the core sees it, and a write error stops the shore rather than skipping a
//! message.
//!
//! **Flushes.** The MCAP file's current chunk is closed every [`NodeOptions::flush`] of wall-clock
//! time, on the timer when idle and after any item when busy, so a killed shore's file is
//! readable up to the last second ([`crate::record::read_partial`]).
//!
//! **Journal.** With [`NodeOptions::journal`], every [`Action::Journal`] is written to that
//! file (atomically) before the actions after it are carried out; [`start`] decides from an
//! existing journal whether the shore resumes, starts afresh or has nothing to do.
//!
//! **Fleet time.** With [`ClockSource::Tank`] (lockstep and simulated real time) fleet time is
//! the `t_s` of the tank's last `clock` message; until the first one arrives, events are held
//! back, so the shore's clock starts with the tank's. With [`ClockSource::Wall`] (a real
//! deployment) it is Unix time, as the agents' real-time timing uses.

use std::collections::VecDeque;
use std::future::Future;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use shoal_msgs::keys::whole_fleet;
use shoal_msgs::{Clock, Key, ShoreTopic, VehicleId, VehicleTopic, decode};
use tokio::sync::mpsc;
use zenoh::Session;
use zenoh::bytes::Encoding;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::SampleKind;

use crate::error::ShoreError;
use crate::journal::{self, Journal};
use crate::mission::Mission;
use crate::record::{Recorder, fleet_ns};
use crate::shore::{Action, Event, FleetRow, Level, Report, Shore, Summary, Target, What};
use shoal_msgs::CommandKind;

/// Where fleet time comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockSource {
    /// The tank's `shoal/<fleet>/clock` (simulation, lockstep or real-time pace).
    Tank,
    /// Unix time (a real deployment; every node NTP-synchronised).
    Wall,
}

/// The shell's settings.
#[derive(Debug, Clone)]
pub struct NodeOptions {
    pub clock: ClockSource,
    /// The MCAP file.
    pub record: PathBuf,
    /// Never overwrite `record`: if it exists, write the first free numbered name beside it
    /// (`shore-m.1.mcap`, …; see [`Recorder::create_new`]). Off: truncate it.
    pub keep_existing_record: bool,
    /// The journal file every [`Action::Journal`] is written to (none: no journal).
    pub journal: Option<PathBuf>,
    /// Wall-clock period of the timer tick.
    pub tick: Duration,
    /// Wall-clock period of MCAP flushes (a file cut short is readable up to the last one).
    pub flush: Duration,
    /// Fleet time before the first clock message ([`ClockSource::Tank`] only). `None`: events
    /// wait for the clock. `Some(0.0)`: a lockstep tank that does not tick before every path is
    /// acknowledged (`shoal run --transport zenoh`), so the shore must plan at t = 0.
    pub initial_fleet_t_s: Option<f64>,
    /// Also receive (and record) the tank link, `shoal/<fleet>/tank/**`: every sensor sample
    /// and thrust command of a simulated fleet. On for `shoal shore`; `shoal run --transport
    /// zenoh` turns it off (its `--out` files hold every sample): in lockstep that copy of
    /// each tick's traffic to the shore halved the fleet's ticks per second
    /// (docs/performance.md, "Lockstep over Zenoh").
    pub tank_link: bool,
    /// [`ClockSource::Tank`]: with no clock message for this long (wall time), report
    /// [`What::ClockStopped`] (an alarm: fleet time and the mission stand still — is the tank
    /// running?); [`What::ClockResumed`] when it comes back. `None`: never.
    pub clock_timeout: Option<Duration>,
}

impl NodeOptions {
    pub fn new(record: PathBuf) -> Self {
        Self {
            clock: ClockSource::Tank,
            record,
            keep_existing_record: false,
            journal: None,
            tick: Duration::from_millis(20),
            flush: Duration::from_secs(1),
            initial_fleet_t_s: None,
            tank_link: true,
            clock_timeout: Some(Duration::from_secs(30)),
        }
    }
}

/// The operator's side of a running shore: commands in, the fleet at a glance out.
#[derive(Debug, Default)]
pub struct Controls {
    /// Operator commands (the shore's command input, the console), carried out as they come.
    pub commands: Option<mpsc::UnboundedReceiver<(Target, CommandKind)>>,
    /// The fleet table, updated at most every [`Controls::view_period`] while events come.
    pub view: Option<tokio::sync::watch::Sender<FleetView>>,
    pub view_period: Duration,
}

/// What an operator sees: the fleet table at a fleet time.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct FleetView {
    /// Fleet time, s (`None` before the clock started).
    pub t_s: Option<f64>,
    pub mission: String,
    pub start_epoch_s: Option<f64>,
    pub finished: bool,
    pub vehicles: Vec<FleetRow>,
}

impl FleetView {
    pub fn of(shore: &Shore, t_s: Option<f64>) -> Self {
        Self {
            t_s,
            mission: shore.mission().id.to_string(),
            start_epoch_s: shore.start_epoch_s(),
            finished: shore.is_finished(),
            vehicles: shore.fleet_table(),
        }
    }
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct NodeRun {
    /// The summary, if the mission ended (not if the shore was stopped first).
    pub summary: Option<Summary>,
    /// The summary as it stood at the end, in any case.
    pub last: Summary,
    /// Samples, liveliness changes and replies received.
    pub received: u64,
    /// Messages written to the MCAP file (received ones plus the queries sent).
    pub recorded: u64,
    pub queries: u64,
    /// The MCAP file written (the requested one, or the next free name beside it; the requested
    /// one, unwritten, for a shore that was finished already).
    pub record: PathBuf,
}

/// How a shore with a journal starts ([`start`]).
#[derive(Debug)]
pub enum Start {
    /// No journal yet (or `fresh`): plan the mission. `set_aside`: where an earlier journal
    /// was moved.
    Fresh {
        shore: Box<Shore>,
        set_aside: Option<PathBuf>,
    },
    /// Carry on from the journal.
    Resume { shore: Box<Shore>, journal: PathBuf },
    /// The journal's mission is already over: its summary.
    Finished { summary: Summary, journal: PathBuf },
}

/// Reads the journal `path` of `mission` and says how to start: resume it, or report that its
/// mission is already finished; a journal of another mission (or one that cannot be read) is
/// an error naming the files. `fresh`: set any journal aside (renamed, never deleted) and
/// plan the mission from the start.
pub fn start(mission: Mission, path: &Path, fresh: bool) -> Result<Start, ShoreError> {
    if fresh {
        let set_aside = if path.exists() {
            Some(journal::set_aside(path)?)
        } else {
            None
        };
        return Ok(Start::Fresh {
            shore: Box::new(Shore::new(mission)),
            set_aside,
        });
    }
    let Some(j) = Journal::load(path)? else {
        return Ok(Start::Fresh {
            shore: Box::new(Shore::new(mission)),
            set_aside: None,
        });
    };
    let shore = Shore::resume(mission, &j)?;
    Ok(match j.finished {
        Some(summary) => Start::Finished {
            summary,
            journal: path.to_path_buf(),
        },
        None => Start::Resume {
            shore: Box::new(shore),
            journal: path.to_path_buf(),
        },
    })
}

enum Item {
    Sample {
        key: String,
        payload: Vec<u8>,
        wall_ns: u64,
    },
    Alive {
        key: String,
        alive: bool,
        wall_ns: u64,
    },
    Reply {
        vehicle: VehicleId,
        seq: u64,
        key: String,
        reply: Result<Vec<u8>, String>,
        wall_ns: u64,
        command: bool,
    },
}

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos().min(u128::from(u64::MAX)) as u64)
}

fn wall_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

fn link(what: &str, e: impl std::fmt::Display) -> ShoreError {
    ShoreError::Link(format!("{what}: {e}"))
}

/// Runs a new shore for `mission` on `session` until the mission ends or `shutdown`
/// completes. `on_report` sees every report as it is made.
pub async fn run(
    session: &Session,
    mission: Mission,
    options: NodeOptions,
    on_report: impl FnMut(&Report),
    shutdown: impl Future<Output = ()>,
) -> Result<NodeRun, ShoreError> {
    run_shore(session, Shore::new(mission), options, on_report, shutdown).await
}

/// [`run`] with a shore made by the caller (e.g. [`Shore::resume`] through [`start`]).
pub async fn run_shore(
    session: &Session,
    shore: Shore,
    options: NodeOptions,
    on_report: impl FnMut(&Report),
    shutdown: impl Future<Output = ()>,
) -> Result<NodeRun, ShoreError> {
    let controls = Controls::default();
    run_controlled(session, shore, options, controls, on_report, shutdown).await
}

/// [`run_shore`] with an operator: commands from `controls.commands`, the fleet table to
/// `controls.view`.
pub async fn run_controlled(
    session: &Session,
    mut shore: Shore,
    options: NodeOptions,
    mut controls: Controls,
    mut on_report: impl FnMut(&Report),
    shutdown: impl Future<Output = ()>,
) -> Result<NodeRun, ShoreError> {
    let fleet = shore.mission().fleet.clone();
    let query_timeout = Duration::from_secs_f64(shore.mission().assignment.query_timeout_s);
    let clock_key = Key::clock(&fleet).to_string();
    if shore.is_finished() {
        // Resumed from a finished mission's journal: nothing to run, nothing recorded.
        let last = shore.summary();
        return Ok(NodeRun {
            summary: Some(last.clone()),
            last,
            received: 0,
            recorded: 0,
            queries: 0,
            record: options.record,
        });
    }
    let (mut recorder, record) = if options.keep_existing_record {
        Recorder::create_new(&options.record)
    } else {
        Recorder::create(&options.record).map(|r| (r, options.record.clone()))
    }
    .map_err(|e| ShoreError::Record {
        file: options.record.clone(),
        message: e.to_string(),
    })?;
    let record_err = |e: mcap::McapError| ShoreError::Record {
        file: record.clone(),
        message: e.to_string(),
    };
    if record != options.record {
        shore.note(
            Level::Info,
            What::RecordRenamed {
                requested: options.record.clone(),
                file: record.clone(),
            },
            format!(
                "{} exists and is kept; recording to {}",
                options.record.display(),
                record.display()
            ),
        );
    }
    shore.recording(record.clone());

    let (tx, mut rx) = mpsc::unbounded_channel::<Item>();
    let keys = if options.tank_link {
        vec![whole_fleet(&fleet)]
    } else {
        vec![format!("shoal/{fleet}/*/*"), Key::clock(&fleet).to_string()]
    };
    let mut _samples = Vec::new();
    for key in keys {
        let t = tx.clone();
        let sub = session
            .declare_subscriber(key.clone())
            .callback(move |s| {
                let _ = t.send(Item::Sample {
                    key: s.key_expr().as_str().to_owned(),
                    payload: s.payload().to_bytes().into_owned(),
                    wall_ns: wall_ns(),
                });
            })
            .await
            .map_err(|e| link(&format!("subscribing to `{key}`"), e))?;
        _samples.push(sub);
    }
    let alive_key = shore.liveliness_key();
    let t = tx.clone();
    let _alive = session
        .liveliness()
        .declare_subscriber(alive_key.clone())
        .history(true)
        .callback(move |s| {
            let _ = t.send(Item::Alive {
                key: s.key_expr().as_str().to_owned(),
                alive: s.kind() == SampleKind::Put,
                wall_ns: wall_ns(),
            });
        })
        .await
        .map_err(|e| link(&format!("liveliness subscriber on `{alive_key}`"), e))?;
    let hb_key = Key::shore(&fleet, ShoreTopic::Heartbeat).to_string();
    let heartbeat = session
        .declare_publisher(hb_key.clone())
        .encoding(Encoding::APPLICATION_JSON)
        // docs/protocol.md §6: a late heartbeat is worthless, a lost one shows as a timeout.
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::InteractiveHigh)
        .express(true)
        .await
        .map_err(|e| link(&format!("declaring the publisher of `{hb_key}`"), e))?;
    let token_key = Key::shore(&fleet, ShoreTopic::Alive).to_string();
    let _token = session
        .liveliness()
        .declare_token(token_key.clone())
        .await
        .map_err(|e| link(&format!("declaring the liveliness token `{token_key}`"), e))?;

    let mut fleet_t: Option<f64> = match options.clock {
        ClockSource::Tank => options.initial_fleet_t_s,
        ClockSource::Wall => Some(wall_s()),
    };
    let mut clock = shoal_msgs::ClockGuard::new();
    // Events that came before the first clock message (tank time only).
    let mut held: VecDeque<Event> = VecDeque::new();
    let mut received = 0u64;
    let mut queries = 0u64;
    let mut summary = None;
    let mut ticker = tokio::time::interval(options.tick);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut last_flush = Instant::now();
    let mut last_view: Option<Instant> = None;
    let mut commands = controls.commands.take();
    // The wall time of the last clock message (the start, before the first), and whether its
    // silence was reported.
    let mut last_clock = Instant::now();
    let mut clock_stopped = false;
    tokio::pin!(shutdown);

    'run: loop {
        let mut events: Vec<Event> = Vec::new();
        tokio::select! {
            biased;
            () = &mut shutdown => break 'run,
            c = async { commands.as_mut()?.recv().await }, if commands.is_some() => match c {
                Some((target, command)) => events.push(Event::Operator { target, command }),
                // The input closed (stdin at its end): no more commands, the mission goes on.
                None => commands = None,
            },
            item = rx.recv() => {
                let Some(item) = item else { break 'run };
                received += 1;
                let now_ns = fleet_t.map_or(0, fleet_ns);
                match item {
                    Item::Sample { key, payload, wall_ns } => {
                        recorder.record(&key, &payload, wall_ns, now_ns).map_err(record_err)?;
                        if options.clock == ClockSource::Tank
                            && key == clock_key
                            && let Ok(env) = decode::<Clock>(&payload)
                        {
                            // Only the tank's, only forward, by plausible steps (a forged
                            // clock leaping ahead would make every vehicle look lost).
                            let accepted = if env.header.sender.as_str() != shoal_msgs::TANK {
                                Err(format!("sent by `{}`, not the tank", env.header.sender))
                            } else {
                                clock.accept(env.header.boot, env.body.tick, env.body.t_s)
                            };
                            match accepted {
                                Ok(t) => {
                                    fleet_t = Some(fleet_t.map_or(t, |f| f.max(t)));
                                    last_clock = Instant::now();
                                    if std::mem::take(&mut clock_stopped) {
                                        on_report(&Report {
                                            t_s: t,
                                            level: Level::Info,
                                            vehicle: None,
                                            what: What::ClockResumed,
                                            detail: format!("the tank's clock is back at t = {t:.2} s"),
                                        });
                                    }
                                }
                                Err(why) => tracing::warn!("shore: refused a clock message: {why}"),
                            }
                        }
                        events.push(Event::Sample { key, payload });
                    }
                    Item::Alive { key, alive, wall_ns } => {
                        recorder.record_liveliness(&key, alive, wall_ns, now_ns).map_err(record_err)?;
                        if let Ok(Key::Vehicle { vehicle, topic: VehicleTopic::Alive, .. }) = Key::parse(&key) {
                            events.push(Event::Alive { vehicle, alive });
                        }
                    }
                    Item::Reply { vehicle, seq, key, reply, wall_ns, command } => {
                        if let Ok(bytes) = &reply {
                            recorder.record(&key, bytes, wall_ns, now_ns).map_err(record_err)?;
                        }
                        events.push(if command {
                            Event::CommandReply { vehicle, seq, reply }
                        } else {
                            Event::Reply { vehicle, seq, reply }
                        });
                    }
                }
            }
            _ = ticker.tick() => {
                if options.clock == ClockSource::Wall {
                    fleet_t = Some(wall_s());
                }
                if options.clock == ClockSource::Tank
                    && !clock_stopped
                    && let Some(limit) = options.clock_timeout
                    && last_clock.elapsed() >= limit
                {
                    clock_stopped = true;
                    on_report(&clock_stopped_report(fleet_t, &clock_key, last_clock.elapsed()));
                }
                events.push(Event::Tick);
            }
        }
        // Here, not in the timer's branch only: under steady traffic `biased` would starve it.
        if last_flush.elapsed() >= options.flush {
            recorder.flush().map_err(record_err)?;
            last_flush = Instant::now();
        }
        let Some(now) = fleet_t else {
            held.extend(events.into_iter().filter(|e| *e != Event::Tick));
            continue;
        };
        if options.clock == ClockSource::Wall {
            fleet_t = Some(wall_s());
        }
        let pending: Vec<Event> = held.drain(..).chain(events).collect();
        for event in pending {
            for action in shore.handle(event, now) {
                let command = matches!(action, Action::Command { .. });
                match action {
                    Action::Query {
                        vehicle,
                        key,
                        seq,
                        payload,
                    }
                    | Action::Command {
                        vehicle,
                        key,
                        seq,
                        payload,
                    } => {
                        queries += 1;
                        recorder
                            .record(&key, &payload, wall_ns(), fleet_ns(now))
                            .map_err(record_err)?;
                        let session = session.clone();
                        let tx = tx.clone();
                        tokio::spawn(async move {
                            let reply = query(&session, &key, payload, query_timeout).await;
                            let _ = tx.send(Item::Reply {
                                vehicle,
                                seq,
                                key,
                                reply,
                                wall_ns: wall_ns(),
                                command,
                            });
                        });
                    }
                    Action::Publish { key, payload } => {
                        debug_assert_eq!(key, hb_key);
                        heartbeat
                            .put(payload)
                            .await
                            .map_err(|e| link(&format!("putting on `{key}`"), e))?;
                    }
                    Action::Report(r) => on_report(&r),
                    Action::Journal(j) => {
                        if let Some(path) = &options.journal {
                            j.write(path)?;
                        }
                    }
                    Action::Finished(s) => {
                        summary = Some(s);
                        if let Some(view) = &controls.view {
                            view.send_replace(FleetView::of(&shore, Some(now)));
                        }
                        break 'run;
                    }
                }
            }
        }
        if let Some(view) = &controls.view
            && last_view.is_none_or(|t| t.elapsed() >= controls.view_period)
        {
            view.send_replace(FleetView::of(&shore, Some(now)));
            last_view = Some(Instant::now());
        }
    }
    // Whatever is already queued was received: record it too.
    while let Ok(item) = rx.try_recv() {
        received += 1;
        let now_ns = fleet_t.map_or(0, fleet_ns);
        match item {
            Item::Sample {
                key,
                payload,
                wall_ns,
            } => recorder.record(&key, &payload, wall_ns, now_ns),
            Item::Alive {
                key,
                alive,
                wall_ns,
            } => recorder.record_liveliness(&key, alive, wall_ns, now_ns),
            Item::Reply {
                key,
                reply: Ok(bytes),
                wall_ns,
                ..
            } => recorder.record(&key, &bytes, wall_ns, now_ns),
            Item::Reply { .. } => Ok(()),
        }
        .map_err(record_err)?;
    }
    let last = shore.summary();
    let (recorded, _) = recorder.finish().map_err(record_err)?;
    Ok(NodeRun {
        summary,
        last,
        received,
        recorded,
        queries,
        record,
    })
}

/// One query: the first reply's payload, or why there was none.
async fn query(
    session: &Session,
    key: &str,
    payload: Vec<u8>,
    timeout: Duration,
) -> Result<Vec<u8>, String> {
    let replies = session
        .get(key)
        .payload(payload)
        .encoding(Encoding::APPLICATION_JSON)
        // docs/protocol.md §6: a path assignment must arrive; it is rare and not urgent.
        .congestion_control(CongestionControl::Block)
        .priority(Priority::InteractiveLow)
        .timeout(timeout)
        .await
        .map_err(|e| format!("query on `{key}`: {e}"))?;
    match replies.recv_async().await {
        Ok(reply) => match reply.result() {
            Ok(sample) => Ok(sample.payload().to_bytes().into_owned()),
            Err(e) => Err(format!(
                "error reply on `{key}`: {}",
                String::from_utf8_lossy(&e.payload().to_bytes())
            )),
        },
        Err(_) => Err(format!(
            "no reply on `{key}` within {:.1} s",
            timeout.as_secs_f64()
        )),
    }
}

/// The alarm of a tank clock silent for `silent` (before its first message: `fleet_t` is
/// `None`).
fn clock_stopped_report(fleet_t: Option<f64>, clock_key: &str, silent: Duration) -> Report {
    let silent_s = silent.as_secs_f64();
    let detail = match fleet_t {
        None => format!(
            "no clock on `{clock_key}` for {silent_s:.0} s since the shore started: fleet time has not begun (is `shoal tank` running, on this fleet and router?)"
        ),
        Some(t) => format!(
            "no clock on `{clock_key}` for {silent_s:.0} s: fleet time stands at t = {t:.2} s and so does the mission (has the tank stopped?)"
        ),
    };
    Report {
        t_s: fleet_t.unwrap_or(0.0),
        level: Level::Alarm,
        vehicle: None,
        what: What::ClockStopped { silent_s },
        detail,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A peer session that listens nowhere and looks for nobody: its own publications reach
    /// its own subscribers, nothing leaves the process.
    async fn lone_session() -> Session {
        let mut c = zenoh::Config::default();
        for (k, v) in [
            ("mode", "\"peer\""),
            ("listen/endpoints", "[]"),
            ("connect/endpoints", "[]"),
            ("scouting/multicast/enabled", "false"),
            ("scouting/gossip/enabled", "false"),
            ("adminspace/enabled", "false"),
        ] {
            c.insert_json5(k, v).unwrap();
        }
        zenoh::open(c).await.unwrap()
    }

    /// Polls `file` (bounded) until its flushed part holds a message with `marker`.
    async fn on_disk(file: &Path, marker: &str) -> usize {
        let end = Instant::now() + Duration::from_secs(20);
        loop {
            let (messages, _) =
                crate::record::read_partial(&std::fs::read(file).unwrap_or_default());
            if messages.iter().any(|m| m.payload == marker.as_bytes()) {
                return messages.len();
            }
            assert!(
                Instant::now() < end,
                "`{marker}` never reached {}",
                file.display()
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// The recording is flushed on the wall clock, whether the fleet then falls silent or keeps
    /// talking: a marker reaches the disk with no message after it, and another while messages
    /// keep coming; every chunk was closed by a flush, none by the 256 KiB size limit.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn the_recording_is_flushed_when_idle_and_under_steady_traffic() {
        let dir = std::env::temp_dir().join(format!("shoal-node-flush-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mission = Mission::parse(
            "mission = \"m\"\nfleet = \"lab\"\nduration_s = 10.0\n\n[[vehicles]]\nid = \"auv1\"\npath.z = { kind = \"constant\", value = 1.0 }\n",
            Path::new("m.toml"),
        )
        .unwrap();
        let session = lone_session().await;
        let mut options = NodeOptions::new(dir.join("shore.mcap"));
        options.clock = ClockSource::Wall;
        options.flush = Duration::from_millis(50);
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let shore = {
            let session = session.clone();
            tokio::spawn(async move {
                run(&session, mission, options, |_| {}, async {
                    let _ = stop_rx.await;
                })
                .await
            })
        };
        let put = |p: String| {
            let s = session.clone();
            async move { s.put("shoal/lab/tank/probe", p).await.unwrap() }
        };
        let file = dir.join("shore.mcap");
        // Wait for the shore's subscriber by what it records.
        let mut n = 0u64;
        loop {
            put(format!("hello-{n}")).await;
            let (m, _) = crate::record::read_partial(&std::fs::read(&file).unwrap_or_default());
            if !m.is_empty() {
                break;
            }
            n += 1;
            assert!(n < 1000, "the shore recorded nothing");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        // Idle: one message, then silence.
        put("idle".into()).await;
        on_disk(&file, "idle").await;
        // Steady: a message every millisecond or so (the timer ticks every 20 ms) while the
        // file is watched; a few kB per flush period, far from the chunk size limit.
        let stop_traffic = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let traffic = {
            let (s, stop) = (session.clone(), stop_traffic.clone());
            tokio::spawn(async move {
                s.put("shoal/lab/tank/probe", "steady").await.unwrap();
                let mut i = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    s.put("shoal/lab/tank/probe", format!("{i}")).await.unwrap();
                    i += 1;
                    tokio::time::sleep(Duration::from_millis(1)).await;
                }
                i
            })
        };
        let flushed = on_disk(&file, "steady").await;
        stop_traffic.store(true, std::sync::atomic::Ordering::Relaxed);
        let sent = traffic.await.unwrap();
        let _ = stop_tx.send(());
        let run = shore.await.unwrap().unwrap();
        assert_eq!(run.record, file);
        assert!(run.recorded as usize >= flushed, "{run:?}");
        let bytes = std::fs::read(&file).unwrap();
        let chunks: Vec<u64> = mcap::read::LinearReader::new(&bytes)
            .unwrap()
            .filter_map(|r| match r.unwrap() {
                mcap::records::Record::Chunk { header, .. } => Some(header.uncompressed_size),
                _ => None,
            })
            .collect();
        assert!(chunks.len() >= 3, "{chunks:?}");
        assert!(chunks.iter().all(|&c| c < 256 * 1024), "{chunks:?}");
        eprintln!(
            "flush: {flushed} messages on disk under traffic, {sent} sent, {} recorded, chunks of {chunks:?} bytes",
            run.recorded
        );
        session.close().await.unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

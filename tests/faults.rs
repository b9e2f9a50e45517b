//! Network faults survived, whole-system: the fleet of `tests/fleet.rs` (lockstep tank, four
//! agents, a shore; each a reconnecting Zenoh client of a router the test owns) through
//! - a router restart mid-mission,
//! - one vehicle's link cut, then restored,
//! - one agent frozen (SIGSTOP), then thawed.
//!
//! docs/protocol.md, "Network faults", says what each fault does. Every wait is on an event
//! with a bound, and every time compared is fleet time (the tank's sim time). Once the links
//! are back a lockstep fleet runs far faster than the wall clock, so what happened then is
//! read afterwards from the shore's reports and its recording, not raced by the test.

use std::collections::BTreeSet;
use std::sync::mpsc::Receiver;
use std::time::Duration;

use crate::support::lab::{self, VEHICLES};
use crate::support::*;
use serde_json::Value;
use shoal_link::wait_alive;
use shoal_msgs::{Command, CommandKind, NodeId, Sequencer, encode};

const WALL: Duration = Duration::from_secs(240);

/// `monitor.lost_after_s` of scenarios/missions/four-lirmia.toml.
const LOST_AFTER_S: f64 = 1.8;

fn t_s(s: &Seen) -> f64 {
    s.msg["t_s"].as_f64().unwrap_or(f64::NAN)
}

/// Waits until each of `vehicles` published a `tracking` state at fleet time ≥ `t`.
fn wait_tracking(rx: &Receiver<Seen>, log: &mut Vec<Seen>, vehicles: &[&str], t: f64) {
    let mut left: BTreeSet<&str> = vehicles.iter().copied().collect();
    while !left.is_empty() {
        let what = format!("{left:?} tracking at t >= {t} s");
        let s = wait_seen(rx, log, &what, WALL, |s| {
            s.key.ends_with("/state") && s.msg["body"]["mode"] == "tracking" && t_s(s) >= t
        });
        left.remove(vehicle_of(&s.key));
    }
}

/// Plans the mission and waits until every vehicle tracks 5 s into its path; returns the
/// start epoch.
fn mission_under_way(
    f: &lab::Lab,
    reports: &mut Vec<Value>,
    rx: &Receiver<Seen>,
    log: &mut Vec<Seen>,
) -> f64 {
    let planned = f
        .shore
        .wait_json_logged(reports, "the mission plan", WALL, |v| {
            v["event"] == "mission_planned"
        });
    let epoch = planned["start_epoch_s"].as_f64().unwrap();
    lab::wait_reports(&f.shore, reports, "acked", &VEHICLES, WALL);
    wait_tracking(rx, log, &VEHICLES, epoch + 5.0);
    epoch
}

/// Waits for the shore's summary and exit.
fn finish(f: &mut lab::Lab, reports: &mut Vec<Value>) -> Value {
    let summary = f
        .shore
        .wait_json_logged(reports, "the summary", WALL, |v| v["event"] == "summary");
    f.shore.wait_exit(Duration::from_secs(30));
    summary
}

/// The shore's reports about `v`, as (event, report), in order.
fn reports_of<'a>(reports: &'a [Value], v: &str) -> Vec<(&'a str, &'a Value)> {
    reports
        .iter()
        .filter(|r| r["vehicle"] == v)
        .map(|r| (r["event"].as_str().unwrap_or(""), r))
        .collect()
}

/// A recording's failsafe transitions and liveliness changes of `v`, in order.
fn recorded_failsafe(record: &std::path::Path, v: &str) -> Vec<(String, String, String)> {
    shoal_shore::record::read_file(record)
        .expect("recording")
        .iter()
        .filter(|m| m.topic == format!("shoal/lab/{v}/failsafe"))
        .map(|m| {
            let b = &serde_json::from_slice::<Value>(&m.payload).unwrap()["body"];
            let f = |k: &str| b[k].as_str().unwrap_or("").to_owned();
            (f("from"), f("to"), f("cause"))
        })
        .collect()
}

fn recorded_liveliness(record: &std::path::Path, v: &str) -> Vec<bool> {
    shoal_shore::record::read_file(record)
        .expect("recording")
        .iter()
        .filter(|m| m.topic == format!("shoal/lab/{v}/alive"))
        .map(|m| serde_json::from_slice::<Value>(&m.payload).unwrap()["alive"] == true)
        .collect()
}

/// The tank's "N missed deadlines" (its last stderr line), once it ran to its end.
fn tank_missed_deadlines(tank: &mut Proc) -> u64 {
    let status = tank.wait_exit(WALL);
    assert!(status.success(), "tank: {status}\n{}", tank.tail());
    let err = tank.stderr();
    let line = err
        .lines()
        .rev()
        .find(|l| l.contains("missed deadlines"))
        .unwrap_or_else(|| panic!("no tank summary\n{}", tank.tail()));
    line.split(", ")
        .find_map(|part| part.strip_suffix(" missed deadlines"))
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("unreadable tank summary: {line}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_router_restart_mid_mission_holds_every_vehicle_then_surfaces_it_and_the_recording_has_one_gap()
 {
    let _one = ONE_HEAVY_TEST.lock().await;
    let router = Router::open().await;
    let port = router.port;
    let mut f = lab::start("faults-router", &router, |_| port).await;
    let (sub, rx) = observe(&router.session, "shoal/lab/**").await;
    // A watcher that reconnects as the fleet does (a subscriber of the new router's own
    // session would be declared only once the clients are back).
    let config = reconnecting_client_config(&f.dir, "watcher", port);
    let watcher = shoal_link::session::open(
        shoal_link::session::load_config(&config).expect("watcher config"),
        shoal_link::session::OPEN_TIMEOUT,
    )
    .await
    .expect("watcher session");
    let (_watch, watched) = observe(&watcher, "shoal/lab/*/state").await;
    let mut reports = Vec::new();
    let mut before = Vec::new();
    mission_under_way(&f, &mut reports, &rx, &mut before);

    // The router goes away: every client loses its only link at once.
    assert!(
        shoal_link::session::close(router.session, Duration::from_secs(30)).await,
        "router close"
    );
    drop(sub);
    drain(&rx, &mut before);
    lab::wait_reports(&f.shore, &mut reports, "lost", &VEHICLES, WALL);

    // It comes back on the same port; nobody is restarted, everyone reconnects.
    let router = Router::open_on(port, Duration::from_secs(30)).await;
    let tokens: Vec<String> = VEHICLES
        .iter()
        .map(|v| format!("shoal/lab/{v}/alive"))
        .collect();
    wait_alive(&router.session, "shoal/lab/*/alive", &tokens, WALL)
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", f.shore.tail()));
    let summary = finish(&mut f, &mut reports);
    // Every vehicle ends up at the surface, thrusters off.
    let mut up = BTreeSet::new();
    while up.len() < VEHICLES.len() {
        let s = wait_seen(
            &watched,
            &mut Vec::new(),
            "every vehicle at the surface",
            WALL,
            |s| {
                s.msg["body"]["mode"] == "failsafe"
                    && s.msg["body"]["pose"]["depth_m"].as_f64().unwrap_or(9.0) <= 0.3
            },
        );
        up.insert(vehicle_of(&s.key).to_owned());
    }
    let missed = tank_missed_deadlines(&mut f.tank);

    // What the old router carried, per vehicle: state seqs, and the latest fleet time.
    let t_close = before.iter().map(t_s).fold(f64::NEG_INFINITY, f64::max);
    let carried = |v: &str| -> BTreeSet<u64> {
        before
            .iter()
            .filter(|s| s.key == format!("shoal/lab/{v}/state"))
            .filter_map(|s| s.msg["seq"].as_u64())
            .collect()
    };
    let rec = lab::recorded_states(&f.record);
    for v in VEHICLES {
        // The shore: lost with the router (liveliness), back when it was.
        let events: Vec<&str> = reports_of(&reports, v)
            .into_iter()
            .map(|(e, _)| e)
            .filter(|e| ["lost", "rejoined"].contains(e))
            .collect();
        assert_eq!(events, ["lost", "rejoined"], "{v}: {reports:#?}");
        assert!(
            reports_of(&reports, v)
                .iter()
                .any(|(e, r)| *e == "lost" && r["cause"] == "liveliness"),
            "{v}"
        );
        let s = vehicle_summary(&summary, v);
        assert_eq!(
            (s["times_lost"].as_u64(), s["rejoins"].as_u64()),
            (Some(1), Some(1)),
            "{s}"
        );

        // The recording shows the gap: the token gone, back, and one run of missing states
        // between the last the old router carried and the first after the restart.
        let mut alive = recorded_liveliness(&f.record, v);
        alive.dedup();
        assert_eq!(alive, [true, false, true], "{v}");
        let list = &rec[v];
        let gaps: Vec<usize> = (1..list.len())
            .filter(|&i| list[i].0 != list[i - 1].0 + 1)
            .collect();
        assert!(
            list[0].0 == 1 && gaps.len() <= 1,
            "{v}: gaps at {gaps:?}: {list:?}"
        );
        let cut = gaps.first().copied().unwrap_or_else(|| {
            list.iter()
                .position(|s| s.1 > t_close)
                .expect("states after the restart")
        });
        // The states before the gap are all those the old router carried to the watcher —
        // and maybe a few more it sent the shore while closing; those after are newer.
        let (a, b) = (&list[cut - 1], &list[cut]);
        let last_carried = carried(v).last().copied().unwrap_or(0);
        assert!(
            a.0 >= last_carried && b.1 > t_close,
            "{v}: gap from {a:?} to {b:?}; the old router carried seq {last_carried} last, \
             at fleet time {t_close} last"
        );
        eprintln!(
            "router restart: {v}: recorded seq 1..={} and {}..={} (t {} → {}), missing {}",
            a.0,
            b.0,
            list.last().unwrap().0,
            a.1,
            b.1,
            b.0 - a.0 - 1
        );

        // The agent: held from the moment its shore link went (that transition was sent
        // while no router carried it), then, with no resume on link restored configured,
        // surfaced: at the hold's end or on the ticks the tank stepped without it (and
        // reached the surface, if the shore was still recording then).
        let fs = recorded_failsafe(&f.record, v);
        let after_hold: Vec<&(String, String, String)> = fs
            .iter()
            .skip_while(|t| *t == &("nominal".into(), "hold".into(), "shore_link_lost".into()))
            .collect();
        let surfaced = (
            "surfacing".into(),
            "surfaced".into(),
            "reached_surface".into(),
        );
        assert!(
            (1..=2).contains(&after_hold.len())
                && after_hold[0].0 == "hold"
                && after_hold[0].1 == "surfacing"
                && ["hold_timeout", "deadline_misses"].contains(&after_hold[0].2.as_str())
                && after_hold[1..].iter().all(|t| **t == surfaced),
            "{v}: {fs:?}"
        );
        // In a failsafe, it refused the rest of its path the shore sent it again.
        assert!(
            reports_of(&reports, v)
                .iter()
                .filter(|(e, _)| *e == "nacked")
                .all(|(_, r)| r["reason"] == "failsafe"),
            "{v}"
        );
    }
    // The tank kept stepping while no command could reach it.
    assert!(missed > 0, "the tank missed no deadline");
    eprintln!("router restart: the tank missed {missed} deadlines; summary {summary}");
    drop(f.agents);
    shoal_link::session::close(watcher, Duration::from_secs(3)).await;
    router.close().await;
}

/// Sends `what` to `vehicle` as the operator does (a `cmd` query from `shore`): the ack body.
async fn command(
    session: &zenoh::Session,
    seq: &mut Sequencer,
    vehicle: &str,
    what: CommandKind,
    t_s: f64,
) -> Value {
    let payload = encode(&seq.next(t_s), &Command { command: what }).expect("command");
    let key = format!("shoal/lab/{vehicle}/cmd");
    let replies = session
        .get(&key)
        .payload(payload)
        .timeout(Duration::from_secs(10))
        .await
        .expect("command query");
    let reply = replies.recv_async().await.expect("a reply to the command");
    let sample = reply.result().expect("an ack");
    serde_json::from_slice::<Value>(&sample.payload().to_bytes()).expect("ack JSON")["body"].clone()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_partitioned_vehicle_holds_rejoins_and_after_resume_follows_its_path_on_fleet_time() {
    let _one = ONE_HEAVY_TEST.lock().await;
    let router = Router::open().await;
    let forwarder = Forwarder::start(router.port);
    let (port, cut_port) = (router.port, forwarder.port);
    let mut f = lab::start("faults-partition", &router, |n| {
        if n == "auv2" { cut_port } else { port }
    })
    .await;
    let (_sub, rx) = observe(&router.session, "shoal/lab/**").await;
    let mut reports = Vec::new();
    let mut log = Vec::new();
    let epoch = mission_under_way(&f, &mut reports, &rx, &mut log);

    // auv2's link goes down; the shore sees its token go, the others carry on.
    forwarder.cut();
    let lost = lab::wait_reports(&f.shore, &mut reports, "lost", &["auv2"], WALL);
    assert_eq!(lost[0]["cause"], "liveliness", "{}", lost[0]);
    let t_lost = lost[0]["t_s"].as_f64().unwrap();
    // Longer than its hold before surfacing (3 s) in fleet time.
    wait_tracking(&rx, &mut log, &["auv1", "auv3", "auv4"], t_lost + 4.0);
    drain(&rx, &mut log);
    let silent = log
        .iter()
        .filter(|s| vehicle_of(&s.key) == "auv2" && t_s(s) > t_lost)
        .count();
    assert_eq!(silent, 0, "auv2 was heard through a cut link");

    // The link comes back: auv2 reconnects by itself and the shore reports it back.
    forwarder.restore();
    lab::wait_reports(&f.shore, &mut reports, "rejoined", &["auv2"], WALL);
    // The operator resumes it once no fault forbids it (refused until then).
    let mut seq = Sequencer::new(NodeId::shore());
    let mut refusals = 0;
    let resumed_t = loop {
        wait_seen(&rx, &mut log, "an auv2 state", WALL, |s| {
            s.key == "shoal/lab/auv2/state"
        });
        drain(&rx, &mut log);
        let now = log
            .iter()
            .rev()
            .find(|s| s.key == "shoal/lab/clock")
            .map_or(0.0, t_s);
        let ack = command(&router.session, &mut seq, "auv2", CommandKind::Resume, now).await;
        if ack["accepted"] == true {
            break now;
        }
        assert_eq!(ack["reason"], "failsafe", "{ack}");
        refusals += 1;
        assert!(refusals < 500, "resume refused {refusals} times: {ack}");
    };
    let done = wait_seen(&rx, &mut log, "auv2 at the end of its path", WALL, |s| {
        s.key == "shoal/lab/auv2/state" && s.msg["body"]["mode"] == "done"
    });
    let summary = finish(&mut f, &mut reports);
    drain(&rx, &mut log);

    // It held on the cut (that transition had no link to travel on) and, not resuming on a
    // restored link, surfaced at the end of its hold: its clock is the tank's samples, which
    // it got again 4 s later.
    let fs = recorded_failsafe(&f.record, "auv2");
    let expected = [
        ("hold", "surfacing", "hold_timeout"),
        ("surfacing", "surfaced", "reached_surface"),
    ];
    let seen: Vec<(&str, &str, &str)> = fs
        .iter()
        .map(|(a, b, c)| (a.as_str(), b.as_str(), c.as_str()))
        .filter(|t| *t != ("nominal", "hold", "shore_link_lost"))
        .collect();
    let resumed = seen
        .last()
        .is_some_and(|t| t.1 == "nominal" && t.2 == "operator_resume");
    let before_resume = &seen[..seen.len().saturating_sub(1)];
    assert!(
        resumed && (1..=2).contains(&before_resume.len()) && expected.starts_with(before_resume),
        "auv2 failsafe: {fs:?}"
    );
    // Tracking again after the resume, on the path's fleet time: wherever its assignment
    // starts (the first one, or the rest the shore sent it again), it is at
    // τ = t − epoch of the mission's path.
    let duration_s = 30.0;
    let tracking: Vec<&Seen> = log
        .iter()
        .filter(|s| s.key == "shoal/lab/auv2/telemetry" && t_s(s) > resumed_t)
        .filter(|s| s.msg["body"]["mode"] == "tracking")
        .collect();
    assert!(
        !tracking.is_empty(),
        "no tracking telemetry after the resume"
    );
    for s in &tracking {
        let m = &s.msg["body"]["mission"];
        let tau = m["elapsed_s"].as_f64().unwrap() + duration_s - m["duration_s"].as_f64().unwrap();
        assert!(
            (tau - (t_s(s) - epoch)).abs() < 1e-6,
            "auv2 at τ = {tau} s at t = {} s (epoch {epoch}): {}",
            t_s(s),
            s.msg
        );
    }
    assert!(t_s(&done) >= epoch + duration_s, "done early: {}", done.msg);
    let s2 = vehicle_summary(&summary, "auv2");
    assert_eq!(
        (s2["times_lost"].as_u64(), s2["rejoins"].as_u64()),
        (Some(1), Some(1)),
        "{s2}"
    );
    for v in ["auv1", "auv3", "auv4"] {
        let s = vehicle_summary(&summary, v);
        assert_eq!(
            (s["outcome"].as_str(), s["times_lost"].as_u64()),
            (Some("completed"), Some(0)),
            "{s}"
        );
        assert!(recorded_failsafe(&f.record, v).is_empty(), "{v}");
    }
    eprintln!(
        "partition: auv2 lost at t = {t_lost}, resumed at t = {resumed_t} after {refusals} refusals, \
         {} tracking telemetry on τ = t − {epoch}, done at t = {}; {s2}",
        tracking.len(),
        t_s(&done)
    );
    drop(f.agents);
    f.tank.kill();
    router.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_frozen_agent_is_lost_within_two_seconds_of_fleet_time_the_fleet_goes_on_and_it_rejoins()
{
    let _one = ONE_HEAVY_TEST.lock().await;
    let router = Router::open().await;
    let port = router.port;
    let mut f = lab::start("faults-sigstop", &router, |_| port).await;
    let (_sub, rx) = observe(&router.session, "shoal/lab/**").await;
    let mut reports = Vec::new();
    let mut log = Vec::new();
    let epoch = mission_under_way(&f, &mut reports, &rx, &mut log);

    f.agents["auv2"].signal("STOP");
    let lost = lab::wait_reports(&f.shore, &mut reports, "lost", &["auv2"], WALL)[0].clone();
    assert_eq!(lost["cause"], "silence", "{lost}");
    let lost_t = lost["t_s"].as_f64().unwrap();
    // Frozen, auv2 holds the tank up to its deadline every tick; the others keep going.
    wait_tracking(&rx, &mut log, &["auv1", "auv3", "auv4"], lost_t + 2.0);
    drain(&rx, &mut log);
    let last_state_t = log
        .iter()
        .filter(|s| s.key == "shoal/lab/auv2/state")
        .map(t_s)
        .fold(f64::NEG_INFINITY, f64::max);
    let dt = log
        .iter()
        .find(|s| s.key == "shoal/lab/clock")
        .and_then(|s| s.msg["body"]["dt_s"].as_f64())
        .expect("a clock message");

    f.agents["auv2"].signal("CONT");
    let summary = finish(&mut f, &mut reports);
    let missed = tank_missed_deadlines(&mut f.tank);
    drain(&rx, &mut log);

    // Lost after lost_after_s of state silence as the shore counts it, in fleet time: from
    // the fleet time it got the last state to the first clock tick past the limit.
    let received_t = shoal_shore::record::read_file(&f.record)
        .expect("recording")
        .iter()
        .filter(|m| m.topic == "shoal/lab/auv2/state")
        .map(|m| m.publish_time_ns as f64 / 1e9)
        .filter(|t| *t <= lost_t)
        .fold(f64::NEG_INFINITY, f64::max);
    let silent = lost_t - received_t;
    eprintln!(
        "sigstop: last auv2 state t = {last_state_t} s, received at t = {received_t} s, lost at t = {lost_t} s ({silent:.3} s of fleet time, ticks of {dt} s)"
    );
    // The recording's publish times are whole nanoseconds: `received_t` is the shore's
    // arrival time rounded to 1 ns (a clean clone saw 12.6 - 10.8 = 1.7999999999999990 where
    // the shore's own 12.6 - 10.799999999999999 > 1.8).
    let ns = 1e-9;
    assert!(
        silent > LOST_AFTER_S - ns && silent <= LOST_AFTER_S + dt + 1e-6 && silent <= 2.0,
        "lost {silent} s after its last state arrived: {lost}"
    );
    assert!(
        (0.0..=dt + 1e-6).contains(&(received_t - last_state_t)),
        "the last state (t = {last_state_t}) arrived at t = {received_t}"
    );

    // Thawed, it caught up: its samples came in order with the shore's heartbeats, so its
    // shore link never counted as lost and nothing else was wrong: no failsafe, the shore
    // reports it back, and it finished the same path on the fleet clock. (Catching up on a
    // loaded machine, its states may reach the shore in a burst after more than
    // lost_after_s of fleet time: lost and back once more, honestly reported.)
    let events: Vec<&str> = reports_of(&reports, "auv2")
        .into_iter()
        .map(|(e, _)| e)
        .filter(|e| !["assigned", "acked", "discovered"].contains(e))
        .collect();
    let times_lost = (events.len().saturating_sub(1) / 2) as u64;
    let expected: Vec<&str> = ["lost", "rejoined"]
        .repeat(times_lost.max(1) as usize)
        .into_iter()
        .chain(["vehicle_done"])
        .collect();
    assert_eq!(events, expected, "{reports:#?}");
    assert!(recorded_failsafe(&f.record, "auv2").is_empty());
    let after: Vec<&Seen> = log
        .iter()
        .filter(|s| s.key == "shoal/lab/auv2/telemetry" && t_s(s) > lost_t)
        .filter(|s| s.msg["body"]["mode"] == "tracking")
        .collect();
    assert!(!after.is_empty(), "no tracking telemetry after the thaw");
    for s in &after {
        let elapsed = s.msg["body"]["mission"]["elapsed_s"].as_f64().unwrap();
        assert!((elapsed - (t_s(s) - epoch)).abs() < 1e-6, "{}", s.msg);
    }
    // Every vehicle completed; each loss the shore counted ended in a rejoin (on a loaded
    // machine one that was not frozen may be late with its states too: its count is not 0
    // then, and the test does not pretend it must be).
    for v in VEHICLES {
        let s = vehicle_summary(&summary, v);
        assert_eq!(s["outcome"], "completed", "{s}");
        let (lost, rejoins) = (s["times_lost"].as_u64(), s["rejoins"].as_u64());
        assert_eq!(lost, rejoins, "{s}");
        if v == "auv2" {
            assert_eq!(lost, Some(times_lost), "{s}");
        }
    }
    // The tank stepped on without it, one deadline a tick, at least until it was lost.
    let frozen_ticks = ((lost_t - last_state_t) / dt).floor() as u64;
    assert!(
        missed >= frozen_ticks,
        "{missed} missed deadlines, frozen {frozen_ticks} ticks"
    );
    eprintln!(
        "sigstop: the tank missed {missed} deadlines; {}",
        vehicle_summary(&summary, "auv2")
    );
    drop(f.agents);
    router.close().await;
}

/// The tank gone (or never started): a shore on the tank's clock says so instead of waiting
/// in silence, and says when the clock is back.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_shore_whose_tank_clock_stops_raises_an_alarm_and_clears_it_when_the_clock_returns() {
    let router = Router::open().await;
    let dir = scratch("faults-clock");
    let config = reconnecting_client_config(&dir, "shore", router.port);
    let record = dir.join("shore.mcap");
    let shore = Proc::spawn(
        "shore",
        &dir,
        &[
            "shore",
            "--mission",
            lab::MISSION,
            "--zenoh-config",
            config.to_str().unwrap(),
            "--record",
            record.to_str().unwrap(),
            "--clock-timeout-s",
            "1",
            "--table-every",
            "0",
            "--json",
        ],
    );
    router.wait_shore(&shore, WALL).await;
    let mut reports = Vec::new();
    let before = shore.wait_json_logged(&mut reports, "the alarm of no clock yet", WALL, |v| {
        v["event"] == "clock_stopped"
    });
    assert_eq!(before["level"], "alarm", "{before}");
    assert!(
        before["detail"].as_str().unwrap().contains("has not begun"),
        "{before}"
    );

    // The tank's clock for ten ticks (its subscriber is declared before its token), then
    // nothing.
    let mut seq = Sequencer::new(NodeId::tank());
    let dt_s = 0.18;
    let last_t = 9.0 * dt_s;
    for tick in 0..10u64 {
        let t_s = tick as f64 * dt_s;
        let clock = shoal_msgs::Clock {
            tick,
            t_s,
            dt_s,
            lockstep: true,
        };
        router
            .session
            .put("shoal/lab/clock", encode(&seq.next(t_s), &clock).unwrap())
            .await
            .unwrap();
    }
    let back = shore.wait_json_logged(&mut reports, "the clock back", WALL, |v| {
        v["event"] == "clock_resumed"
    });
    assert_eq!(back["level"], "info", "{back}");
    let stopped = shore.wait_json_logged(&mut reports, "the alarm of a stopped clock", WALL, |v| {
        v["event"] == "clock_stopped" && v["t_s"].as_f64().unwrap_or(0.0) > 0.0
    });
    assert!(
        stopped["detail"].as_str().unwrap().contains("stands at")
            && stopped["t_s"].as_f64().unwrap() <= last_t,
        "{stopped}"
    );
    eprintln!(
        "clock: {}\n{}\n{}",
        before["detail"], back["detail"], stopped["detail"]
    );
    drop(shore);
    router.close().await;
}

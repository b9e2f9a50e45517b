//! A shore that is SIGKILLed mid-mission and started again with the same arguments: its MCAP
//! file is readable up to its last flush, the new shore resumes from its journal (same epoch,
//! no path sent again), writes a second recording beside the first, and ends the mission.
//!
//! The fleet is `scenarios/missions/two-lirmia.toml` in `scenarios/missions/fleet/`: a
//! lockstep `shoal tank` (the time master: fleet time runs on while no shore is there), two
//! `shoal agent` and `shoal shore`, separate processes around a router the test owns. The
//! agents' file says what a lost shore means: the shore's token vanishes with its process, so
//! each vehicle holds (`on_link_loss = "hold"`) and, since `resume_on_link_restored = false`,
//! surfaces after `hold_before_surface_s` whether or not a shore comes back. The resumed shore
//! must see that for what it is (outcome `failsafe`), not plan the mission again.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::support::*;
use serde_json::Value;
use shoal_shore::record::{read_file, read_partial};

const VEHICLES: [&str; 2] = ["auv1", "auv2"];
const MISSION: &str = "scenarios/missions/two-lirmia.toml";
const TANK: &str = "scenarios/missions/fleet/two-lirmia-tank.toml";
const AGENT: &str = "scenarios/missions/fleet/two-lirmia-agent.toml";
const MISSION_WALL: Duration = Duration::from_secs(240);
const STARTUP: Duration = Duration::from_secs(60);

fn shore(dir: &Path, n: u32, args: &[&str]) -> Proc {
    Proc::spawn(&format!("shore-{n}"), dir, args)
}

/// Every stdout line of `p` as JSON, up to and with the summary.
fn until_summary(p: &Proc) -> Vec<Value> {
    let mut lines = Vec::new();
    loop {
        let v = p.wait_json("the summary", MISSION_WALL, |_| true);
        let end = v["event"] == "summary";
        lines.push(v);
        if end {
            return lines;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_shore_restarts_from_its_journal_and_keeps_its_recording() {
    let dir = scratch("shore-restart");
    let router = Router::open().await;
    let client = client_config(&dir, "client", router.port);
    let record = dir.join("shore.mcap");
    let journal = dir.join("shore.journal.json");
    let args = [
        "shore",
        "--mission",
        MISSION,
        "--zenoh-config",
        client.to_str().unwrap(),
        "--record",
        record.to_str().unwrap(),
        "--json",
    ];
    let (_st, state_rx) = observe(&router.session, "shoal/lab/*/state").await;
    let (_fs, failsafe_rx) = observe(&router.session, "shoal/lab/*/failsafe").await;
    let (_tm, telemetry_rx) = observe(&router.session, "shoal/lab/*/telemetry").await;

    let mut first = shore(&dir, 1, &args);
    router.wait_shore(&first, STARTUP).await;
    let mut tank = Proc::spawn(
        "tank",
        &dir,
        &[
            "tank",
            "--scenario",
            TANK,
            "--zenoh-config",
            client.to_str().unwrap(),
            "--fleet",
            "lab",
            "--no-assign-paths",
            // Real time: a lockstep tank runs this mission in about a second of wall time,
            // about the shore's flush period, so "killed mid-mission with a second on disk"
            // would be a race with the mission's end.
            "--realtime",
            "--startup-timeout-s",
            "60",
            "--json",
        ],
    );
    let agents: Vec<Proc> = VEHICLES
        .iter()
        .map(|v| {
            Proc::spawn(
                v,
                &dir,
                &[
                    "agent",
                    "--vehicle",
                    v,
                    "--config",
                    AGENT,
                    "--zenoh-config",
                    client.to_str().unwrap(),
                ],
            )
        })
        .collect();

    // The first shore plans, both paths are acknowledged, the vehicles track.
    let planned = first.wait_json("the mission plan", MISSION_WALL, |v| {
        v["event"] == "mission_planned"
    });
    let epoch = planned["start_epoch_s"].as_f64().unwrap();
    let mut acked = std::collections::BTreeSet::new();
    while acked.len() < VEHICLES.len() {
        let v = first.wait_json("an `acked` report of every vehicle", MISSION_WALL, |v| {
            v["event"] == "acked"
        });
        assert_eq!(v["start_epoch_s"].as_f64(), Some(epoch), "{v}");
        acked.insert(v["vehicle"].as_str().unwrap_or_default().to_owned());
    }
    // Until the recording on disk (flushed while the shore runs, no footer yet) holds both
    // vehicles tracking 2 s into their paths; its file is polled as states are observed.
    let mut log = Vec::new();
    let tracked = epoch + 2.0;
    let mut polls = 0u32;
    let on_disk = loop {
        wait_seen(
            &state_rx,
            &mut log,
            "states while the recording fills",
            MISSION_WALL,
            |_| true,
        );
        polls += 1;
        if !polls.is_multiple_of(10) {
            continue;
        }
        let (messages, _) = read_partial(&std::fs::read(&record).unwrap_or_default());
        let s = lab::states_of(&messages);
        if VEHICLES.iter().all(|v| {
            s.get(*v)
                .is_some_and(|l| l.iter().any(|x| x.1 >= tracked && x.2 == "tracking"))
        }) {
            break s;
        }
    };
    let journal_before: Value =
        serde_json::from_slice(&std::fs::read(&journal).expect("the journal")).unwrap();
    for v in journal_before["vehicles"].as_array().unwrap() {
        assert_eq!(v["assign"], "acked", "{v}");
        assert_eq!(
            v["acked"]["assignment"]["start_epoch_s"].as_f64(),
            Some(epoch)
        );
    }
    first.kill();
    let killed_at = Instant::now();
    drain(&state_rx, &mut log);

    // The killed shore's file: no footer, readable up to its last flush, every state in
    // sequence from 1, at least what was on disk before the kill.
    let killed = std::fs::read(&record).expect("the first recording");
    assert!(
        read_file(&record).is_err(),
        "a killed shore wrote no footer"
    );
    let (messages, end) = read_partial(&killed);
    assert!(end.is_some(), "the file is cut short");
    let rec1 = lab::states_of(&messages);
    for v in VEHICLES {
        let list = &rec1[v];
        for (i, (seq, _, _)) in list.iter().enumerate() {
            assert_eq!(*seq, i as u64 + 1, "{v}: state #{i} has seq {seq}");
        }
        assert!(list.len() >= on_disk[v].len(), "{v}: lost what was on disk");
        let last_seen = log
            .iter()
            .rfind(|s| vehicle_of(&s.key) == v)
            .expect("observed states");
        let last = list.last().unwrap();
        eprintln!(
            "kill: {v}: last recorded state t = {:.2} s (seq {}), last observed t = {} s (seq {}), observed {:.2} s of wall time before the kill",
            last.1,
            last.0,
            last_seen.msg["t_s"],
            last_seen.msg["seq"],
            killed_at.duration_since(last_seen.at).as_secs_f64()
        );
    }

    // Without a shore, each agent holds: its token vanished with the process.
    let mut fs_log = Vec::new();
    let mut held = std::collections::BTreeSet::new();
    while held.len() < VEHICLES.len() {
        let s = wait_seen(
            &failsafe_rx,
            &mut fs_log,
            "every vehicle holding after the kill",
            MISSION_WALL,
            |s| s.msg["body"]["to"] == "hold",
        );
        assert_eq!(s.msg["body"]["cause"], "shore_link_lost", "{}", s.msg);
        held.insert(vehicle_of(&s.key).to_owned());
    }

    // The same command again: it resumes.
    let mut second = shore(&dir, 2, &args);
    let lines = until_summary(&second);
    let status = second.wait_exit(Duration::from_secs(30));
    let summary = lines.last().unwrap().clone();
    let events: Vec<&str> = lines.iter().filter_map(|v| v["event"].as_str()).collect();
    let resumed = lines
        .iter()
        .find(|v| v["event"] == "resumed")
        .unwrap_or_else(|| panic!("no `resumed` report: {events:?}\n{}", second.tail()));
    eprintln!("restart: {}", resumed["detail"]);
    assert_eq!(resumed["start_epoch_s"].as_f64(), Some(epoch), "{resumed}");
    let detail = resumed["detail"].as_str().unwrap();
    assert!(
        detail.starts_with(&format!("resumed from {}", journal.display()))
            && detail.contains("at fleet time t = "),
        "{detail}"
    );
    for e in ["mission_planned", "assigned", "acked", "nacked"] {
        assert!(
            !events.contains(&e),
            "a resumed shore reported `{e}`: {events:?}"
        );
    }
    let renamed = lines
        .iter()
        .find(|v| v["event"] == "record_renamed")
        .unwrap_or_else(|| panic!("no `record_renamed` report: {events:?}"));
    let record2 = dir.join("shore.1.mcap");
    assert_eq!(renamed["file"].as_str(), Some(record2.to_str().unwrap()));

    // The mission ends, with what the agents' file makes of a lost shore: they held, then
    // surfaced (no resume on a restored link), so no path completes.
    assert_eq!(summary["ended"], true, "{summary}");
    assert_eq!(summary["start_epoch_s"].as_f64(), Some(epoch), "{summary}");
    assert_eq!(summary["record"].as_str(), Some(record2.to_str().unwrap()));
    assert_eq!(
        summary["resumed_from"].as_str(),
        Some(journal.to_str().unwrap())
    );
    for v in summary["vehicles"].as_array().unwrap() {
        assert_eq!(v["outcome"], "failsafe", "{v}");
        assert_eq!(v["start_epoch_s"].as_f64(), Some(epoch), "{v}");
        let before = journal_before["vehicles"]
            .as_array()
            .unwrap()
            .iter()
            .find(|j| j["vehicle"] == v["vehicle"])
            .unwrap();
        assert_eq!(v["attempts"], before["attempts"], "not assigned again: {v}");
    }
    assert_eq!(status.code(), Some(3), "{summary}\n{}", second.tail());
    drain(&failsafe_rx, &mut fs_log);
    for v in VEHICLES {
        let path: Vec<(&str, &str)> = fs_log
            .iter()
            .filter(|s| vehicle_of(&s.key) == v)
            .map(|s| {
                (
                    s.msg["body"]["to"].as_str().unwrap_or_default(),
                    s.msg["body"]["cause"].as_str().unwrap_or_default(),
                )
            })
            .collect();
        assert!(
            path.starts_with(&[("hold", "shore_link_lost"), ("surfacing", "hold_timeout")]),
            "{v}: {path:?}"
        );
        assert!(
            !path.iter().any(|(to, _)| *to == "nominal"),
            "{v}: {path:?}"
        );
    }

    // Nobody was sent back to τ = 0: each agent's path progress only grew, on the same path.
    let mut telemetry = Vec::new();
    drain(&telemetry_rx, &mut telemetry);
    for v in VEHICLES {
        let progress: Vec<(Instant, f64)> = telemetry
            .iter()
            .filter(|s| vehicle_of(&s.key) == v)
            .filter_map(|s| {
                let m = &s.msg["body"]["mission"];
                (m["mission_id"] == "two-lirmia").then(|| {
                    assert_eq!(m["duration_s"].as_f64(), Some(60.0), "{}", s.msg);
                    (s.at, m["elapsed_s"].as_f64().unwrap())
                })
            })
            .collect();
        assert!(
            progress.windows(2).all(|w| w[1].1 >= w[0].1),
            "{v}: progress went back: {progress:?}"
        );
        let before = progress
            .iter()
            .filter(|p| p.0 < killed_at)
            .map(|p| p.1)
            .fold(f64::NEG_INFINITY, f64::max);
        let after = progress.last().map_or(f64::NEG_INFINITY, |p| p.1);
        assert!(
            before > 0.0 && after > before,
            "{v}: progress {before} s before the kill, {after} s at the end"
        );
    }
    // The new shore is a new session of `shore`: the agents' sequence guards took it.
    for a in &agents {
        let err = std::fs::read_to_string(&a.log).unwrap_or_default();
        assert!(
            !err.contains("refused a heartbeat"),
            "{}: {}",
            a.name,
            a.tail()
        );
    }

    // The first recording is untouched; the second is whole, and sent no path.
    assert_eq!(
        std::fs::read(&record).unwrap(),
        killed,
        "the first recording changed"
    );
    let messages2 = read_file(&record2).unwrap_or_else(|e| panic!("{}: {e}", record2.display()));
    let rec2 = lab::states_of(&messages2);
    for v in VEHICLES {
        let (l1, l2) = (&rec1[v], &rec2[v]);
        assert!(
            l2.first().unwrap().0 > l1.last().unwrap().0,
            "{v}: the second recording starts after the first"
        );
        assert_eq!(l2.last().unwrap().2, "failsafe", "{v}");
    }
    assert!(
        !messages2.iter().any(|m| m.topic.ends_with("/path")),
        "the resumed shore sent a path query"
    );

    // The journal says the mission is over, with both recordings; started once more, the
    // shore only says so, with the same exit code.
    let j: Value = serde_json::from_slice(&std::fs::read(&journal).unwrap()).unwrap();
    assert_eq!(j["finished"]["success"], false, "{j}");
    for (now, before) in j["vehicles"]
        .as_array()
        .unwrap()
        .iter()
        .zip(journal_before["vehicles"].as_array().unwrap())
    {
        // The first session's assignment, its boot and seq, still the one in force.
        assert_eq!(now["acked"], before["acked"], "{now}");
        assert_eq!(now["acked"]["tau_offset_s"].as_f64(), Some(0.0), "{now}");
    }
    assert_eq!(
        j["records"],
        serde_json::json!([record.to_str().unwrap(), record2.to_str().unwrap()])
    );
    let mut third = shore(&dir, 3, &args);
    let again = third.wait_json("the summary", STARTUP, |v| v["event"] == "summary");
    assert_eq!(third.wait_exit(Duration::from_secs(30)).code(), Some(3));
    assert_eq!(again["already_finished"], true, "{again}");
    assert_eq!(again["vehicles"], summary["vehicles"]);
    assert!(
        !dir.join("shore.2.mcap").exists(),
        "nothing run, nothing recorded"
    );

    // Another mission with this journal is refused, naming both files.
    let other = [
        "shore",
        "--mission",
        "scenarios/missions/four-lirmia.toml",
        "--record",
        record.to_str().unwrap(),
    ];
    let mut wrong = shore(&dir, 4, &other);
    assert_eq!(wrong.wait_exit(Duration::from_secs(30)).code(), Some(1));
    let err = std::fs::read_to_string(&wrong.log).unwrap();
    assert!(
        err.contains("shore.journal.json")
            && err.contains("two-lirmia.toml")
            && err.contains("four-lirmia.toml"),
        "{err}"
    );

    drop(agents);
    tank.kill();
    router.close().await;
}

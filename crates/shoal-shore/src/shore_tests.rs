//! Unit tests of the shore's core: events in, actions out, no Zenoh and no clock.

use std::path::Path;

use proptest::prelude::*;
use shoal_msgs::{
    Ack, AgentMode, CommandKind, FailsafeCause, FailsafeMode, FailsafeTransition, Header, Kind,
    NackReason, NodeId, PathAssignment, Pose, PoseRate, Reference, VehicleId, VehicleState, decode,
    encode,
};

use super::*;
use crate::journal::Journal;
use crate::mission::Mission;

const MISSION: &str = r#"
mission = "m1"
fleet = "lab"
duration_s = 20.0
start_lead_s = 3.0

[assignment]
retry_interval_s = 0.5
max_attempts = 3

[monitor]
lost_after_s = 0.6
settle_s = 1.0
finish_grace_s = 2.0
max_error = { z = 0.3 }

[[vehicles]]
id = "auv1"
station_ne_m = [0.0, 0.0]
path.z = { kind = "constant", value = 1.0 }

[[vehicles]]
id = "auv2"
station_ne_m = [5.0, 0.0]
path.z = { kind = "ramp", value_at_zero = 1.0, slope_per_s = 0.05 }
"#;

fn mission(text: &str) -> Mission {
    Mission::parse(text, Path::new("m.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn v(id: &str) -> VehicleId {
    VehicleId::new(id).unwrap()
}

/// A shore and the agents' side of the conversation.
struct Harness {
    shore: Shore,
    seq: std::collections::HashMap<String, u64>,
    /// Each vehicle's session id (a restart draws a new one).
    boots: std::collections::HashMap<String, u64>,
}

impl Harness {
    fn new(text: &str) -> Self {
        Self {
            shore: Shore::new(mission(text)),
            seq: Default::default(),
            boots: Default::default(),
        }
    }

    fn next_seq(&mut self, key: &str) -> u64 {
        let s = self.seq.entry(key.to_owned()).or_insert(0);
        *s += 1;
        *s
    }

    fn header(&mut self, vehicle: &str, key: &str, t_s: f64) -> Header {
        Header {
            sender: NodeId::new(vehicle).unwrap(),
            boot: self.boots.get(vehicle).copied().unwrap_or(1),
            seq: self.next_seq(key),
            t_s,
        }
    }

    fn alive(&mut self, vehicle: &str, alive: bool, t: f64) -> Vec<Action> {
        self.shore.handle(
            Event::Alive {
                vehicle: v(vehicle),
                alive,
            },
            t,
        )
    }

    fn tick(&mut self, t: f64) -> Vec<Action> {
        self.shore.handle(Event::Tick, t)
    }

    /// A state at `depth_m`, without a position.
    fn state(&mut self, vehicle: &str, mode: AgentMode, depth_m: f64, t: f64) -> Vec<Action> {
        self.state_with(vehicle, mode, None, depth_m, t)
    }

    /// A state at `depth_m`, at rest; with a position (north, east) if given.
    fn state_with(
        &mut self,
        vehicle: &str,
        mode: AgentMode,
        north_east_m: Option<[f64; 2]>,
        depth_m: f64,
        t: f64,
    ) -> Vec<Action> {
        let key = format!("shoal/lab/{vehicle}/state");
        let h = self.header(vehicle, &key, t);
        let at_rest = north_east_m.map(|_| 0.0);
        let body = VehicleState {
            mode,
            pose: Pose {
                north_m: north_east_m.map(|ne| ne[0]),
                east_m: north_east_m.map(|ne| ne[1]),
                depth_m,
                roll_rad: 0.0,
                pitch_rad: 0.0,
                yaw_rad: 0.0,
            },
            pose_rate: PoseRate {
                north_m_s: at_rest,
                east_m_s: at_rest,
                depth_m_s: Some(0.0),
                roll_rad_s: None,
                pitch_rad_s: None,
                yaw_rad_s: None,
            },
        };
        let payload = encode(&h, &body).unwrap();
        self.shore.handle(Event::Sample { key, payload }, t)
    }

    fn ack(
        &mut self,
        vehicle: &str,
        seq: u64,
        verdict: Result<(), NackReason>,
        t: f64,
    ) -> Vec<Action> {
        let key = format!("shoal/lab/{vehicle}/path");
        let h = self.header(vehicle, &key, t);
        let body = Ack {
            request_kind: Kind::PathAssignment,
            request_seq: seq,
            mission_id: Some(shoal_msgs::MissionId::new("m1").unwrap()),
            accepted: verdict.is_ok(),
            reason: verdict.err(),
            detail: if verdict.is_ok() {
                String::new()
            } else {
                "no".into()
            },
        };
        let payload = encode(&h, &body).unwrap();
        self.shore.handle(
            Event::Reply {
                vehicle: v(vehicle),
                seq,
                reply: Ok(payload),
            },
            t,
        )
    }

    fn operator(&mut self, target: Target, command: CommandKind, t: f64) -> Vec<Action> {
        self.shore.handle(Event::Operator { target, command }, t)
    }

    fn cmd_ack(
        &mut self,
        vehicle: &str,
        seq: u64,
        verdict: Result<(), &str>,
        t: f64,
    ) -> Vec<Action> {
        let key = format!("shoal/lab/{vehicle}/cmd");
        let h = self.header(vehicle, &key, t);
        let body = Ack {
            request_kind: Kind::Command,
            request_seq: seq,
            mission_id: None,
            accepted: verdict.is_ok(),
            reason: verdict.err().map(|_| NackReason::Failsafe),
            detail: verdict.err().unwrap_or_default().to_owned(),
        };
        let payload = encode(&h, &body).unwrap();
        self.shore.handle(
            Event::CommandReply {
                vehicle: v(vehicle),
                seq,
                reply: Ok(payload),
            },
            t,
        )
    }

    /// Both vehicles present at t = 0: the mission is planned and the first queries go out.
    fn started(text: &str) -> (Self, Vec<Action>) {
        let mut h = Self::new(text);
        let mut out = h.alive("auv1", true, 0.0);
        out.extend(h.alive("auv2", true, 0.0));
        (h, out)
    }
}

fn queries(actions: &[Action]) -> Vec<(VehicleId, u64, PathAssignment)> {
    actions
        .iter()
        .filter_map(|a| match a {
            Action::Query {
                vehicle,
                key,
                seq,
                payload,
            } => {
                assert_eq!(key, &format!("shoal/lab/{vehicle}/path"));
                let env = decode::<PathAssignment>(payload).unwrap();
                assert_eq!(env.header.seq, *seq);
                assert_eq!(env.header.sender.as_str(), "shore");
                Some((vehicle.clone(), *seq, env.body))
            }
            _ => None,
        })
        .collect()
}

fn commands(actions: &[Action]) -> Vec<(VehicleId, u64, CommandKind)> {
    actions
        .iter()
        .filter_map(|a| match a {
            Action::Command {
                vehicle,
                key,
                seq,
                payload,
            } => {
                assert_eq!(key, &format!("shoal/lab/{vehicle}/cmd"));
                let env = decode::<shoal_msgs::Command>(payload).unwrap();
                assert_eq!(env.header.seq, *seq);
                Some((vehicle.clone(), *seq, env.body.command))
            }
            _ => None,
        })
        .collect()
}

fn reports(actions: &[Action]) -> Vec<&Report> {
    actions
        .iter()
        .filter_map(|a| match a {
            Action::Report(r) => Some(r),
            _ => None,
        })
        .collect()
}

fn find(actions: &[Action], pred: impl Fn(&What) -> bool) -> Option<&Report> {
    reports(actions).into_iter().find(|r| pred(&r.what))
}

fn summary(actions: &[Action]) -> Option<&Summary> {
    actions.iter().find_map(|a| match a {
        Action::Finished(s) => Some(s),
        _ => None,
    })
}

#[test]
fn waits_for_every_vehicle_then_assigns_a_common_epoch() {
    let mut h = Harness::new(MISSION);
    let out = h.alive("auv1", true, 0.0);
    assert!(queries(&out).is_empty());
    assert!(find(&out, |w| matches!(w, What::Discovered { in_mission: true })).is_some());
    // The first event also sends the first heartbeat.
    let hb = out.iter().find_map(|a| match a {
        Action::Publish { key, payload } => Some((key.clone(), payload.clone())),
        _ => None,
    });
    let (key, payload) = hb.expect("a heartbeat");
    assert_eq!(key, "shoal/lab/shore/heartbeat");
    assert_eq!(
        decode::<shoal_msgs::Heartbeat>(&payload)
            .unwrap()
            .body
            .period_s,
        0.5
    );

    let out = h.alive("stranger", true, 0.5);
    assert!(
        find(&out, |w| matches!(
            w,
            What::Discovered { in_mission: false }
        ))
        .is_some()
    );
    assert!(queries(&out).is_empty());

    let out = h.alive("auv2", true, 1.0);
    let planned = find(&out, |w| matches!(w, What::MissionPlanned { .. })).expect("planned");
    let What::MissionPlanned { start_epoch_s, .. } = planned.what else {
        unreachable!()
    };
    assert_eq!(start_epoch_s, 4.0);
    let q = queries(&out);
    assert_eq!(q.len(), 2);
    for (vehicle, _, a) in &q {
        assert_eq!(a.start_epoch_s, 4.0, "{vehicle}");
        assert_eq!(a.duration_s, 20.0);
        assert_eq!(a.mission_id.as_str(), "m1");
    }
    assert_eq!(
        q[1].2.axes.z,
        Some(Reference::Ramp {
            value_at_zero: 1.0,
            slope_per_s: 0.05
        })
    );
    assert_eq!(h.shore.start_epoch_s(), Some(4.0));
    assert_eq!(h.shore.registry().len(), 3);
}

#[test]
fn retries_until_acknowledged_and_no_longer() {
    let (mut h, out) = Harness::started(MISSION);
    let first = queries(&out);
    assert_eq!(first.len(), 2);
    assert!(queries(&h.tick(0.3)).is_empty(), "too early to retry");
    let retry = queries(&h.tick(0.5));
    assert_eq!(retry.len(), 2, "both retried after retry_interval_s");
    assert!(retry[0].1 > first[0].1, "a retry is a new request");
    assert_eq!(
        retry[0].2, first[0].2,
        "with the same path while the epoch is ahead"
    );

    let out = h.ack("auv1", retry[0].1, Ok(()), 0.6);
    assert!(find(&out, |w| matches!(w, What::Acked { .. })).is_some());
    // A late ack of the first request changes nothing.
    assert!(reports(&h.ack("auv1", first[0].1, Ok(()), 0.7)).is_empty());
    let out = h.tick(1.0);
    let q = queries(&out);
    assert_eq!(
        q.len(),
        1,
        "only the unacknowledged vehicle is retried: {q:?}"
    );
    assert_eq!(q[0].0.as_str(), "auv2");
}

#[test]
fn gives_up_after_max_attempts() {
    let (mut h, _) = Harness::started(MISSION);
    h.ack("auv1", 1, Ok(()), 0.1);
    h.tick(0.5);
    h.tick(1.0);
    let out = h.tick(1.5);
    let r = find(&out, |w| matches!(w, What::Unacknowledged { attempts: 3 })).expect("gave up");
    assert_eq!(r.vehicle.as_ref().unwrap().as_str(), "auv2");
    assert_eq!(r.level, Level::Alarm);
    assert!(queries(&h.tick(5.0)).is_empty());
}

#[test]
fn nacks_are_reported_final_ones_not_retried() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    let out = h.ack("auv1", q[0].1, Err(NackReason::DepthLimit), 0.1);
    let r = find(&out, |w| {
        matches!(
            w,
            What::Nacked {
                permanent: true,
                reason: NackReason::DepthLimit,
                ..
            }
        )
    })
    .unwrap();
    assert_eq!(r.level, Level::Alarm);
    assert!(r.detail.contains("not retried"), "{}", r.detail);
    let out = h.ack("auv2", q[1].1, Err(NackReason::Failsafe), 0.1);
    assert!(
        find(&out, |w| matches!(
            w,
            What::Nacked {
                permanent: false,
                ..
            }
        ))
        .is_some()
    );
    let retried = queries(&h.tick(0.5));
    assert_eq!(retried.len(), 1);
    assert_eq!(retried[0].0.as_str(), "auv2");
}

#[test]
fn a_start_in_the_past_nack_retimes_the_rest_of_the_path() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    h.ack("auv1", q[0].1, Ok(()), 0.0);
    h.ack("auv2", q[1].1, Err(NackReason::StartInPast), 0.2);
    let retry = queries(&h.tick(1.0));
    let (_, _, a) = &retry[0];
    // Re-timed: new epoch now + lead, path advanced by the difference, same end.
    assert_eq!(a.start_epoch_s, 4.0);
    assert_eq!(a.start_epoch_s + a.duration_s, 3.0 + 20.0);
    assert_eq!(
        a.axes.z,
        Some(Reference::Ramp {
            value_at_zero: 1.0 + 0.05 * 1.0,
            slope_per_s: 0.05
        })
    );
}

#[test]
fn liveliness_loss_is_reported_at_once_and_a_restarted_agent_rejoins() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    h.ack("auv1", q[0].1, Ok(()), 0.0);
    h.ack("auv2", q[1].1, Ok(()), 0.0);
    for k in 0..40 {
        let t = 3.0 + k as f64 * 0.18;
        h.state("auv1", AgentMode::Tracking, 1.0, t);
        h.state("auv2", AgentMode::Tracking, 1.0 + 0.05 * (t - 3.0), t);
    }
    let t_kill = 3.0 + 40.0 * 0.18;
    let out = h.alive("auv2", false, t_kill);
    let r = find(&out, |w| {
        matches!(
            w,
            What::Lost {
                cause: LostCause::Liveliness
            }
        )
    })
    .expect("lost");
    assert_eq!(r.t_s, t_kill);
    assert!(
        r.detail.contains("last state at t = 10.02 s"),
        "{}",
        r.detail
    );
    // The other one carries on, without alerts.
    let out = h.state("auv1", AgentMode::Tracking, 1.0, t_kill + 0.18);
    assert!(reports(&out).is_empty(), "{out:?}");

    // The restarted agent (a new session) counts from 1 again; its first state says it has no
    // path (`idle`), so it gets the rest of its path.
    h.seq.retain(|k, _| !k.contains("auv2"));
    h.boots.insert("auv2".into(), 2);
    let out = h.alive("auv2", true, 15.0);
    assert!(find(&out, |w| matches!(w, What::Rejoined)).is_some());
    assert!(queries(&out).is_empty(), "the first state decides");
    let out = h.state("auv2", AgentMode::Idle, 0.0, 15.0);
    assert!(
        find(&out, |w| matches!(w, What::BadMessage { .. })).is_none(),
        "seq 1 accepted after the restart"
    );
    assert!(find(&out, |w| matches!(w, What::PathMissing)).is_some());
    let q = queries(&out);
    assert_eq!(q.len(), 1);
    let a = &q[0].2;
    assert_eq!(a.start_epoch_s, 18.0);
    assert_eq!(a.duration_s, 5.0, "the same end as planned (t = 23 s)");
    assert_eq!(
        a.axes.z,
        Some(Reference::Ramp {
            value_at_zero: 1.0 + 0.05 * 15.0,
            slope_per_s: 0.05
        })
    );
    let out = h.ack("auv2", q[0].1, Ok(()), 15.2);
    assert!(
        find(
            &out,
            |w| matches!(w, What::Acked { start_epoch_s, .. } if *start_epoch_s == 18.0)
        )
        .is_some()
    );
    let s = h.shore.summary();
    assert_eq!((s.vehicles[1].times_lost, s.vehicles[1].rejoins), (1, 1));
}

#[test]
fn silence_makes_a_vehicle_lost_within_the_limit() {
    let (mut h, out) = Harness::started(MISSION);
    for (v, seq, _) in queries(&out) {
        h.ack(v.as_str(), seq, Ok(()), 0.1);
    }
    let mut t = 3.0;
    for _ in 0..10 {
        h.state("auv1", AgentMode::Tracking, 1.0, t);
        h.state("auv2", AgentMode::Tracking, 1.0, t);
        t += 0.18;
    }
    let last = t - 0.18;
    let mut lost_at = None;
    for _ in 0..10 {
        let out = h.state("auv1", AgentMode::Tracking, 1.0, t);
        if let Some(r) = find(&out, |w| {
            matches!(
                w,
                What::Lost {
                    cause: LostCause::Silence
                }
            )
        }) {
            assert_eq!(r.vehicle.as_ref().unwrap().as_str(), "auv2");
            lost_at = Some(r.t_s);
            break;
        }
        t += 0.18;
    }
    let lost_at = lost_at.expect("auv2 reported lost");
    assert!(
        lost_at - last > 0.6 && lost_at - last <= 0.6 + 0.18 + 1e-9,
        "{}",
        lost_at - last
    );
    // Its states resume: the same process carries on.
    let out = h.state("auv2", AgentMode::Tracking, 1.0, t + 0.18);
    assert!(find(&out, |w| matches!(w, What::Rejoined)).is_some());
}

#[test]
fn tracking_error_alerts_after_settling_and_recovers() {
    let (mut h, out) = Harness::started(MISSION);
    for (v, seq, _) in queries(&out) {
        h.ack(v.as_str(), seq, Ok(()), 0.1);
    }
    // Before the epoch plus settle_s, errors are not judged.
    assert!(reports(&h.state("auv1", AgentMode::Tracking, 3.0, 3.5)).is_empty());
    let out = h.state("auv1", AgentMode::Tracking, 1.5, 4.5);
    let r = find(&out, |w| {
        matches!(w, What::TrackingError { axis: Axis::Z, .. })
    })
    .expect("alert");
    assert_eq!(r.level, Level::Warn);
    assert!(r.detail.contains("|e_z| = 0.500 m > 0.3"), "{}", r.detail);
    assert!(
        reports(&h.state("auv1", AgentMode::Tracking, 1.5, 4.7)).is_empty(),
        "one alert per excursion"
    );
    assert!(
        reports(&h.state("auv1", AgentMode::Tracking, 1.27, 4.9)).is_empty(),
        "hysteresis"
    );
    let out = h.state("auv1", AgentMode::Tracking, 1.1, 5.1);
    assert!(
        find(&out, |w| matches!(
            w,
            What::TrackingRecovered { axis: Axis::Z, .. }
        ))
        .is_some()
    );
    let s = h.shore.summary();
    let e = &s.vehicles[0].errors[0];
    assert_eq!((e.axis, e.samples), (Axis::Z, 4));
    assert!((e.max_abs - 0.5).abs() < 1e-12);
}

#[test]
fn failsafe_transitions_raise_alerts() {
    let (mut h, _) = Harness::started(MISSION);
    let key = "shoal/lab/auv1/failsafe".to_string();
    let send = |h: &mut Harness, to, cause, alarm, t| {
        let hd = h.header("auv1", &key, t);
        let body = FailsafeTransition {
            from: FailsafeMode::Nominal,
            to,
            cause,
            alarm,
            active: vec![],
            detail: "test".into(),
        };
        h.shore.handle(
            Event::Sample {
                key: key.clone(),
                payload: encode(&hd, &body).unwrap(),
            },
            t,
        )
    };
    let out = send(
        &mut h,
        FailsafeMode::Hold,
        FailsafeCause::ShoreLinkLost,
        false,
        5.0,
    );
    let r = find(&out, |w| {
        matches!(
            w,
            What::FailsafeEntered {
                mode: FailsafeMode::Hold,
                ..
            }
        )
    })
    .unwrap();
    assert_eq!(r.level, Level::Warn);
    let out = send(
        &mut h,
        FailsafeMode::Stopped,
        FailsafeCause::NonFiniteOutput,
        true,
        6.0,
    );
    assert_eq!(
        find(&out, |w| matches!(w, What::FailsafeEntered { .. }))
            .unwrap()
            .level,
        Level::Alarm
    );
    let out = send(
        &mut h,
        FailsafeMode::Nominal,
        FailsafeCause::OperatorResume,
        false,
        7.0,
    );
    assert!(find(&out, |w| matches!(w, What::FailsafeCleared { .. })).is_some());
}

#[test]
fn the_mission_ends_when_every_vehicle_is_done() {
    let (mut h, out) = Harness::started(MISSION);
    for (v, seq, _) in queries(&out) {
        h.ack(v.as_str(), seq, Ok(()), 0.1);
    }
    let out = h.state("auv1", AgentMode::Done, 1.0, 23.0);
    assert!(find(&out, |w| matches!(w, What::VehicleDone)).is_some());
    assert!(summary(&out).is_none());
    let out = h.state("auv2", AgentMode::Done, 2.0, 23.1);
    let s = summary(&out).expect("finished");
    assert!(s.success);
    assert!(s.vehicles.iter().all(|v| v.outcome == Outcome::Completed));
    assert!(
        find(&out, |w| matches!(
            w,
            What::MissionComplete { success: true }
        ))
        .is_some()
    );
    assert!(h.shore.is_finished());
    assert!(h.tick(30.0).is_empty(), "nothing after the end");
}

#[test]
fn the_mission_ends_after_the_grace_period_with_honest_outcomes() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    h.ack("auv1", q[0].1, Ok(()), 0.1);
    h.ack("auv2", q[1].1, Ok(()), 0.1);
    h.state("auv1", AgentMode::Done, 1.0, 23.0);
    h.alive("auv2", false, 10.0);
    assert!(summary(&h.tick(24.9)).is_none());
    let out = h.tick(25.0);
    let s = summary(&out).expect("ended at the last end + finish_grace_s");
    assert!(!s.success);
    assert_eq!(s.vehicles[0].outcome, Outcome::Completed);
    assert_eq!(s.vehicles[1].outcome, Outcome::Lost);
}

#[test]
fn missing_vehicles_after_the_timeout() {
    let text = format!("{MISSION}\n[discovery]\ntimeout_s = 5.0\nmin_vehicles = 1\n");
    let mut h = Harness::new(&text);
    h.alive("auv1", true, 0.0);
    assert!(queries(&h.tick(4.9)).is_empty());
    let out = h.tick(5.0);
    assert_eq!(
        find(&out, |w| matches!(w, What::NotDiscovered))
            .unwrap()
            .vehicle
            .as_ref()
            .unwrap()
            .as_str(),
        "auv2"
    );
    assert_eq!(queries(&out).len(), 1);
    // The latecomer is registered, not assigned: the plan was made without it.
    assert!(
        queries(&h.alive("auv2", true, 6.0))
            .iter()
            .all(|(v, _, _)| v.as_str() == "auv1")
    );

    let text = format!("{MISSION}\n[discovery]\ntimeout_s = 5.0\n");
    let mut h = Harness::new(&text);
    h.alive("auv1", true, 0.0);
    let out = h.tick(5.0);
    assert!(
        find(&out, |w| matches!(w, What::MissionRejected))
            .unwrap()
            .detail
            .contains("only 1 of 2")
    );
    assert_eq!(
        summary(&out).unwrap().vehicles[1].outcome,
        Outcome::NotStarted
    );
}

#[test]
fn conflicting_paths_are_rejected_or_shifted() {
    let close = MISSION.replace("[5.0, 0.0]", "[0.2, 0.0]");
    let rejecting = format!("{close}\n[deconfliction]\nstrategy = \"reject\"\n");
    let (_, out) = Harness::started(&rejecting);
    let r = find(&out, |w| matches!(w, What::MissionRejected)).expect("rejected");
    assert!(r.detail.contains("`auv1` and `auv2`"), "{}", r.detail);
    assert!(queries(&out).is_empty());
    assert!(summary(&out).is_some());

    // auv2 dives from 1 m at 5 cm/s: after a delay it is still at 1 m while auv1 is there —
    // no delay clears it, so even time-shift refuses. With auv2 starting deeper, the delay
    // does not matter and the plan is accepted unshifted.
    let (_, out) = Harness::started(&close);
    assert!(find(&out, |w| matches!(w, What::MissionRejected)).is_some());
    let deeper = close.replace("value_at_zero = 1.0", "value_at_zero = 3.0");
    let (_, out) = Harness::started(&deeper);
    assert_eq!(queries(&out).len(), 2);
}

#[test]
fn time_shifted_vehicles_get_a_later_epoch() {
    // Two vehicles crossing at the origin 5 s after the start: the second is delayed.
    let text = r#"
mission = "m1"
fleet = "lab"
duration_s = 10.0
[deconfliction]
safety_distance_m = 1.0
[[vehicles]]
id = "north"
path.x = { kind = "ramp", value_at_zero = -5.0, slope_per_s = 1.0 }
path.y = { kind = "constant", value = 0.0 }
path.z = { kind = "constant", value = 2.0 }
[[vehicles]]
id = "east"
path.x = { kind = "constant", value = 0.0 }
path.y = { kind = "ramp", value_at_zero = -5.0, slope_per_s = 1.0 }
path.z = { kind = "constant", value = 2.0 }
"#;
    let mut h = Harness::new(text);
    h.alive("north", true, 0.0);
    let out = h.alive("east", true, 0.0);
    let q = queries(&out);
    assert_eq!(q.len(), 2);
    let epoch = |name: &str| {
        q.iter()
            .find(|(v, _, _)| v.as_str() == name)
            .unwrap()
            .2
            .start_epoch_s
    };
    assert_eq!(epoch("north"), 3.0);
    assert_eq!(epoch("east"), 5.0, "delayed by 2 s");
    let planned = find(&out, |w| matches!(w, What::MissionPlanned { .. })).unwrap();
    assert!(planned.detail.contains("delayed"), "{}", planned.detail);
}

#[test]
fn bad_payloads_are_reported_never_fatal() {
    let (mut h, _) = Harness::started(MISSION);
    let out = h.shore.handle(
        Event::Sample {
            key: "shoal/lab/auv1/state".into(),
            payload: b"{\"v\":2}".to_vec(),
        },
        3.0,
    );
    let r = find(&out, |w| matches!(w, What::BadMessage { .. })).unwrap();
    assert!(r.detail.contains("version 2"), "{}", r.detail);
    let out = h.shore.handle(
        Event::Sample {
            key: "not/a/key".into(),
            payload: vec![],
        },
        3.0,
    );
    assert!(find(&out, |w| matches!(w, What::BadMessage { .. })).is_some());
    // A replayed state.
    h.state("auv1", AgentMode::Idle, 1.0, 3.1);
    h.seq.insert("shoal/lab/auv1/state".into(), 0);
    let out = h.state("auv1", AgentMode::Idle, 1.0, 3.2);
    assert!(
        find(&out, |w| matches!(w, What::BadMessage { .. }))
            .unwrap()
            .detail
            .contains("replayed")
    );
    // Tank traffic and the clock are not judged.
    let out = h.shore.handle(
        Event::Sample {
            key: "shoal/lab/tank/auv1/sensors".into(),
            payload: b"garbage".to_vec(),
        },
        3.3,
    );
    assert!(reports(&out).is_empty());
    assert_eq!(h.shore.summary().bad_messages, 3);
}

#[test]
fn a_reply_error_is_retried_and_a_stray_ack_is_refused() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    let out = h.shore.handle(
        Event::Reply {
            vehicle: v("auv1"),
            seq: q[0].1,
            reply: Err("timeout".into()),
        },
        0.1,
    );
    assert!(reports(&out).is_empty());
    assert_eq!(queries(&h.tick(0.5)).len(), 2);
    // An ack that answers another request number.
    let key = "shoal/lab/auv1/path";
    let hd = h.header("auv1", key, 0.6);
    let body = Ack {
        request_kind: Kind::Command,
        request_seq: 99,
        mission_id: None,
        accepted: true,
        reason: None,
        detail: String::new(),
    };
    let out = h.shore.handle(
        Event::Reply {
            vehicle: v("auv1"),
            seq: q[0].1,
            reply: Ok(encode(&hd, &body).unwrap()),
        },
        0.6,
    );
    assert!(find(&out, |w| matches!(w, What::BadMessage { .. })).is_some());
}

#[test]
fn reports_serialise_as_flat_json() {
    let r = Report {
        t_s: 1.5,
        level: Level::Alarm,
        vehicle: Some(v("auv2")),
        what: What::Lost {
            cause: LostCause::Liveliness,
        },
        detail: "gone".into(),
    };
    assert_eq!(
        serde_json::to_string(&r).unwrap(),
        r#"{"t_s":1.5,"level":"alarm","vehicle":"auv2","event":"lost","cause":"liveliness","detail":"gone"}"#
    );
}

#[test]
fn time_never_runs_backwards_and_nan_is_ignored() {
    let mut h = Harness::new(MISSION);
    assert!(
        h.shore.handle(Event::Tick, f64::NAN).is_empty(),
        "no time yet"
    );
    h.alive("auv1", true, 5.0);
    let out = h.alive("auv2", true, 1.0);
    let planned = find(&out, |w| matches!(w, What::MissionPlanned { .. })).unwrap();
    assert_eq!(planned.t_s, 5.0);
}

proptest! {
    /// Whatever arrives on whatever key, the shore answers with reports, never a panic.
    #[test]
    fn arbitrary_payloads_never_panic(
        topic in prop::sample::select(vec!["state", "telemetry", "failsafe", "path", "cmd", "alive"]),
        vehicle in "[a-z0-9]{1,8}",
        payload in prop::collection::vec(any::<u8>(), 0..300),
        t in -1e3f64..1e3,
    ) {
        let (mut h, _) = Harness::started(MISSION);
        let key = format!("shoal/lab/{vehicle}/{topic}");
        let _ = h.shore.handle(Event::Sample { key, payload: payload.clone() }, t);
        let _ = h.shore.handle(Event::Reply { vehicle: v("auv1"), seq: 1, reply: Ok(payload) }, t);
    }
}

// ---------------------------------------------------------------------------------------------
// The journal and resuming from it

/// The last journal snapshot among `actions`, through its file format (JSON) and back.
fn journal_of(actions: &[Action]) -> Option<Journal> {
    actions.iter().rev().find_map(|a| match a {
        Action::Journal(j) => {
            let text = serde_json::to_string(j.as_ref()).unwrap();
            Some(serde_json::from_str(&text).unwrap())
        }
        _ => None,
    })
}

/// A harness whose shore resumed from `journal` (its agents' sequence numbers carry on).
fn resumed(text: &str, journal: &Journal, agents: &Harness) -> Harness {
    Harness {
        shore: Shore::resume(mission(text), journal).unwrap_or_else(|e| panic!("{e}")),
        seq: agents.seq.clone(),
        boots: agents.boots.clone(),
    }
}

#[test]
fn the_journal_is_written_after_every_change_that_matters() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    let planned = journal_of(&out).expect("the plan and the queries are journaled");
    assert_eq!(planned.start_epoch_s, Some(3.0));
    assert_eq!(planned.planned_t_s, Some(0.0));
    assert_eq!(planned.mission.as_str(), "m1");
    assert_eq!(planned.mission_hash, mission(MISSION).source_hash);
    assert_eq!(planned.vehicles.len(), 2);
    let sent = planned.vehicles[0].sent.as_ref().expect("sent");
    assert_eq!((sent.seq, sent.tau_offset_s), (q[0].1, 0.0));
    assert_eq!(sent.assignment, q[0].2);
    assert_ne!(sent.boot, 0, "the shore's session id");
    assert!(planned.vehicles.iter().all(|v| v.assign == Assign::Pending));

    // A tick that changes nothing writes nothing.
    assert!(journal_of(&h.tick(0.1)).is_none());
    let out = h.ack("auv1", q[0].1, Ok(()), 0.2);
    let snap = journal_of(&out).expect("an ack is journaled");
    let v1 = &snap.vehicles[0];
    assert_eq!(v1.assign, Assign::Acked);
    let a = v1.acked.as_ref().unwrap();
    assert_eq!((a.seq, a.boot, a.acked_t_s), (q[0].1, sent.boot, Some(0.2)));
    assert_eq!(a.assignment.start_epoch_s, 3.0);
    // A state that changes no outcome is not.
    assert!(journal_of(&h.state("auv1", AgentMode::Waiting, 1.0, 0.3)).is_none());
    h.ack("auv2", q[1].1, Ok(()), 0.4);
    let out = h.state("auv1", AgentMode::Done, 1.0, 23.0);
    assert!(journal_of(&out).unwrap().vehicles[0].done);
    let out = h.alive("auv2", false, 23.1);
    assert_eq!(journal_of(&out).unwrap().vehicles[1].times_lost, 1);
    let out = h.tick(25.0);
    let s = summary(&out).expect("ended");
    let last = journal_of(&out).expect("the end is journaled");
    assert_eq!(last.finished.as_ref(), Some(s));
    assert_eq!(last.start_epoch_s, Some(3.0));
    assert_eq!(last.vehicles[0].acked.as_ref().unwrap().tau_offset_s, 0.0);
    assert_eq!(last.vehicles[0].sent.as_ref().unwrap().seq, q[0].1);
    // First, before the reports it backs and the Finished action the shell stops at.
    assert!(matches!(out[0], Action::Journal(_)), "{out:?}");
}

#[test]
fn a_resumed_shore_keeps_the_epoch_and_does_not_assign_acknowledged_paths_again() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    h.ack("auv1", q[0].1, Ok(()), 0.1);
    let out = h.ack("auv2", q[1].1, Ok(()), 0.2);
    let journal = journal_of(&out).unwrap();
    h.state("auv1", AgentMode::Tracking, 1.0, 5.0);

    // Killed at t = 5; started again at t = 8 with the same mission.
    let mut r = resumed(MISSION, &journal, &h);
    assert_eq!(r.shore.start_epoch_s(), Some(3.0));
    let mut out = r.alive("auv1", true, 8.0);
    out.extend(r.alive("auv2", true, 8.0));
    let rep = find(&out, |w| matches!(w, What::Resumed { .. })).expect("reported");
    assert_eq!(
        rep.what,
        What::Resumed {
            written_t_s: 0.2,
            start_epoch_s: Some(3.0)
        }
    );
    assert!(
        rep.detail.contains("at fleet time t = 8.00 s"),
        "{}",
        rep.detail
    );
    assert!(find(&out, |w| matches!(w, What::MissionPlanned { .. })).is_none());
    assert!(queries(&out).is_empty(), "no path sent again");
    // Heartbeats go out, from a new session (the agents' guards accept it).
    let hb = out.iter().find_map(|a| match a {
        Action::Publish { payload, .. } => Some(decode::<shoal_msgs::Heartbeat>(payload).unwrap()),
        _ => None,
    });
    let hb = hb.expect("a heartbeat");
    assert_ne!(
        hb.header.boot,
        journal.vehicles[0].acked.as_ref().unwrap().boot
    );
    assert!(queries(&r.tick(12.0)).is_empty(), "and never retried");
    let snap = r.shore.journal();
    assert_eq!(
        snap.vehicles[0].sent, journal.vehicles[0].sent,
        "the history kept"
    );
    assert_eq!(snap.vehicles[0].acked, journal.vehicles[0].acked);

    // Tracking against the journaled path, to the end: the mission completes.
    let out = r.state("auv1", AgentMode::Tracking, 1.0, 13.0);
    assert!(find(&out, |w| matches!(w, What::TrackingError { .. })).is_none());
    r.state("auv1", AgentMode::Done, 1.0, 23.0);
    let out = r.state("auv2", AgentMode::Done, 2.0, 23.1);
    let s = summary(&out).expect("finished");
    assert!(s.success, "{s:?}");
    assert_eq!(s.start_epoch_s, Some(3.0));
    assert!(s.vehicles.iter().all(|v| v.start_epoch_s == Some(3.0)));
    assert_eq!(s.vehicles[0].attempts, 1, "attempts carried on");
    assert_eq!(s.vehicles[0].errors[0].samples, 1, "statistics start again");
}

#[test]
fn a_pending_assignment_is_sent_again_as_it_was_or_the_rest_of_it() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    let out = h.ack("auv1", q[0].1, Ok(()), 0.1);
    let journal = journal_of(&out).unwrap();
    let old_boot = journal.vehicles[1].sent.as_ref().unwrap().boot;

    // Resumed before the epoch: auv2 gets the very assignment it may already have accepted.
    let mut r = resumed(MISSION, &journal, &h);
    let mut out = r.alive("auv1", true, 1.0);
    out.extend(r.alive("auv2", true, 1.0));
    let again = queries(&out);
    assert_eq!(again.len(), 1, "{again:?}");
    assert_eq!(again[0].0.as_str(), "auv2");
    assert_eq!(again[0].2, q[1].2, "same epoch, same path");
    let env = out
        .iter()
        .find_map(|a| match a {
            Action::Query { payload, .. } => decode::<PathAssignment>(payload).ok(),
            _ => None,
        })
        .unwrap();
    assert_ne!(env.header.boot, old_boot, "a new session of the shore");
    assert_eq!(env.header.seq, 1, "which counts from 1");
    let out = r.ack("auv2", again[0].1, Ok(()), 1.1);
    assert!(find(&out, |w| matches!(w, What::Acked { .. })).is_some());

    // Resumed after the epoch: the rest of the path from a new epoch.
    let mut r = resumed(MISSION, &journal, &h);
    let mut out = r.alive("auv1", true, 10.0);
    out.extend(r.alive("auv2", true, 10.0));
    let rest = queries(&out);
    assert_eq!(rest.len(), 1);
    assert_eq!(rest[0].2.start_epoch_s, 13.0);
    assert!(
        (rest[0].2.duration_s - 10.0).abs() < 1e-9,
        "{:?}",
        rest[0].2
    );
    let snap = journal_of(&out).unwrap();
    assert!((snap.vehicles[1].sent.as_ref().unwrap().tau_offset_s - 10.0).abs() < 1e-9);
}

#[test]
fn known_outcomes_are_kept_and_an_agent_without_its_path_gets_the_rest() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    h.ack("auv1", q[0].1, Ok(()), 0.1);
    let out = h.ack("auv2", q[1].1, Err(NackReason::DepthLimit), 0.2);
    let journal = journal_of(&out).unwrap();
    assert_eq!(journal.vehicles[1].assign, Assign::Refused);

    let mut r = resumed(MISSION, &journal, &h);
    let mut out = r.alive("auv1", true, 6.0);
    out.extend(r.alive("auv2", true, 6.0));
    assert!(
        queries(&out).is_empty(),
        "the refused vehicle is not asked again"
    );
    // auv1's agent restarted while the shore was away: it has no path.
    let out = r.state("auv1", AgentMode::Idle, 1.0, 6.1);
    assert!(find(&out, |w| matches!(w, What::PathMissing)).is_some());
    let rest = queries(&out);
    assert_eq!(rest.len(), 1);
    assert_eq!(rest[0].2.start_epoch_s, 6.1 + 3.0);
    // Only the first state decides: a later idle one is not a reason to send again.
    r.ack("auv1", rest[0].1, Ok(()), 6.2);
    assert!(queries(&r.state("auv1", AgentMode::Idle, 1.0, 6.3)).is_empty());
    let out = r.tick(25.0);
    let s = summary(&out).expect("ended");
    assert_eq!(s.vehicles[1].outcome, Outcome::Refused);
    assert_eq!(s.vehicles[1].nacks, 1);
}

#[test]
fn a_finished_journal_gives_a_finished_shore_and_another_mission_is_refused() {
    let (mut h, out) = Harness::started(MISSION);
    let q = queries(&out);
    h.ack("auv1", q[0].1, Ok(()), 0.1);
    let out = h.tick(25.0);
    let s = summary(&out).unwrap().clone();
    let journal = journal_of(&out).unwrap();

    let mut r = resumed(MISSION, &journal, &h);
    assert!(r.shore.is_finished());
    assert_eq!(r.shore.summary(), s);
    assert!(r.tick(26.0).is_empty());

    // The same name, another file content: refused, naming both files.
    let mut journal = journal;
    journal.source = Some("run/shore.journal.json".into());
    let other = Mission::parse(&MISSION.replace("20.0", "21.0"), Path::new("edited.toml")).unwrap();
    let err = Shore::resume(other, &journal).unwrap_err().to_string();
    assert!(
        err.contains("run/shore.journal.json")
            && err.contains("m.toml")
            && err.contains("edited.toml"),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// The operator

/// Both vehicles acknowledged and tracking until `t`.
fn tracking_until(t_end: f64) -> Harness {
    let (mut h, out) = Harness::started(MISSION);
    for (v, seq, _) in queries(&out) {
        h.ack(v.as_str(), seq, Ok(()), 0.1);
    }
    let mut t = 3.0;
    while t <= t_end {
        h.state("auv1", AgentMode::Tracking, 1.0, t);
        h.state("auv2", AgentMode::Tracking, 1.0 + 0.05 * (t - 3.0), t);
        t += 0.5;
    }
    h
}

#[test]
fn hold_pauses_the_path_and_resume_goes_on_from_where_it_stopped() {
    let mut h = tracking_until(8.0);
    let out = h.operator(Target::Vehicle(v("auv2")), CommandKind::Hold, 8.0);
    assert!(find(&out, |w| matches!(w, What::OperatorCommand { .. })).is_some());
    let c = commands(&out);
    assert_eq!(c.len(), 1);
    assert_eq!((c[0].0.as_str(), c[0].2), ("auv2", CommandKind::Hold));
    let out = h.cmd_ack("auv2", c[0].1, Ok(()), 8.1);
    assert!(find(&out, |w| matches!(w, What::CommandAccepted { .. })).is_some());
    let row = h
        .shore
        .fleet_table()
        .into_iter()
        .find(|r| r.vehicle == v("auv2"))
        .unwrap();
    assert_eq!(
        row.paused_tau_s,
        Some(5.0),
        "τ = 8 − 3 when the hold was sent"
    );

    // Held far past the planned end (t = 23 s + grace): the mission stays open.
    let mut t = 8.5;
    while t < 40.0 {
        h.state("auv1", AgentMode::Done, 1.0, t);
        let out = h.state("auv2", AgentMode::Failsafe, 1.25, t);
        assert!(
            summary(&out).is_none(),
            "finished at t = {t} with a paused vehicle"
        );
        h.tick(t);
        t += 0.5;
    }
    let out = h.operator(Target::Vehicle(v("auv2")), CommandKind::Resume, 40.0);
    let c = commands(&out);
    assert_eq!(c[0].2, CommandKind::Resume);
    assert!(
        queries(&out).is_empty(),
        "the path follows the resume's acceptance"
    );
    let out = h.cmd_ack("auv2", c[0].1, Ok(()), 40.1);
    let r = find(&out, |w| matches!(w, What::PathResumed { .. })).expect("resumed");
    assert!(
        matches!(r.what, What::PathResumed { tau_s, lag_s } if tau_s == 5.0 && (lag_s - 35.1).abs() < 1e-9),
        "{r:?}"
    );
    let q = queries(&out);
    assert_eq!(q.len(), 1);
    let a = &q[0].2;
    assert_eq!(a.start_epoch_s, 43.1, "start_lead_s ahead");
    assert_eq!(a.duration_s, 15.0, "the 15 s of path left after τ = 5 s");
    assert_eq!(
        a.axes.z,
        Some(Reference::Ramp {
            value_at_zero: 1.0 + 0.05 * 5.0,
            slope_per_s: 0.05
        }),
        "from where it paused, not from where the clock is"
    );
    h.ack("auv2", q[0].1, Ok(()), 40.2);
    let out = h.state("auv2", AgentMode::Done, 2.0, 58.2);
    assert!(find(&out, |w| matches!(w, What::VehicleDone)).is_some());
    let s = summary(&out).expect("every vehicle done");
    assert!(s.success, "{s:?}");
}

#[test]
fn fleet_abort_stops_every_vehicle_and_ends_the_mission() {
    let mut h = tracking_until(6.0);
    let out = h.operator(Target::Fleet, CommandKind::Abort, 6.0);
    let c = commands(&out);
    assert_eq!(c.len(), 2);
    assert!(c.iter().all(|(_, _, k)| *k == CommandKind::Abort));
    let out = h.cmd_ack("auv1", c[0].1, Ok(()), 6.1);
    assert!(summary(&out).is_none(), "auv2 has not answered");
    let out = h.cmd_ack("auv2", c[1].1, Ok(()), 6.1);
    let s = summary(&out).expect("both aborted");
    assert!(!s.success);
    assert!(
        s.vehicles.iter().all(|v| v.outcome == Outcome::Aborted),
        "{s:?}"
    );
}

#[test]
fn commands_are_retried_then_given_up_and_refusals_are_reported() {
    let mut h = tracking_until(5.0);
    let out = h.operator(Target::Vehicle(v("auv1")), CommandKind::Surface, 5.0);
    let first = commands(&out)[0].1;
    // Unanswered: sent again every retry_interval_s (0.5 s), three attempts in all.
    let mut seqs = vec![first];
    let mut gave_up = None;
    for k in 1..10 {
        let out = h.tick(5.0 + 0.5 * k as f64);
        seqs.extend(commands(&out).into_iter().map(|c| c.1));
        if let Some(r) = find(&out, |w| matches!(w, What::CommandUnacknowledged { .. })) {
            gave_up = Some(r.clone());
        }
    }
    assert_eq!(seqs.len(), 3, "{seqs:?}");
    assert!(
        seqs.windows(2).all(|w| w[1] > w[0]),
        "a fresh seq per attempt"
    );
    let r = gave_up.expect("given up");
    assert_eq!(r.level, Level::Alarm);
    // A late answer to a given-up command changes nothing.
    let out = h.cmd_ack("auv1", seqs[2], Ok(()), 10.1);
    assert!(find(&out, |w| matches!(w, What::CommandAccepted { .. })).is_none());

    // A refused resume is reported with the vehicle's reason; no path is sent.
    let out = h.operator(Target::Vehicle(v("auv1")), CommandKind::Resume, 11.0);
    let c = commands(&out)[0].1;
    let out = h.cmd_ack(
        "auv1",
        c,
        Err("active faults [DepthLimit] do not allow resuming"),
        11.1,
    );
    let r = find(&out, |w| matches!(w, What::CommandRefused { .. })).expect("refused");
    assert!(r.detail.contains("DepthLimit"), "{}", r.detail);
    assert!(queries(&out).is_empty());
    // An unknown vehicle is refused at the shore.
    let out = h.operator(Target::Vehicle(v("auv9")), CommandKind::Hold, 11.2);
    assert!(commands(&out).is_empty());
    assert!(find(&out, |w| matches!(w, What::CommandRefused { seq: 0, .. })).is_some());
}

#[test]
fn a_vehicle_back_after_a_cut_keeps_its_path() {
    let mut h = tracking_until(6.0);
    h.alive("auv2", false, 6.1);
    let out = h.alive("auv2", true, 9.0);
    assert!(find(&out, |w| matches!(w, What::Rejoined)).is_some());
    // The same process, still tracking: nothing is sent again.
    let out = h.state("auv2", AgentMode::Tracking, 1.3, 9.0);
    assert!(queries(&out).is_empty(), "{out:?}");
    let out = h.state("auv2", AgentMode::Tracking, 1.3, 9.5);
    assert!(queries(&out).is_empty());
}

#[test]
fn the_fleet_table_shows_who_is_where_and_why() {
    let mut h = tracking_until(13.0);
    h.operator(Target::Vehicle(v("auv1")), CommandKind::Hold, 13.0);
    let rows = h.shore.fleet_table();
    assert_eq!(rows.len(), 2);
    let r1 = &rows[0];
    assert_eq!(r1.vehicle, v("auv1"));
    assert_eq!(r1.operator, Some(CommandKind::Hold));
    assert!(r1.operator_pending);
    let r2 = &rows[1];
    assert_eq!(r2.link, "present");
    assert_eq!(r2.mode, Some(AgentMode::Tracking));
    assert!(
        (r2.progress.unwrap() - 0.5).abs() < 1e-9,
        "{:?}",
        r2.progress
    );
    assert!(r2.error_m.unwrap() < 1e-9);
    assert_eq!(r2.age_s, Some(0.0));
    let text = format_table(13.0, &rows);
    assert!(
        text.contains("auv1") && text.contains("hold (sent)"),
        "{text}"
    );
    assert!(text.contains("50%"), "{text}");
}

#[test]
fn an_actuator_fault_in_telemetry_is_raised_once() {
    let mut h = tracking_until(5.0);
    let key = "shoal/lab/auv1/telemetry".to_string();
    let send = |h: &mut Harness, t: f64, fault: bool| {
        let header = h.header("auv1", &key, t);
        let mut body = shoal_msgs::examples::telemetry();
        body.actuator_fault = fault.then(|| shoal_msgs::ActuatorFault {
            axis: shoal_msgs::Axis::Yaw,
            thruster: Some(0),
            since_s: 5.5,
            detail: "thruster 0 (front-right): it gave 4.1 N less than its mean command".into(),
        });
        let payload = encode(&header, &body).unwrap();
        h.shore.handle(
            Event::Sample {
                key: key.clone(),
                payload,
            },
            t,
        )
    };
    let out = send(&mut h, 5.4, false);
    assert!(find(&out, |w| matches!(w, What::ActuatorFault { .. })).is_none());
    let out = send(&mut h, 6.0, true);
    let r = find(&out, |w| {
        matches!(
            w,
            What::ActuatorFault {
                axis: shoal_msgs::Axis::Yaw,
                thruster: Some(0),
            }
        )
    })
    .expect("raised");
    assert_eq!(r.level, Level::Alarm);
    assert!(r.detail.contains("front-right"), "{}", r.detail);
    let out = send(&mut h, 7.0, true);
    assert!(
        find(&out, |w| matches!(w, What::ActuatorFault { .. })).is_none(),
        "once"
    );
}

/// Two vehicles split four lanes; `spare1` waits at the east edge.
const SPARE_MISSION: &str = r#"
mission = "m1"
fleet = "lab"
start_lead_s = 3.0

[monitor]
lost_after_s = 0.6
settle_s = 1.0
finish_grace_s = 2.0

[deconfliction]
safety_distance_m = 0.3
strategy = "time-shift"

[[surveys]]
vehicles = ["auv1", "auv2"]
lawnmower = { north_m = [-4.0, 4.0], east_m = [-2.0, 2.0], depth_m = 1.5, spacing_m = 1.0, speed_m_s = 0.25, turn_radius_m = 0.5 }

[[vehicles]]
id = "auv1"
start_ned_m = [-5.0, -1.5, 0.5]
start_yaw_rad = 0.0
hull_radius_m = 0.3

[[vehicles]]
id = "auv2"
start_ned_m = [-5.0, 0.5, 0.5]
start_yaw_rad = 0.0
hull_radius_m = 0.3

[[vehicles]]
id = "spare1"
spare = true
start_ned_m = [-5.0, 3.5, 0.5]
start_yaw_rad = 0.0
hull_radius_m = 0.3
"#;

impl Harness {
    /// A state with a position (north, east, down).
    fn state_at(&mut self, vehicle: &str, mode: AgentMode, ned: [f64; 3], t: f64) -> Vec<Action> {
        self.state_with(vehicle, mode, Some([ned[0], ned[1]]), ned[2], t)
    }
}

/// The spare mission under way until τ = `lane_end_s[lane] - before_end_s` of auv2's path:
/// both surveyors acked and reporting (auv2 at `auv2_ne`, or without a position), the spare
/// waiting; returns the harness, the epoch and that τ.
fn spare_mission_under_way(
    lane: usize,
    before_end_s: f64,
    auv2_ne: Option<[f64; 2]>,
) -> (Harness, f64, f64) {
    let mut h = Harness::new(SPARE_MISSION);
    let mut out = h.alive("spare1", true, 0.0);
    out.extend(h.alive("auv1", true, 0.0));
    out.extend(h.alive("auv2", true, 0.0));
    let q = queries(&out);
    let who: Vec<&str> = q.iter().map(|(v, _, _)| v.as_str()).collect();
    assert_eq!(who, ["auv1", "auv2"], "a spare gets no path of its own");
    let epoch = q[0].2.start_epoch_s;
    for (v, seq, _) in &q {
        h.ack(v.as_str(), *seq, Ok(()), 0.1);
    }
    let ends = lane_ends(&h, "auv2");
    assert_eq!(ends.len(), 2);
    let tau = ends[lane] - before_end_s;
    let mut t = epoch;
    while t < epoch + tau {
        h.state_at("auv1", AgentMode::Tracking, [0.0, -1.5, 1.5], t);
        match auv2_ne {
            Some([n, e]) => h.state_at("auv2", AgentMode::Tracking, [n, e, 1.5], t),
            None => h.state("auv2", AgentMode::Tracking, 1.5, t),
        };
        h.state_at("spare1", AgentMode::Idle, [-5.0, 3.4, 0.5], t);
        t += 0.2;
    }
    (h, epoch, tau)
}

fn lane_ends(h: &Harness, vehicle: &str) -> Vec<f64> {
    let m = h.shore.mission();
    m.vehicle(&v(vehicle))
        .unwrap()
        .survey
        .as_ref()
        .unwrap()
        .lane_end_s
        .clone()
}

fn taken_over(out: &[Action]) -> (&Report, &VehicleId, usize, usize, usize, f64) {
    let r = find(out, |w| matches!(w, What::TakenOver { .. })).expect("taken over");
    let What::TakenOver {
        by,
        first_lane,
        lanes,
        skipped_lanes,
        start_epoch_s,
    } = &r.what
    else {
        unreachable!()
    };
    (r, by, *first_lane, *lanes, *skipped_lanes, *start_epoch_s)
}

#[test]
fn a_spare_takes_over_the_lanes_a_lost_vehicle_had_not_finished() {
    // auv2, no position known, lost 5 s before the end of its second lane: the spare mows
    // that lane again, whole.
    let (mut h, epoch, tau) = spare_mission_under_way(1, 5.0, None);
    let t_lost = epoch + tau;
    let out = h.alive("auv2", false, t_lost);
    let (r, by, first_lane, lanes, skipped, start_epoch_s) = taken_over(&out);
    assert_eq!(r.vehicle.as_ref().map(|v| v.as_str()), Some("auv2"));
    assert_eq!(
        (by.as_str(), first_lane, lanes, skipped),
        ("spare1", 1, 1, 0),
        "{}",
        r.detail
    );
    assert_eq!(r.level, Level::Warn);
    assert!(start_epoch_s >= t_lost + 3.0 - 1e-9, "{}", r.detail);
    let q = queries(&out);
    assert_eq!(q.len(), 1);
    let (spare, seq, a) = &q[0];
    assert_eq!(spare.as_str(), "spare1");
    assert_eq!(a.start_epoch_s, start_epoch_s);
    // From where the spare said it was, to auv2's second lane (east 1.5 m) and along it.
    let refs = shoal_agent::path::to_reference_set(&a.axes).unwrap();
    let p0 = refs.sample(0.0);
    assert!((p0.axes[0].value + 5.0).abs() < 1e-6 && (p0.axes[1].value - 3.4).abs() < 1e-6);
    let part = h
        .shore
        .mission()
        .vehicle(&v("spare1"))
        .unwrap()
        .survey
        .clone()
        .unwrap();
    assert_eq!(part.lanes.cross_m, [1.5]);
    let end = refs.sample(a.duration_s);
    assert!(
        (end.axes[1].value - 1.5).abs() < 1e-6,
        "ends on the lane: {:?}",
        end.axes[1]
    );

    // The spare mows it; auv1 finishes; the mission succeeds with auv2's part done by spare1.
    h.ack("spare1", *seq, Ok(()), t_lost + 0.2);
    let t_end = a.start_epoch_s + a.duration_s;
    h.state_at("auv1", AgentMode::Done, [4.0, -0.5, 1.5], t_end - 1.0);
    // auv2 comes back meanwhile: its lanes are the spare's now, so it is told to surface.
    let out = h.alive("auv2", true, t_end - 0.5);
    assert!(
        find(
            &out,
            |w| matches!(w, What::BackAfterTakeover { by } if by.as_str() == "spare1")
        )
        .is_some()
    );
    let c = commands(&out);
    assert_eq!(c.len(), 1);
    assert_eq!((c[0].0.as_str(), c[0].2), ("auv2", CommandKind::Surface));
    let out = h.state_at("spare1", AgentMode::Done, [4.0, 1.5, 1.5], t_end);
    let s = summary(&out).expect("the mission ends when the spare is done");
    assert!(s.success, "{s:?}");
    let lost = s
        .vehicles
        .iter()
        .find(|x| x.vehicle.as_str() == "auv2")
        .unwrap();
    assert_eq!(lost.outcome, Outcome::TakenOver);
    assert_eq!(
        lost.taken_over_by.as_ref().map(|v| v.as_str()),
        Some("spare1")
    );
    let sp = s
        .vehicles
        .iter()
        .find(|x| x.vehicle.as_str() == "spare1")
        .unwrap();
    assert_eq!(sp.outcome, Outcome::Completed);
}

#[test]
fn the_spare_keeps_clear_of_where_the_lost_vehicle_was_last_seen() {
    // auv2 lost in the middle of its first lane (east 0.5 m), seen there: that lane passes
    // through where it holds and surfaces, so the spare mows only the second (1 m away, more
    // than both hulls and the safety distance: 0.9 m); the first stays undone.
    // Half a 5 m lane at 0.25 m/s before its end.
    let half_lane_s = 0.5 * 5.0 / 0.25;
    let (mut h, epoch, tau) = spare_mission_under_way(0, half_lane_s, Some([0.0, 0.5]));
    let out = h.alive("auv2", false, epoch + tau);
    let (r, by, first_lane, lanes, skipped, _) = taken_over(&out);
    assert_eq!(
        (by.as_str(), first_lane, lanes, skipped),
        ("spare1", 1, 1, 1),
        "{}",
        r.detail
    );
    assert_eq!(r.level, Level::Alarm);
    assert!(
        r.detail.contains("1 lane(s) from lane 0 left undone"),
        "{}",
        r.detail
    );
    assert!(
        r.detail
            .contains("lane 0 passes 0.00 m from where auv2 was last seen"),
        "{}",
        r.detail
    );
    let (_, seq, a) = queries(&out).remove(0);
    h.ack("spare1", seq, Ok(()), epoch + tau + 0.2);
    let t_end = a.start_epoch_s + a.duration_s;
    h.state_at("auv1", AgentMode::Done, [4.0, -0.5, 1.5], t_end - 1.0);
    let out = h.state_at("spare1", AgentMode::Done, [4.0, 1.5, 1.5], t_end);
    let s = summary(&out).expect("ended");
    assert!(!s.success, "a lane was left undone: {s:?}");
}

#[test]
fn without_a_free_spare_the_lanes_stay_undone_and_the_operator_is_told() {
    let (mut h, epoch, tau) = spare_mission_under_way(1, 5.0, None);
    // The spare is gone first: nobody can take over.
    h.alive("spare1", false, epoch + tau - 1.0);
    let out = h.alive("auv2", false, epoch + tau);
    let r = find(&out, |w| matches!(w, What::TakeoverImpossible)).expect("reported");
    assert_eq!(r.level, Level::Alarm);
    assert!(
        r.detail
            .contains("no spare of the mission is present and free"),
        "{}",
        r.detail
    );
    assert!(queries(&out).is_empty());
    // A vehicle lost after its last lane leaves nothing to take over.
    let (mut h, epoch, _) = spare_mission_under_way(1, 5.0, None);
    let ends = lane_ends(&h, "auv1");
    let out = h.alive("auv1", false, epoch + ends[1] + 0.5);
    let r = find(&out, |w| matches!(w, What::TakeoverImpossible)).expect("reported");
    assert!(
        r.detail.contains("had mown all its 2 lane(s)"),
        "{}",
        r.detail
    );
}

#[test]
fn a_resumed_shore_plans_the_same_takeover_again() {
    let (mut h, epoch, tau) = spare_mission_under_way(0, 10.0, Some([0.0, 0.5]));
    let out = h.alive("auv2", false, epoch + tau);
    let (_, seq, sent) = queries(&out).remove(0);
    let out = h.ack("spare1", seq, Ok(()), epoch + tau + 0.3);
    let journal = journal_of(&out).expect("journaled");
    let jv = journal
        .vehicles
        .iter()
        .find(|j| j.vehicle.as_str() == "spare1")
        .unwrap();
    assert_eq!(jv.takeover.as_ref().map(|t| t.of.as_str()), Some("auv2"));
    assert_eq!(jv.takeover.as_ref().unwrap().skipped_lanes, 1);
    let r = resumed(SPARE_MISSION, &journal, &h);
    let before = h.shore.mission().vehicle(&v("spare1")).unwrap();
    let after = r
        .shore
        .mission()
        .vehicle(&v("spare1"))
        .expect("planned again");
    assert_eq!(after.axes, before.axes);
    assert_eq!(after.axes, sent.axes);
    let s = r.shore.summary();
    let lost = s
        .vehicles
        .iter()
        .find(|x| x.vehicle.as_str() == "auv2")
        .unwrap();
    assert_eq!(
        lost.taken_over_by.as_ref().map(|v| v.as_str()),
        Some("spare1")
    );
}

#[test]
fn spares_are_checked_where_the_file_says_so() {
    let err = |text: &str| match Mission::parse(text, Path::new("m.toml")) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    let e = err(&SPARE_MISSION.replace(
        "id = \"spare1\"\nspare = true",
        "id = \"spare1\"\nspare = true\npath.z = { kind = \"constant\", value = 1.0 }",
    ));
    assert!(e.contains("vehicles[2].spare: a spare has no path"), "{e}");
    let e = err(&SPARE_MISSION.replace(
        "vehicles = [\"auv1\", \"auv2\"]",
        "vehicles = [\"auv1\", \"spare1\"]",
    ));
    assert!(
        e.contains("surveys[0].vehicles[1]: `spare1` is a spare"),
        "{e}"
    );
    let m = mission(SPARE_MISSION);
    assert_eq!(m.vehicles.len(), 2);
    assert_eq!(m.spares.len(), 1);
    assert_eq!(m.spares[0].start().ned_m, Some([-5.0, 3.5, 0.5]));
}

/// scenarios/fleet/spare as its system test runs it (tests/fleet_spare.rs), here without a
/// fleet: rov2 lost on its approach, every vehicle where it starts; the takeover is clear.
#[test]
fn the_spare_scenario_gives_both_lanes_to_the_spare() {
    let m = Mission::load("../../scenarios/fleet/spare/mission.toml").unwrap();
    let mut h = Harness {
        shore: Shore::new(m),
        seq: Default::default(),
        boots: Default::default(),
    };
    let mut out = h.alive("rov1", true, 0.0);
    out.extend(h.alive("rov2", true, 0.0));
    out.extend(h.alive("rov3", true, 0.0));
    let q = queries(&out);
    let epoch = q[0].2.start_epoch_s;
    for (v, seq, _) in &q {
        h.ack(v.as_str(), *seq, Ok(()), 0.1);
    }
    let mut t = 0.2;
    while t < epoch + 2.0 {
        h.state_at("rov1", AgentMode::Tracking, [-2.75, -2.25, 0.5], t);
        h.state_at("rov2", AgentMode::Tracking, [-2.75, 0.75, 0.5], t);
        h.state_at("rov3", AgentMode::Idle, [-1.25, 4.0, 0.6], t);
        t += 0.2;
    }
    let out = h.alive("rov2", false, t);
    let (r, by, first_lane, lanes, skipped, _) = taken_over(&out);
    assert_eq!(
        (by.as_str(), first_lane, lanes, skipped),
        ("rov3", 0, 2, 0),
        "{}",
        r.detail
    );
}

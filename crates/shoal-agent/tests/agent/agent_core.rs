//! The whole agent's logic without I/O: path assignment (ack / nack with reasons), mission
//! timing and progress, failsafe entries and exits, deadline accounting, controller faults.

use shoal_agent::{Agent, ControlStack, FailsafeConfig, MissionConfig, Response};
use shoal_control::{Autopilot, AutopilotConfig, ControllerKind};
use shoal_dynamics::{ThrusterSet, Vehicle, VehicleParams};
use shoal_msgs::{
    Actuation, AgentMode, Command, CommandKind, Envelope, FailsafeCause, FailsafeMode, Header,
    MissionId, NackReason, NodeId, PathAssignment, PathAxes, Reference, SensorSample,
};

fn stack() -> ControlStack {
    let vehicle = Vehicle::new(VehicleParams::builtin("lirmia3").unwrap());
    let thrusters = ThrusterSet::from_params(&vehicle.params.thrusters);
    let ap = Autopilot::new(
        AutopilotConfig::paper_depth_yaw(ControllerKind::Gsta),
        &vehicle,
    )
    .unwrap();
    ControlStack::new(ap, Some(thrusters))
}

fn agent(failsafe: FailsafeConfig) -> Agent {
    Agent::new(stack(), failsafe, MissionConfig::default(), 0.0).unwrap()
}

fn sample(tick: u64, t_s: f64, depth_m: f64, yaw_rad: f64) -> SensorSample {
    SensorSample {
        tick,
        t_s,
        depth_m: Some(depth_m),
        roll_rad: Some(0.0),
        pitch_rad: Some(0.0),
        yaw_rad: Some(yaw_rad),
        roll_rate_rad_s: None,
        pitch_rate_rad_s: None,
        yaw_rate_rad_s: Some(0.0),
        position_ned_m: None,
        velocity_body_m_s: None,
    }
}

fn env<M>(seq: u64, t_s: f64, body: M) -> Envelope<M> {
    Envelope {
        header: Header {
            sender: NodeId::shore(),
            boot: 1,
            seq,
            t_s,
        },
        body,
    }
}

fn depth_path(start: f64, duration: f64) -> PathAssignment {
    PathAssignment {
        mission_id: MissionId::new("m1").unwrap(),
        start_epoch_s: start,
        duration_s: duration,
        axes: PathAxes {
            z: Some(Reference::Sine {
                offset: 2.0,
                amplitude: 0.5,
                period_s: 20.0,
                phase_rad: 0.0,
            }),
            yaw: Some(Reference::Constant { value: 1.0 }),
            ..PathAxes::default()
        },
    }
}

/// Steps `a` from tick `k0` for `n` ticks of 0.18 s at a fixed reading.
fn run(a: &mut Agent, k0: u64, n: u64, depth: f64) -> Vec<shoal_msgs::FailsafeTransition> {
    let mut out = Vec::new();
    for k in k0..k0 + n {
        let t = k as f64 * 0.18;
        out.extend(a.on_sample(&sample(k, t, depth, 1.0), t));
        out.extend(a.control(k, t).transitions);
    }
    out
}

#[test]
fn a_path_is_acked_waits_for_its_epoch_tracks_and_finishes() {
    let mut a = agent(FailsafeConfig::default());
    assert_eq!(a.mode(), AgentMode::Idle);
    let ack = a.on_path(Ok(env(1, 0.0, depth_path(1.8, 3.6))), 0.0);
    assert!(ack.accepted && ack.reason.is_none(), "{ack:?}");
    assert_eq!(ack.request_seq, 1);
    assert_eq!(ack.mission_id.as_ref().unwrap().as_str(), "m1");
    run(&mut a, 0, 5, 2.0);
    assert_eq!(a.mode(), AgentMode::Waiting);
    run(&mut a, 5, 10, 2.0);
    assert_eq!(a.mode(), AgentMode::Tracking);
    let tel = a.telemetry();
    let p = tel.mission.expect("progress while tracking");
    assert!(p.fraction > 0.0 && p.fraction < 1.0, "{p:?}");
    assert!(p.tracking_error.z.is_some() && p.tracking_error.yaw.is_some());
    assert_eq!(tel.thrust_n.len(), 4);
    run(&mut a, 15, 20, 2.0);
    assert_eq!(a.mode(), AgentMode::Done);
    assert_eq!(a.telemetry().mission.unwrap().fraction, 1.0);
}

#[test]
fn bad_paths_are_nacked_with_the_reason() {
    let mut a = agent(FailsafeConfig::default());
    run(&mut a, 0, 3, 1.0);
    let now = a.now_s();
    let mut roll = depth_path(now, 10.0);
    roll.axes.roll = Some(Reference::Constant { value: 0.1 });
    let cases = [
        (roll, NackReason::UnsupportedAxis),
        (depth_path(now - 30.0, 10.0), NackReason::StartInPast),
        (depth_path(now + 1e6, 10.0), NackReason::StartTooLate),
        (
            PathAssignment {
                axes: PathAxes {
                    z: Some(Reference::Constant { value: 50.0 }),
                    ..PathAxes::default()
                },
                ..depth_path(now, 10.0)
            },
            NackReason::DepthLimit,
        ),
    ];
    for (i, (p, reason)) in cases.into_iter().enumerate() {
        let ack = a.on_path(Ok(env(10 + i as u64, now, p)), now);
        assert!(!ack.accepted, "{ack:?}");
        assert_eq!(ack.reason, Some(reason), "{}", ack.detail);
        assert!(!ack.detail.is_empty());
    }
    let replay = shoal_msgs::Error::Replayed {
        kind: shoal_msgs::Kind::PathAssignment,
        sender: "shore".into(),
        key: "shoal/f/v/path".into(),
        seq: 3,
        last: 9,
    };
    let ack = a.on_path(Err(replay), now);
    assert_eq!(ack.reason, Some(NackReason::Replayed));
    assert!(a.mission().is_none(), "nothing was accepted");
}

#[test]
fn sensor_loss_stops_the_vehicle_and_publishes_the_transition() {
    let mut a = agent(FailsafeConfig {
        sensor_timeout_s: 0.5,
        on_sensor_timeout: Response::Stop,
        ..FailsafeConfig::default()
    });
    assert!(run(&mut a, 0, 3, 1.0).is_empty());
    // Ticks go on (real-time timer) but no sample comes.
    let mut seen = Vec::new();
    for k in 3..10 {
        seen.extend(a.control(k, k as f64 * 0.18).transitions);
    }
    assert_eq!(seen.len(), 1, "{seen:?}");
    let t = &seen[0];
    assert_eq!(
        (t.from, t.to, t.cause),
        (
            FailsafeMode::Nominal,
            FailsafeMode::Stopped,
            FailsafeCause::SensorTimeout
        )
    );
    assert!(t.alarm);
    assert_eq!(a.mode(), AgentMode::Failsafe);
    let step = a.control(10, 1.8);
    assert_eq!(step.command.actuation, Actuation::ThrustN(vec![0.0; 4]));
    // A path is refused while in a failsafe.
    let ack = a.on_path(Ok(env(1, 1.8, depth_path(2.0, 5.0))), 1.8);
    assert_eq!(ack.reason, Some(NackReason::Failsafe));
    // Sensors back, operator resume: the exit is published too.
    a.on_sample(&sample(11, 1.98, 1.0, 1.0), 1.98);
    let (ack, tr) = a.on_command(
        Ok(env(
            2,
            1.98,
            Command {
                command: CommandKind::Resume,
            },
        )),
        1.98,
    );
    assert!(ack.accepted, "{ack:?}");
    assert_eq!(tr.len(), 1);
    assert_eq!(
        (tr[0].from, tr[0].to),
        (FailsafeMode::Stopped, FailsafeMode::Nominal)
    );
}

#[test]
fn the_depth_limit_makes_it_surface_along_a_ramp() {
    let mut a = agent(FailsafeConfig {
        max_depth_m: 3.0,
        on_depth_limit: Response::Surface,
        ascent_rate_m_s: 0.25,
        ..FailsafeConfig::default()
    });
    run(&mut a, 0, 2, 2.0);
    let tr = run(&mut a, 2, 1, 3.2);
    assert_eq!(tr.len(), 1, "{tr:?}");
    assert_eq!(
        (tr[0].to, tr[0].cause),
        (FailsafeMode::Surfacing, FailsafeCause::DepthLimit)
    );
    // The target rises at 0.25 m/s while the vehicle stays deep: the law pushes up
    // (negative body z force).
    let mut z = 0.0;
    for k in 3..12 {
        let t = k as f64 * 0.18;
        a.on_sample(&sample(k, t, 3.2, 1.0), t);
        z = a.control(k, t).output.wrench_body[2];
    }
    assert!(z < 0.0, "{z}");
    // At the surface: surfaced, thrusters at zero.
    let tr = run(&mut a, 12, 1, 0.2);
    assert!(tr.iter().any(|t| t.to == FailsafeMode::Surfaced), "{tr:?}");
    assert_eq!(
        a.control(13, 13.0 * 0.18).command.actuation,
        Actuation::ThrustN(vec![0.0; 4])
    );
}

#[test]
fn a_vehicle_heavier_than_water_holds_itself_at_the_surface() {
    // The same surfacing with `hold_at_surface` (set from the model for a heavy vehicle): at
    // the surface it keeps pushing up against its own weight, where a stopped one would sink.
    let mut a = agent(FailsafeConfig {
        max_depth_m: 3.0,
        on_depth_limit: Response::Surface,
        ascent_rate_m_s: 0.25,
        ..FailsafeConfig::default()
    })
    .hold_at_surface(true);
    run(&mut a, 0, 2, 2.0);
    run(&mut a, 2, 1, 3.2);
    let tr = run(&mut a, 3, 1, 0.2);
    assert!(tr.iter().any(|t| t.to == FailsafeMode::Surfaced), "{tr:?}");
    // It sinks slowly (1 cm a tick) past 0.45 m: the hold of surface_depth_m (0.3 m, the
    // default) pushes it back up.
    let mut z = 0.0;
    for k in 4..30 {
        let t = k as f64 * 0.18;
        let depth = 0.2 + 0.01 * (k - 4) as f64;
        a.on_sample(&sample(k, t, depth, 1.0), t);
        z = a.control(k, t).output.wrench_body[2];
    }
    assert!(z < 0.0, "{z}");
    // `stopped` stops the thrusters all the same.
    let (ack, _) = a.on_command(
        Ok(env(
            1,
            5.5,
            Command {
                command: CommandKind::Abort,
            },
        )),
        5.5,
    );
    assert!(ack.accepted);
    assert_eq!(
        a.control(31, 31.0 * 0.18).command.actuation,
        Actuation::ThrustN(vec![0.0; 4])
    );
}

#[test]
fn operator_hold_and_refusals() {
    let mut a = agent(FailsafeConfig::default());
    run(&mut a, 0, 2, 1.5);
    let (ack, tr) = a.on_command(
        Ok(env(
            1,
            0.4,
            Command {
                command: CommandKind::Hold,
            },
        )),
        0.4,
    );
    assert!(ack.accepted);
    assert_eq!(tr[0].to, FailsafeMode::Hold);
    assert_eq!(tr[0].cause, FailsafeCause::OperatorHold);
    let (ack, _) = a.on_command(
        Ok(env(
            2,
            0.4,
            Command {
                command: CommandKind::Abort,
            },
        )),
        0.4,
    );
    assert!(ack.accepted);
    assert_eq!(a.failsafe().mode(), FailsafeMode::Stopped);
    // From Stopped, a hold is refused: resume first.
    let (ack, tr) = a.on_command(
        Ok(env(
            3,
            0.4,
            Command {
                command: CommandKind::Hold,
            },
        )),
        0.4,
    );
    assert!(!ack.accepted && tr.is_empty());
    assert_eq!(ack.reason, Some(NackReason::Failsafe));
    assert!(ack.detail.contains("resume"), "{}", ack.detail);
}

#[test]
fn tick_gaps_are_missed_deadlines_and_too_many_surface() {
    let mut a = agent(FailsafeConfig {
        deadline_window: 10,
        deadline_miss_budget: 2,
        on_deadline_misses: Response::Surface,
        ..FailsafeConfig::default()
    });
    run(&mut a, 0, 2, 1.0);
    // Tick 1 → 3: one missed.
    a.on_sample(&sample(3, 0.54, 1.0, 1.0), 0.54);
    assert!(a.control(3, 0.54).transitions.is_empty());
    assert_eq!(a.missed_deadlines(), 1);
    // 3 → 6: two more, over the budget.
    a.on_sample(&sample(6, 1.08, 1.0, 1.0), 1.08);
    let tr = a.control(6, 1.08).transitions;
    assert_eq!(a.missed_deadlines(), 3);
    assert_eq!(tr.len(), 1, "{tr:?}");
    assert_eq!(
        (tr[0].to, tr[0].cause),
        (FailsafeMode::Surfacing, FailsafeCause::DeadlineMisses)
    );
}

#[test]
fn a_controller_fault_stops_with_an_alarm_and_zero_thrust_for_good() {
    let mut a = agent(FailsafeConfig::default());
    run(&mut a, 0, 3, 1.0);
    // Time going backwards is a controller fault.
    a.on_sample(&sample(3, 0.1, 1.0, 1.0), 0.1);
    let s = a.control(3, 0.1);
    assert!(
        s.output
            .fault
            .as_deref()
            .is_some_and(|f| f.contains("controller fault")),
        "{:?}",
        s.output.fault
    );
    assert_eq!(s.command.actuation, Actuation::ThrustN(vec![0.0; 4]));
    assert_eq!(s.transitions.len(), 1);
    assert!(s.transitions[0].alarm && s.transitions[0].to == FailsafeMode::Stopped);
    let later = run(&mut a, 4, 3, 1.0);
    assert!(later.is_empty());
    assert_eq!(
        a.control(8, 1.44).command.actuation,
        Actuation::ThrustN(vec![0.0; 4])
    );
}

#[test]
fn idle_holds_what_it_first_read() {
    let mut a = agent(FailsafeConfig::default());
    // Deeper than the first reading: the hold pushes down (positive body z), after a few
    // steps of the sliding-mode law building up.
    run(&mut a, 0, 1, 1.0);
    let mut z = 0.0;
    for k in 1..10 {
        let t = k as f64 * 0.18;
        a.on_sample(&sample(k, t, 0.8, 1.0), t);
        z = a.control(k, t).output.wrench_body[2];
    }
    assert!(z > 0.0, "{z}");
    assert!(a.state().is_some());
    assert_eq!(a.state().unwrap().mode, AgentMode::Idle);
}

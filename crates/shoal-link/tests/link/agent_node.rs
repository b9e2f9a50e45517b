//! The agent's Zenoh shell on loopback, with an in-memory hardware: real-time loop on its own
//! timer, path assignment by query (ack and nack), failsafe transitions published, liveliness;
//! and on the tank link in lockstep, samples handled on arrival.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use shoal_agent::hal::{HalError, Hardware};
use shoal_agent::{Agent, ControlStack, FailsafeConfig, MissionConfig, Response, Step, Timing};
use shoal_control::{Autopilot, AutopilotConfig, ControllerKind};
use shoal_dynamics::{ThrusterSet, Vehicle, VehicleParams};
use shoal_link::session::{self, CLOSE_TIMEOUT, OPEN_TIMEOUT};
use shoal_link::{AgentNode, NodeConfig, Outbox, Qos, Stop};
use shoal_msgs::{
    Ack, FailsafeCause, FailsafeMode, FailsafeTransition, FleetId, Freshness, Key, MissionId,
    NackReason, NodeId, PathAssignment, PathAxes, Reference, SensorSample, Sequencer, TankTopic,
    ThrustCommand, VehicleId, VehicleTopic, decode, encode,
};
use tokio::sync::mpsc;

struct Mock {
    samples: mpsc::Receiver<SensorSample>,
    steps: mpsc::UnboundedSender<Step>,
}

impl Hardware for Mock {
    async fn next_sample(&mut self) -> Result<Option<SensorSample>, HalError> {
        Ok(self.samples.recv().await)
    }
    async fn actuate(&mut self, step: &Step) -> Result<(), HalError> {
        self.steps
            .send(step.clone())
            .map_err(|_| HalError("test receiver gone".into()))
    }
}

fn wall() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

fn sample(t_s: f64) -> SensorSample {
    SensorSample {
        tick: 0,
        t_s,
        depth_m: Some(1.0),
        roll_rad: Some(0.0),
        pitch_rad: Some(0.0),
        yaw_rad: Some(0.5),
        roll_rate_rad_s: None,
        pitch_rate_rad_s: None,
        yaw_rate_rad_s: Some(0.0),
        position_ned_m: None,
        velocity_body_m_s: None,
    }
}

async fn ask(shore: &zenoh::Session, key: &str, bytes: Vec<u8>) -> Ack {
    let replies = shore
        .get(key)
        .payload(bytes)
        .timeout(Duration::from_secs(5))
        .await
        .unwrap();
    let reply = tokio::time::timeout(Duration::from_secs(5), replies.recv_async())
        .await
        .expect("a reply in time")
        .expect("a reply");
    decode::<Ack>(&reply.result().unwrap().payload().to_bytes())
        .unwrap()
        .body
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn real_time_agent_over_zenoh() {
    let fleet = FleetId::new("rt").unwrap();
    let id = VehicleId::new("auv1").unwrap();
    let (router, port) = session::open_loopback_router().await.unwrap();
    let vs = session::open(session::loopback_client(port).unwrap(), OPEN_TIMEOUT)
        .await
        .unwrap();
    let shore = session::open(session::loopback_client(port).unwrap(), OPEN_TIMEOUT)
        .await
        .unwrap();

    let vehicle = Vehicle::new(VehicleParams::builtin("lirmia3").unwrap());
    let mut cfg = AutopilotConfig::paper_depth_yaw(ControllerKind::Bbsc);
    cfg.period_s = 0.02;
    let stack = ControlStack::new(
        Autopilot::new(cfg, &vehicle).unwrap(),
        Some(ThrusterSet::from_params(&vehicle.params.thrusters)),
    );
    let failsafe = FailsafeConfig {
        sensor_timeout_s: 0.3,
        on_sensor_timeout: Response::Stop,
        ..FailsafeConfig::default()
    };
    let agent = Agent::new(stack, failsafe, MissionConfig::default(), wall()).unwrap();
    let (sample_tx, samples) = mpsc::channel(64);
    let (steps, mut step_rx) = mpsc::unbounded_channel();
    let config = NodeConfig {
        fleet: fleet.clone(),
        vehicle: id.clone(),
        timing: Timing::RealTime,
        period_s: 0.02,
        state_period_s: 0.1,
        telemetry_period_s: 0.5,
        freshness: Freshness::default(),
    };

    // The shore watches failsafe transitions and the token before the agent exists.
    let fs_key = Key::vehicle(&fleet, &id, VehicleTopic::Failsafe).to_string();
    let fs_sub = shore.declare_subscriber(fs_key).await.unwrap();
    let alive_key = Key::vehicle(&fleet, &id, VehicleTopic::Alive).to_string();
    let node = AgentNode::declare(&vs, config, agent, Mock { samples, steps })
        .await
        .unwrap();
    shoal_link::wait_alive(
        &shore,
        &alive_key,
        std::slice::from_ref(&alive_key),
        Duration::from_secs(10),
    )
    .await
    .unwrap();
    // A first sample is queued before the loop starts, so that the sensor watchdog's first
    // event is a reading however long the startup took.
    sample_tx.send(sample(wall())).await.unwrap();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(node.run(async move {
        let _ = stop_rx.await;
    }));

    // A sensor stream at 50 Hz; the agent's own timer drives commands. Wait for three of
    // them (bounded: 10 s of wall time).
    let mut sensor_clock = tokio::time::interval(Duration::from_millis(20));
    let three_commands = async {
        let mut n = 0;
        while n < 3 {
            tokio::select! {
                _ = sensor_clock.tick() => sample_tx.send(sample(wall())).await.unwrap(),
                s = step_rx.recv() => {
                    let s = s.expect("the node's step channel closed");
                    assert!(matches!(&s.command.actuation, shoal_msgs::Actuation::ThrustN(f) if f.len() == 4));
                    n += 1;
                }
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(10), three_commands)
        .await
        .expect("three commands within 10 s of sensor samples");

    // A path: accepted; one on an axis LIRMIA III cannot drive: refused, with the reason.
    let path_key = Key::vehicle(&fleet, &id, VehicleTopic::Path).to_string();
    let mut seq = Sequencer::new(NodeId::shore());
    let now = wall();
    let good = PathAssignment {
        mission_id: MissionId::new("dive").unwrap(),
        start_epoch_s: now + 0.5,
        duration_s: 10.0,
        axes: PathAxes {
            z: Some(Reference::Constant { value: 1.5 }),
            yaw: Some(Reference::Constant { value: 0.5 }),
            ..PathAxes::default()
        },
    };
    let first = seq.next(now);
    let ack = ask(&shore, &path_key, encode(&first, &good).unwrap()).await;
    assert!(ack.accepted, "{ack:?}");
    let mut bad = good.clone();
    bad.axes.roll = Some(Reference::Constant { value: 0.3 });
    let ack = ask(&shore, &path_key, encode(&seq.next(now), &bad).unwrap()).await;
    assert_eq!(ack.reason, Some(NackReason::UnsupportedAxis), "{ack:?}");
    // A replayed request (the first one again, same session) is refused as such; the same
    // number in another session is that session's first.
    let ack = ask(&shore, &path_key, encode(&first, &good).unwrap()).await;
    assert_eq!(ack.reason, Some(NackReason::Replayed), "{ack:?}");

    // Sensors stop: within the timeout the agent stops itself and says so on `failsafe`.
    let t = Instant::now();
    let fs = tokio::time::timeout(Duration::from_secs(5), fs_sub.recv_async())
        .await
        .expect("a failsafe transition in time")
        .unwrap();
    let tr: FailsafeTransition = decode(&fs.payload().to_bytes()).unwrap().body;
    assert_eq!(
        (tr.from, tr.to, tr.cause),
        (
            FailsafeMode::Nominal,
            FailsafeMode::Stopped,
            FailsafeCause::SensorTimeout
        )
    );
    assert!(t.elapsed() < Duration::from_secs(2));

    let _ = stop_tx.send(());
    let (report, _) = task.await.unwrap().unwrap();
    assert_eq!(report.path_requests, 3);
    assert_eq!(report.paths_accepted, 1);
    assert!(
        report
            .transitions
            .iter()
            .any(|t| t.cause == FailsafeCause::SensorTimeout)
    );
    for s in [vs, shore, router] {
        session::close(s, CLOSE_TIMEOUT).await;
    }
}

/// An agent on the tank link in lockstep ([`AgentNode::declare_on_tank`]): samples that come
/// before the tank's thrust subscriber exists are held, and answered in order, one command per
/// tick, once it appears; a sample from another sender is refused and not answered.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_agent_on_the_tank_link_answers_held_samples_in_order_once_the_tank_listens() {
    let fleet = FleetId::new("ls").unwrap();
    let id = VehicleId::new("auv1").unwrap();
    let (tank, port) = session::open_loopback_router().await.unwrap();
    let vs = session::open(session::loopback_client(port).unwrap(), OPEN_TIMEOUT)
        .await
        .unwrap();
    let vehicle = Vehicle::new(VehicleParams::builtin("lirmia3").unwrap());
    let cfg = AutopilotConfig::paper_depth_yaw(ControllerKind::Gsta);
    let period_s = cfg.period_s;
    let stack = ControlStack::new(
        Autopilot::new(cfg, &vehicle).unwrap(),
        Some(ThrusterSet::from_params(&vehicle.params.thrusters)),
    );
    let agent = Agent::new(
        stack,
        FailsafeConfig::default(),
        MissionConfig::default(),
        0.0,
    )
    .unwrap();
    let config = NodeConfig {
        fleet: fleet.clone(),
        vehicle: id.clone(),
        timing: Timing::Lockstep,
        period_s,
        state_period_s: 0.0,
        telemetry_period_s: 1.0,
        freshness: Freshness::default(),
    };
    let node = AgentNode::declare_on_tank(&vs, config, agent, Duration::from_secs(10))
        .await
        .unwrap();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(node.run(async move {
        let _ = stop_rx.await;
    }));

    // The tank's samples of ticks 0..3, and a forged one in between, before anyone listens
    // to the thrust key.
    let key = Key::tank(&fleet, &id, TankTopic::Sensors);
    let mut sensors = Outbox::declare(&tank, &key, NodeId::tank(), Qos::Lockstep)
        .await
        .unwrap();
    sensors.wait_matched(Duration::from_secs(10)).await.unwrap();
    let mut forged = Outbox::declare(&tank, &key, NodeId::from(&id), Qos::Lockstep)
        .await
        .unwrap();
    for tick in 0..3u64 {
        let t_s = tick as f64 * period_s;
        let mut s = sample(t_s);
        s.tick = tick;
        sensors.put(t_s, &s).await.unwrap();
        if tick == 1 {
            forged.put(t_s, &s).await.unwrap();
        }
    }
    let thrust_key = Key::tank(&fleet, &id, TankTopic::Thrust).to_string();
    let thrust = tank.declare_subscriber(thrust_key).await.unwrap();
    let mut ticks = Vec::new();
    while ticks.len() < 3 {
        let s = tokio::time::timeout(Duration::from_secs(10), thrust.recv_async())
            .await
            .expect("a command within 10 s")
            .unwrap();
        let cmd: ThrustCommand = decode(&s.payload().to_bytes()).unwrap().body;
        assert!(
            s.attachment().is_some(),
            "a control report with the command"
        );
        ticks.push(cmd.tick);
    }
    assert_eq!(ticks, [0, 1, 2]);
    let _ = stop_tx.send(());
    let (report, stop) = task.await.unwrap().unwrap();
    assert_eq!(stop, Stop::Shutdown);
    assert_eq!((report.samples, report.commands, report.refused), (3, 3, 1));
    assert!(
        thrust.try_recv().unwrap().is_none(),
        "the forged sample was answered"
    );
    for s in [vs, tank] {
        session::close(s, CLOSE_TIMEOUT).await;
    }
}

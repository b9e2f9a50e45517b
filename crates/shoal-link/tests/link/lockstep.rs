//! The tank link end to end on loopback: a router (the tank) and clients (agents), each with
//! its own session, synchronised on liveliness and matching, never on sleeps.

use std::time::Duration;

use shoal_link::session::{
    CLOSE_TIMEOUT, OPEN_TIMEOUT, close, loopback_client, open, open_loopback_router,
};
use shoal_link::{Received, TankLink, TankOptions, TankServer, World};
use shoal_msgs::ControlReport;
use shoal_msgs::{Actuation, FleetId, Key, SensorSample, ThrustCommand, VehicleId, VehicleTopic};

/// A world of `n` "vehicles" whose sample carries the tick in `depth_m` and that records what
/// it was commanded: per tick in lockstep (`log`), and in real time vehicle 0's every command
/// of each period as (arrival after t_k, thrust) (`periods`).
struct Echo {
    tick: u64,
    n_ticks: u64,
    n: usize,
    log: Vec<Vec<Option<Received>>>,
    periods: Vec<Vec<(f64, f64)>>,
}

impl World for Echo {
    fn tick(&self) -> u64 {
        self.tick
    }
    fn time_s(&self) -> f64 {
        self.tick as f64 * 0.1
    }
    fn period_s(&self) -> f64 {
        0.1
    }
    fn is_done(&self) -> bool {
        self.tick >= self.n_ticks
    }
    fn sense(&mut self) -> Vec<SensorSample> {
        (0..self.n)
            .map(|i| SensorSample {
                depth_m: Some(self.tick as f64 + i as f64 / 10.0),
                ..SensorSample::empty(self.tick, self.time_s())
            })
            .collect()
    }
    fn actuate(&mut self, commands: Vec<Option<Received>>) -> Result<(), String> {
        self.log.push(commands);
        self.tick += 1;
        Ok(())
    }
    fn actuate_timed(&mut self, commands: Vec<Vec<Received>>) -> Result<(), String> {
        let period = (commands[0].iter())
            .map(|c| match &c.command.actuation {
                Actuation::ThrustN(f) => (c.after_s, f[0]),
                Actuation::Wrench(_) => (c.after_s, f64::NAN),
            })
            .collect();
        self.periods.push(period);
        self.tick += 1;
        Ok(())
    }
}

/// An agent that answers each sample with one command per entry of `extras`, thrust =
/// [depth + extra], each with a report (`&[]`: it never answers).
async fn echo_agent(session: zenoh::Session, fleet: FleetId, id: VehicleId, extras: &[f64]) {
    let mut link = TankLink::declare(&session, &fleet, &id, Duration::from_secs(10))
        .await
        .unwrap();
    let _token = session
        .liveliness()
        .declare_token(Key::vehicle(&fleet, &id, VehicleTopic::Alive).to_string())
        .await
        .unwrap();
    while let Ok(Some(s)) = link.next_sample().await {
        for extra in extras {
            let cmd = ThrustCommand {
                tick: s.tick,
                t_s: s.t_s,
                actuation: Actuation::ThrustN(vec![s.depth_m.unwrap() + extra]),
            };
            let report = ControlReport {
                wrench_body: [s.t_s; 6],
                achieved_body: [0.0; 6],
                saturated: [false; 6],
                estimate: [0.0; 6],
                rate: [0.0; 6],
                fault: None,
            };
            link.send(&cmd, Some(&report)).await.unwrap();
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lockstep_round_trips_every_tick_for_every_vehicle() {
    let fleet = FleetId::new("t1").unwrap();
    let ids: Vec<VehicleId> = (0..3)
        .map(|i| VehicleId::new(format!("v{i}")).unwrap())
        .collect();
    let (tank, port) = open_loopback_router().await.unwrap();
    let mut agents = Vec::new();
    let mut sessions = Vec::new();
    for id in &ids {
        let s = open(loopback_client(port).unwrap(), OPEN_TIMEOUT)
            .await
            .unwrap();
        sessions.push(s.clone());
        agents.push(tokio::spawn(echo_agent(
            s,
            fleet.clone(),
            id.clone(),
            &[0.0],
        )));
    }
    let mut server = TankServer::declare(&tank, &fleet, &ids, TankOptions::lockstep())
        .await
        .unwrap();
    server.wait_for_agents().await.unwrap();
    let mut world = Echo {
        tick: 0,
        n_ticks: 50,
        n: 3,
        log: Vec::new(),
        periods: Vec::new(),
    };
    let stats = server.run(&mut world, |_| {}).await.unwrap();
    assert_eq!(stats.ticks, 50);
    assert_eq!(stats.missed_deadlines, 0, "{stats:?}");
    assert_eq!(stats.refused, 0);
    assert_eq!(stats.latency_us.len(), 150);
    for (k, cmds) in world.log.iter().enumerate() {
        for (i, c) in cmds.iter().enumerate() {
            let c = c.as_ref().expect("every vehicle answered");
            assert_eq!(c.command.tick, k as u64);
            assert_eq!(
                c.command.actuation,
                Actuation::ThrustN(vec![k as f64 + i as f64 / 10.0])
            );
            assert_eq!(c.report.as_ref().unwrap().wrench_body[0], k as f64 * 0.1);
        }
    }
    let p50 = stats.latency_quantile_us(0.5).unwrap();
    let p99 = stats.latency_quantile_us(0.99).unwrap();
    assert!(p50 <= p99);
    for a in agents {
        a.abort();
    }
    for s in sessions {
        close(s, CLOSE_TIMEOUT).await;
    }
    close(tank, CLOSE_TIMEOUT).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_agent_misses_its_deadlines_and_the_tank_goes_on() {
    let fleet = FleetId::new("t2").unwrap();
    let ids = [
        VehicleId::new("talks").unwrap(),
        VehicleId::new("silent").unwrap(),
    ];
    let (tank, port) = open_loopback_router().await.unwrap();
    let mut sessions = Vec::new();
    for (id, extras) in ids.iter().zip([&[0.0][..], &[]]) {
        let s = open(loopback_client(port).unwrap(), OPEN_TIMEOUT)
            .await
            .unwrap();
        sessions.push(s.clone());
        tokio::spawn(echo_agent(s, fleet.clone(), id.clone(), extras));
    }
    let options = TankOptions {
        deadline: Duration::from_millis(20),
        ..TankOptions::lockstep()
    };
    let mut server = TankServer::declare(&tank, &fleet, &ids, options)
        .await
        .unwrap();
    server.wait_for_agents().await.unwrap();
    let mut world = Echo {
        tick: 0,
        n_ticks: 5,
        n: 2,
        log: Vec::new(),
        periods: Vec::new(),
    };
    let stats = server.run(&mut world, |_| {}).await.unwrap();
    assert_eq!(stats.missed_deadlines, 5, "{stats:?}");
    assert!(world.log.iter().all(|c| c[0].is_some() && c[1].is_none()));
    for s in sessions {
        close(s, CLOSE_TIMEOUT).await;
    }
    close(tank, CLOSE_TIMEOUT).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn waiting_for_an_absent_agent_times_out_naming_it() {
    let fleet = FleetId::new("t3").unwrap();
    let ids = [VehicleId::new("ghost").unwrap()];
    let (tank, _port) = open_loopback_router().await.unwrap();
    let options = TankOptions {
        startup_timeout: Duration::from_millis(300),
        ..TankOptions::lockstep()
    };
    let server = TankServer::declare(&tank, &fleet, &ids, options)
        .await
        .unwrap();
    let err = server.wait_for_agents().await.unwrap_err().to_string();
    assert!(
        err.contains("shoal/t3/ghost/alive") && err.contains("timed out"),
        "{err}"
    );
    close(tank, CLOSE_TIMEOUT).await;
}

/// A shore that heartbeats like `shoal shore` (at once, then every 0.5 s of the fleet time it
/// reads from the clock) but slowly, as one starved of CPU: 100 ms of wall time before each
/// heartbeat after the first. Until `gone_at_s`, then its token goes. `sent` holds the newest
/// heartbeat time it put.
async fn slow_shore(
    session: zenoh::Session,
    fleet: FleetId,
    gone_at_s: f64,
    sent: std::sync::Arc<std::sync::Mutex<Option<f64>>>,
) {
    use shoal_msgs::{Clock, Heartbeat, NodeId, Role, Sequencer, ShoreTopic, decode, encode};
    let token = session
        .liveliness()
        .declare_token(Key::shore(&fleet, ShoreTopic::Alive).to_string())
        .await
        .unwrap();
    let clock = session
        .declare_subscriber(Key::clock(&fleet).to_string())
        .await
        .unwrap();
    let key = Key::shore(&fleet, ShoreTopic::Heartbeat).to_string();
    let mut seq = Sequencer::new(NodeId::shore());
    let body = Heartbeat {
        role: Role::Shore,
        period_s: 0.5,
    };
    let mut last = 0.0;
    session
        .put(&key, encode(&seq.next(last), &body).unwrap())
        .await
        .unwrap();
    *sent.lock().unwrap() = Some(last);
    while let Ok(Ok(s)) = tokio::time::timeout(Duration::from_secs(60), clock.recv_async()).await {
        let t = decode::<Clock>(&s.payload().to_bytes()).unwrap().body.t_s;
        if t >= gone_at_s {
            break;
        }
        if t - last < 0.5 - 1e-9 {
            continue;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
        session
            .put(&key, encode(&seq.next(t), &body).unwrap())
            .await
            .unwrap();
        *sent.lock().unwrap() = Some(t);
        last = t;
    }
    token.undeclare().await.unwrap();
}

/// [`Echo`] that also notes, at every tick, how far its time t_k is ahead of the newest
/// heartbeat the shore had put by then.
struct Paced {
    echo: Echo,
    sent: std::sync::Arc<std::sync::Mutex<Option<f64>>>,
    ahead_s: Vec<(f64, Option<f64>)>,
}

impl World for Paced {
    fn tick(&self) -> u64 {
        self.echo.tick()
    }
    fn time_s(&self) -> f64 {
        self.echo.time_s()
    }
    fn period_s(&self) -> f64 {
        self.echo.period_s()
    }
    fn is_done(&self) -> bool {
        self.echo.is_done()
    }
    fn sense(&mut self) -> Vec<SensorSample> {
        let t = self.time_s();
        let h = *self.sent.lock().unwrap();
        self.ahead_s.push((t, h.map(|h| t - h)));
        self.echo.sense()
    }
    fn actuate(&mut self, commands: Vec<Option<Received>>) -> Result<(), String> {
        self.echo.actuate(commands)
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lockstep_tank_waits_for_a_lagging_shore_and_not_for_a_gone_one() {
    let fleet = FleetId::new("t4").unwrap();
    let ids = [VehicleId::new("v0").unwrap()];
    let (tank, port) = open_loopback_router().await.unwrap();
    let agent = open(loopback_client(port).unwrap(), OPEN_TIMEOUT)
        .await
        .unwrap();
    tokio::spawn(echo_agent(
        agent.clone(),
        fleet.clone(),
        ids[0].clone(),
        &[0.0],
    ));
    let shore = open(loopback_client(port).unwrap(), OPEN_TIMEOUT)
        .await
        .unwrap();
    let sent = std::sync::Arc::new(std::sync::Mutex::new(None));
    let lead_s = 1.0;
    let gone_at_s = 3.0;
    // The tank declares its shore watch before the shore exists: it hears the token appear.
    let options = TankOptions {
        shore_lead_s: Some(lead_s),
        ..TankOptions::lockstep()
    };
    let mut server = TankServer::declare(&tank, &fleet, &ids, options)
        .await
        .unwrap();
    server.wait_for_agents().await.unwrap();
    let shore_task = tokio::spawn(slow_shore(
        shore.clone(),
        fleet.clone(),
        gone_at_s,
        sent.clone(),
    ));
    // The tank heard the shore's first heartbeat (fleet time 0) before its first tick.
    let heard = tokio::time::Instant::now() + Duration::from_secs(10);
    while server.shore_heartbeat_s() != Some(0.0) {
        assert!(
            tokio::time::Instant::now() < heard,
            "no shore heartbeat heard"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let mut world = Paced {
        echo: Echo {
            tick: 0,
            n_ticks: 60,
            n: 1,
            log: Vec::new(),
            periods: Vec::new(),
        },
        sent: sent.clone(),
        ahead_s: Vec::new(),
    };
    let stats = server.run(&mut world, |_| {}).await.unwrap();
    assert_eq!(stats.ticks, 60);
    // While the shore was up, the tank never ran more than the lead ahead of the heartbeats
    // it had put (the tank hears one only after it is put), and waited for them to do so.
    for &(t, ahead) in &world.ahead_s {
        if t <= gone_at_s
            && let Some(a) = ahead
        {
            assert!(a <= lead_s + 1e-9, "t = {t} s: {a} s ahead of the shore");
        }
    }
    assert!(stats.shore_waits > 0, "{stats:?}");
    // Once its token went, the tank stepped on without waiting to the deadline (30 s).
    assert_eq!(stats.shore_wait_timeouts, 0, "{stats:?}");
    assert!(
        world.ahead_s.iter().any(|&(t, _)| t > gone_at_s + lead_s),
        "the tank stopped at the gone shore"
    );
    shore_task.await.unwrap();
    for s in [agent, shore] {
        close(s, CLOSE_TIMEOUT).await;
    }
    close(tank, CLOSE_TIMEOUT).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_real_time_tank_gets_every_command_of_a_period_with_when_it_came() {
    let fleet = FleetId::new("t5").unwrap();
    let ids = [VehicleId::new("v0").unwrap()];
    let (tank, port) = open_loopback_router().await.unwrap();
    let agent = open(loopback_client(port).unwrap(), OPEN_TIMEOUT)
        .await
        .unwrap();
    let task = tokio::spawn(echo_agent(
        agent.clone(),
        fleet.clone(),
        ids[0].clone(),
        &[0.0, 0.5],
    ));
    let options = TankOptions {
        pace: shoal_link::Pace::RealTime,
        shore_lead_s: None,
        ..TankOptions::lockstep()
    };
    let mut server = TankServer::declare(&tank, &fleet, &ids, options)
        .await
        .unwrap();
    server.wait_for_agents().await.unwrap();
    let n_ticks = 20;
    let mut world = Echo {
        tick: 0,
        n_ticks,
        n: 1,
        log: Vec::new(),
        periods: Vec::new(),
    };
    server.run(&mut world, |_| {}).await.unwrap();
    assert_eq!(world.periods.len(), n_ticks as usize);
    // Every command, in the order sent, none dropped for a newer one of the same period
    // (the last tick's may come after the run); within a period, in arrival order.
    let all: Vec<f64> = world.periods.iter().flatten().map(|c| c.1).collect();
    let sent: Vec<f64> = (0..n_ticks)
        .flat_map(|k| [k as f64, k as f64 + 0.5])
        .collect();
    assert!(all.len() >= sent.len() - 2, "{:?}", world.periods);
    assert_eq!(all[..], sent[..all.len()], "{:?}", world.periods);
    for p in &world.periods {
        assert!(
            p.windows(2).all(|w| w[0].0 <= w[1].0) && p.iter().all(|c| c.0 >= 0.0),
            "{:?}",
            world.periods
        );
    }
    task.abort();
    close(agent, CLOSE_TIMEOUT).await;
    close(tank, CLOSE_TIMEOUT).await;
}

//! The fleet of a scenario over Zenoh: the shore mission it implies, the paths `shoal tank`
//! assigns without a shore, and the whole fleet in one process (`shoal run --transport
//! zenoh`).

use std::path::Path;
use std::time::{Duration, Instant};

use shoal_agent::Timing;
use shoal_link::session::{self, CLOSE_TIMEOUT, OPEN_TIMEOUT};
use shoal_link::{
    AgentNode, NodeConfig, NodeReport, TankOptions, TankServer, TankStats, declare_keys,
    fleet_stream_keys,
};
use shoal_msgs::{Ack, FleetId, Freshness, Key, NodeId, Sequencer, VehicleTopic, decode, encode};
use shoal_scenario::runner::Run;
use shoal_scenario::{Lane, Scenario};
use shoal_shore::deconflict::Strategy;
use shoal_shore::mission::{
    AssignmentSpec, DeconflictionSpec, DiscoverySpec, MissionSpec, MissionVehicle, MonitorSpec,
};
use shoal_shore::node::{NodeOptions, NodeRun};
use shoal_shore::{Level, Mission, Report, What};
use zenoh::Session;
use zenoh::bytes::Encoding;

use crate::world::ScenarioWorld;

/// The path assignment of a lane, or why a shore cannot assign one.
fn assignment(scenario: &Scenario, lane: &Lane) -> Result<shoal_msgs::PathAssignment, String> {
    scenario.path_assignment(lane).ok_or_else(|| {
        format!(
            "`{}` runs open loop: it tracks no path, so a shore has nothing to assign it; run it with --transport direct",
            lane.id
        )
    })
}

/// Assigns each lane its scenario path by the `path` query, as a shore would (sender
/// `shore`, the scenario's duration), and requires every ack: `shoal tank` without a shore.
/// `epoch_s` is the fleet time of the tank's t = 0 (the path's start epoch): 0 when the
/// tank's clock is the fleet clock (lockstep agents), the Unix time the run starts for
/// agents on the wall clock (MAVLink vehicles); `now_s` stamps the requests.
pub async fn assign_scenario_paths(
    session: &Session,
    fleet: &FleetId,
    scenario: &Scenario,
    lanes: &[Lane],
    timeout: Duration,
    (epoch_s, now_s): (f64, f64),
) -> Result<(), String> {
    let mut seq = Sequencer::new(NodeId::shore());
    for lane in lanes {
        let mut body = assignment(scenario, lane)?;
        body.start_epoch_s += epoch_s;
        let bytes = encode(&seq.next(now_s), &body).map_err(|e| e.to_string())?;
        let key = Key::vehicle(fleet, &lane.id, VehicleTopic::Path).to_string();
        let ack = query_ack(session, &key, bytes, timeout).await?;
        if !ack.accepted {
            return Err(format!(
                "`{}` refused its path: {:?}: {}",
                lane.id, ack.reason, ack.detail
            ));
        }
    }
    Ok(())
}

/// Sends one query and returns the first ack, retrying while nobody answers (the queryable
/// may not be known to the router yet), at most `timeout` in all.
pub async fn query_ack(
    session: &Session,
    key: &str,
    payload: Vec<u8>,
    timeout: Duration,
) -> Result<Ack, String> {
    let start = Instant::now();
    loop {
        let left = timeout.saturating_sub(start.elapsed());
        if left.is_zero() {
            return Err(format!(
                "no reply on `{key}` within {:.1} s",
                timeout.as_secs_f64()
            ));
        }
        let replies = session
            .get(key)
            .payload(payload.clone())
            .encoding(Encoding::APPLICATION_JSON)
            .timeout(left.min(Duration::from_secs(2)))
            .await
            .map_err(|e| format!("querying `{key}`: {e}"))?;
        // No reply before the timeout: the queryable is not known yet; ask again.
        let Ok(reply) = replies.recv_async().await else {
            continue;
        };
        return match reply.result() {
            Ok(sample) => decode::<Ack>(&sample.payload().to_bytes())
                .map(|env| env.body)
                .map_err(|e| format!("reply on `{key}`: {e}")),
            Err(e) => Err(format!(
                "error reply on `{key}`: {}",
                String::from_utf8_lossy(&e.payload().to_bytes())
            )),
        };
    }
}

/// What an in-process Zenoh run gives back.
pub struct ZenohRun {
    pub run: Run,
    pub stats: TankStats,
    pub agents: Vec<NodeReport>,
    /// What the in-process shore saw and recorded.
    pub shore: NodeRun,
    /// Its warnings and alarms.
    pub shore_alerts: usize,
    /// Wall time of the lockstep loop alone (after startup), s.
    pub loop_s: f64,
    /// Wall time of everything (sessions, startup, loop, shutdown), s.
    pub total_s: f64,
}

/// How the agents of an in-process fleet reach the tank's router.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AgentSessions {
    /// One client session for all of them, as agents hosted by one process (one simulation
    /// host) would share it: one loopback link, so Zenoh batches a tick's 16 samples into one
    /// write and the 16 commands into another. Each agent keeps its own keys, publishers,
    /// subscriber and liveliness token.
    #[default]
    Shared,
    /// A client session each, the shape of a deployment (one `shoal agent` process per
    /// vehicle, docs/deploy.md): one link, one read and one write per agent and message.
    Each,
}

/// `shoal run SCENARIO --transport zenoh`: the tank and every agent in this process over Zenoh
/// on 127.0.0.1 (the tank a router on a free port, the agents its clients, in one shared
/// session or one each: [`AgentSessions`]; the shore a client of its own; no multicast
/// scouting), lockstep with generous deadlines.
pub async fn run_in_process(
    scenario: &Scenario,
    run: Run,
    shore_record: &Path,
    sessions: AgentSessions,
    progress: impl FnMut(u64),
) -> Result<ZenohRun, Box<dyn std::error::Error>> {
    let t0 = Instant::now();
    let fleet = FleetId::new("run")?;
    let lanes = scenario.lanes()?;
    let mission = scenario_mission(scenario, &lanes, &fleet)?;
    let (tank_session, port) = session::open_loopback_router().await?;
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let mut agent_sessions = Vec::new();
    let mut nodes = Vec::new();
    let shared = match sessions {
        AgentSessions::Shared => {
            Some(session::open(session::loopback_client(port)?, OPEN_TIMEOUT).await?)
        }
        AgentSessions::Each => None,
    };
    for lane in &lanes {
        let s = match &shared {
            Some(s) => s.clone(),
            None => session::open(session::loopback_client(port)?, OPEN_TIMEOUT).await?,
        };
        let setup = scenario.agent_setup(lane)?;
        let agent = setup.agent(0.0)?;
        let config = NodeConfig {
            fleet: fleet.clone(),
            vehicle: lane.id.clone(),
            timing: Timing::Lockstep,
            period_s: setup.period_s,
            state_period_s: 0.2,
            telemetry_period_s: 1.0,
            freshness: Freshness::default(),
        };
        let node = AgentNode::declare_on_tank(&s, config, agent, Duration::from_secs(30)).await?;
        let mut stop = stop_rx.clone();
        nodes.push(tokio::spawn(node.run(async move {
            let _ = stop.wait_for(|s| *s).await;
        })));
        if shared.is_none() {
            agent_sessions.push(s);
        }
    }
    agent_sessions.extend(shared);
    let mut world = ScenarioWorld::new(run);
    let mut server =
        TankServer::declare(&tank_session, &fleet, world.ids(), TankOptions::lockstep()).await?;
    server.wait_for_agents().await?;

    // The shore: discovers the agents and assigns each its scenario path, starting at t = 0;
    // the tank's first tick waits for every acknowledgement.
    let shore_session = session::open(session::loopback_client(port)?, OPEN_TIMEOUT).await?;
    // The shore subscribes to the vehicles' keys and the clock, not the tank link (its samples
    // are in this run's own output): the keys it receives every tick, declared, are routed
    // through cached routes (shoal_link::declare_keys).
    let shore_keys: Vec<Key> = fleet_stream_keys(&fleet, world.ids())
        .into_iter()
        .filter(|k| !matches!(k, Key::Tank { .. }))
        .collect();
    let _shore_keys = declare_keys(&shore_session, shore_keys).await?;
    let (report_tx, mut reports) = tokio::sync::mpsc::unbounded_channel::<Report>();
    let shore = {
        let mut options = NodeOptions::new(shore_record.to_path_buf());
        options.initial_fleet_t_s = Some(0.0);
        options.tank_link = false;
        let session = shore_session.clone();
        let mut stop = stop_rx.clone();
        tokio::spawn(async move {
            shoal_shore::node::run(
                &session,
                mission,
                options,
                move |r| {
                    let _ = report_tx.send(r.clone());
                },
                async move {
                    let _ = stop.wait_for(|s| *s).await;
                },
            )
            .await
        })
    };
    let mut acked = std::collections::BTreeSet::new();
    let acks = async {
        while acked.len() < lanes.len() {
            let Some(r) = reports.recv().await else {
                return Err("the shore stopped before every path was acknowledged".to_string());
            };
            match (&r.what, &r.vehicle) {
                (What::Acked { .. }, Some(v)) => {
                    acked.insert(v.clone());
                }
                (What::Nacked { .. } | What::MissionRejected | What::Unacknowledged { .. }, _) => {
                    return Err(format!("shore: {}", r.detail));
                }
                _ => {}
            }
        }
        Ok(())
    };
    tokio::time::timeout(Duration::from_secs(30), acks)
        .await
        .map_err(|_| "the shore's path assignments were not all acknowledged within 30 s")??;

    let t_loop = Instant::now();
    let stats = server.run(&mut world, progress).await?;
    let loop_s = t_loop.elapsed().as_secs_f64();
    let _ = stop_tx.send(true);
    let mut agents = Vec::new();
    for n in nodes {
        match tokio::time::timeout(Duration::from_secs(10), n).await {
            Ok(Ok(Ok((report, _)))) => agents.push(report),
            Ok(Ok(Err(e))) => return Err(e.into()),
            Ok(Err(e)) => return Err(format!("an agent task failed: {e}").into()),
            Err(_) => return Err("an agent did not stop within 10 s".into()),
        }
    }
    let shore = match tokio::time::timeout(Duration::from_secs(10), shore).await {
        Ok(Ok(Ok(run))) => run,
        Ok(Ok(Err(e))) => return Err(e.into()),
        Ok(Err(e)) => return Err(format!("the shore task failed: {e}").into()),
        Err(_) => return Err("the shore did not stop within 10 s".into()),
    };
    let alerts = std::iter::from_fn(|| reports.try_recv().ok())
        .filter(|r| r.level != Level::Info)
        .count();
    drop(server);
    for s in agent_sessions
        .into_iter()
        .chain([shore_session, tank_session])
    {
        session::close(s, CLOSE_TIMEOUT).await;
    }
    Ok(ZenohRun {
        run: world.run,
        stats,
        agents,
        shore,
        shore_alerts: alerts,
        loop_s,
        total_s: t0.elapsed().as_secs_f64(),
    })
}

/// The mission a scenario implies: each lane its scenario path from t = 0 for the scenario's
/// duration, no deconfliction (every lane has its own copy of the tank), no lost-vehicle
/// timeout on `state` silence (a lockstep tank outruns the shore's wall-clock timer; a lost
/// liveliness token still counts).
pub fn scenario_mission(
    scenario: &Scenario,
    lanes: &[Lane],
    fleet: &FleetId,
) -> Result<Mission, String> {
    let vehicles = lanes
        .iter()
        .map(|lane| {
            Ok(MissionVehicle {
                id: lane.id.to_string(),
                station_ne_m: None,
                duration_s: None,
                path: assignment(scenario, lane)?.axes,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let spec = MissionSpec {
        mission: scenario.mission_id().to_string(),
        fleet: fleet.to_string(),
        description: format!("the paths of scenario `{}`", scenario.spec.name),
        duration_s: scenario.spec.duration_s,
        start_lead_s: 0.0,
        discovery: DiscoverySpec::default(),
        assignment: AssignmentSpec {
            min_lead_s: 0.0,
            ..AssignmentSpec::default()
        },
        monitor: MonitorSpec {
            lost_after_s: 1e9,
            ..MonitorSpec::default()
        },
        deconfliction: DeconflictionSpec {
            strategy: Strategy::Off,
            ..DeconflictionSpec::default()
        },
        vehicles,
    };
    Mission::from_spec(spec, &scenario.file)
        .map_err(|p| format!("the scenario's mission: {}: {}", p.field, p.message))
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_scenario::summary::Transport;

    /// The yaw sine of the paper with GSTA and BBSC, shortened to 6 s, one push at 2 s.
    const YAW_SHORT: &str = r#"
name = "yaw-short"
duration_s = 6.0
control_period_s = 0.18
seed = 3
controllers = ["gsta", "bbsc"]
[tank]
size_m = [10.0, 6.0]
depth_m = 4.0
[[vehicles]]
id = "lirmia"
model = "lirmia3"
initial = { position_m = [0.0, 0.0, 1.0], attitude_deg = [0.0, 0.0, 100.0] }
gains.preset = "paper-table2"
path.z = { type = "constant", value = 1.0 }
path.yaw = { type = "sine", offset = 100.0, amplitude = 50.0, period_s = 20.0, unit = "deg" }
[[vehicles.disturbances]]
kind = "wrench"
start_s = 2.0
end_s = 2.5
wrench_body = [0.0, 0.0, 0.0, 0.0, 0.0, 1.5]
"#;

    fn comparable(s: &shoal_scenario::RunSummary) -> String {
        let mut v = serde_json::to_value(s).unwrap();
        let o = v.as_object_mut().unwrap();
        for k in ["transport", "wall_time_s", "realtime_factor"] {
            o.remove(k);
        }
        v.to_string()
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn the_in_process_zenoh_fleet_equals_the_direct_run() {
        let scenario = Scenario::parse(YAW_SHORT, Path::new("yaw-short.toml")).unwrap();
        let mut direct = Run::new(&scenario, None).unwrap();
        direct.run_to_end(|_, _| {}).unwrap();
        let a = comparable(&direct.summary(Transport::Direct, 0.0));
        for sessions in [AgentSessions::Shared, AgentSessions::Each] {
            let record = std::env::temp_dir().join(format!(
                "shoal-sim-{}-{sessions:?}.mcap",
                std::process::id()
            ));
            let world = Run::world(&scenario, None).unwrap();
            let zrun = run_in_process(&scenario, world, &record, sessions, |_| {})
                .await
                .unwrap_or_else(|e| panic!("{sessions:?}: {e}"));
            let _ = std::fs::remove_file(&record);
            assert_eq!(zrun.stats.missed_deadlines, 0, "{sessions:?}");
            assert_eq!(zrun.agents.len(), 2, "{sessions:?}");
            assert!(
                zrun.shore.recorded > 0,
                "{sessions:?}: the shore recorded nothing"
            );
            let b = comparable(&zrun.run.summary(Transport::Zenoh, 0.0));
            assert!(
                a == b,
                "{sessions:?}: zenoh disagrees with direct\ndirect: {a}\nzenoh:  {b}"
            );
        }
    }

    #[test]
    fn the_scenario_mission_gives_each_lane_its_path_and_refuses_open_loop() {
        let scenario = Scenario::parse(YAW_SHORT, Path::new("yaw-short.toml")).unwrap();
        let lanes = scenario.lanes().unwrap();
        let fleet = FleetId::new("t").unwrap();
        let mission = scenario_mission(&scenario, &lanes, &fleet).unwrap();
        let ids: Vec<String> = mission.vehicles.iter().map(|v| v.id.to_string()).collect();
        assert_eq!(ids, ["lirmia-gsta", "lirmia-bbsc"]);
        for lane in &lanes {
            let v = mission
                .vehicles
                .iter()
                .find(|v| v.id.as_str() == lane.id.as_str())
                .unwrap();
            assert_eq!(v.axes, scenario.path_assignment(lane).unwrap().axes);
        }
        let open = YAW_SHORT
            .replace(r#"["gsta", "bbsc"]"#, r#"["open-loop"]"#)
            .replace(
                "[[vehicles.disturbances]]",
                "open_loop = { steps = [{ t_s = 0.0, thrust_n = [0.0, 0.0, 1.0, 1.0] }] }\n[[vehicles.disturbances]]",
            );
        let scenario = Scenario::parse(&open, Path::new("open.toml")).unwrap();
        let lanes = scenario.lanes().unwrap();
        let e = scenario_mission(&scenario, &lanes, &fleet).unwrap_err();
        assert!(
            e.contains("open loop") && e.contains("--transport direct"),
            "{e}"
        );
    }
}

//! `shoal tank --scenario FILE [--zenoh-config FILE]`: the tank world as the lockstep time
//! master over Zenoh, and the in-process fleet of `shoal run SCENARIO --transport zenoh`.
//!
//! The world is the scenario's [`Run`] (the same tanks, sensors, disturbances and metrics as
//! the direct transport); its controllers are taken out and replaced by agents that answer
//! over Zenoh ([`ScenarioWorld`]). At every tick the tank publishes each lane's sensor sample,
//! waits for every lane's thrust command (or the deadline), and steps.
//!
//! Paths: `shoal tank` hands each agent its scenario path itself, by the same `path` query a
//! shore sends ([`assign_scenario_paths`], start epoch 0, the scenario's duration), unless
//! `--no-assign-paths` leaves it to `shoal shore`. In `shoal run --transport zenoh` a real
//! shore station (`shoal_shore::node`) assigns them, from the mission the scenario implies
//! ([`scenario_mission`]), and records everything to an MCAP file.
//!
//! Wire conversions, in one place:
//! - tank sample → [`shoal_msgs::SensorSample`]: roll/pitch split; the velocity sensor's
//!   ν = (u, v, w, p, q, r) goes out as `velocity_body_m_s` and the body rates; when it reads,
//!   its r is the `yaw_rate_rad_s` sent (the separate gyro's r is then not sent: a controller
//!   uses the gyro only while no velocity has been read, so the two transports agree).
//! - thrust command + control report → the runner's [`Actuation`].

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Args;
use shoal_agent::{Agent, Node, NodeConfig, NodeReport, Timing};
use shoal_link::session::{self, CLOSE_TIMEOUT, OPEN_TIMEOUT};
use shoal_link::{Pace, Received, TankLink, TankOptions, TankServer, TankStats, World};
use shoal_msgs::{
    Ack, FleetId, Freshness, Key, MissionId, NodeId, PathAssignment, Sequencer, VehicleId,
    VehicleTopic, decode, encode,
};
use shoal_scenario::Scenario;
use shoal_scenario::runner::{Actuation, Run};
use shoal_scenario::summary::Transport;
use shoal_shore::deconflict::Strategy;
use shoal_shore::mission::{
    AssignmentSpec, DeconflictionSpec, DiscoverySpec, MissionSpec, MonitorSpec, VehicleSpec,
};
use shoal_shore::node::{NodeOptions, NodeRun};
use shoal_shore::{Level, Mission, Report, What};
use shoal_tank::Actuator;
use zenoh::Session;

use crate::CommandResult;
use crate::agent::{Lane, lanes, run_failsafe, run_mission, stack_for, wire_path};

#[derive(Debug, Args)]
pub struct TankArgs {
    /// The scenario file (TOML) whose tank and vehicles to simulate
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,
    /// A Zenoh configuration (JSON5, e.g. deploy/zenoh/tank-router.json5); default: a client
    /// of the router at tcp/127.0.0.1:7447
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// The fleet (second chunk of every key)
    #[arg(long, default_value = "tank")]
    pub fleet: String,
    /// Do not assign the scenario's paths (a shore does it)
    #[arg(long)]
    pub no_assign_paths: bool,
    /// Tick on the wall clock instead of waiting for every agent (hardware in the loop)
    #[arg(long)]
    pub realtime: bool,
    /// Lockstep deadline per tick, ms
    #[arg(long, value_name = "MS", default_value_t = 30_000)]
    pub deadline_ms: u64,
    /// How long to wait for every agent to come up, s
    #[arg(long, value_name = "S", default_value_t = 60)]
    pub startup_timeout_s: u64,
    /// Override the scenario's seed
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Print the run summary as one JSON object on stdout
    #[arg(long)]
    pub json: bool,
}

/// A scenario [`Run`] as the tank link's [`World`].
pub struct ScenarioWorld {
    pub run: Run,
    /// Per lane: the thruster count, `None` for an ideal wrench actuator.
    thrusters: Vec<Option<usize>>,
    ids: Vec<VehicleId>,
}

impl ScenarioWorld {
    /// Takes the controllers out of `run` (agents answer instead).
    pub fn new(scenario: &Scenario, mut run: Run, lanes: &[Lane]) -> Self {
        let _ = run.take_controllers();
        let thrusters = lanes
            .iter()
            .map(|l| match scenario.spec.vehicles[l.vehicle].actuator {
                Actuator::Thrusters => Some(scenario.models[l.vehicle].thrusters.len()),
                Actuator::IdealWrench => None,
            })
            .collect();
        Self {
            run,
            thrusters,
            ids: lanes.iter().map(|l| l.id.clone()).collect(),
        }
    }

    fn actuation(&self, i: usize, r: Received) -> Option<Actuation> {
        use nalgebra::Vector6;
        let wire = match r.command.actuation {
            shoal_msgs::Actuation::ThrustN(f) => {
                if self.thrusters[i] != Some(f.len()) {
                    tracing::warn!(
                        "tank: {}: {} thrusts for {:?} thrusters",
                        self.ids[i],
                        f.len(),
                        self.thrusters[i]
                    );
                    return None;
                }
                (f, None)
            }
            shoal_msgs::Actuation::Wrench(w) => {
                if self.thrusters[i].is_some() {
                    tracing::warn!("tank: {}: a wrench for a thruster vehicle", self.ids[i]);
                    return None;
                }
                let [x, y, z] = w.force_body_n;
                let [k, m, n] = w.torque_body_n_m;
                (Vec::new(), Some(Vector6::new(x, y, z, k, m, n)))
            }
        };
        let v = |a: [f64; 6]| Vector6::from(a);
        let (thrust_n, wrench) = wire;
        Some(match r.report {
            Some(rep) => Actuation {
                thrust_n,
                wrench_body: v(rep.wrench_body),
                achieved_body: wrench.unwrap_or(v(rep.achieved_body)),
                saturated: rep.saturated,
                estimate: v(rep.estimate),
                rate: v(rep.rate),
                fault: rep.fault,
            },
            // A client without reports: what it commanded is all the tank knows.
            None => Actuation {
                thrust_n,
                wrench_body: wrench.unwrap_or_else(Vector6::zeros),
                achieved_body: wrench.unwrap_or_else(Vector6::zeros),
                saturated: [false; 6],
                estimate: Vector6::zeros(),
                rate: Vector6::zeros(),
                fault: None,
            },
        })
    }
}

/// A tank sample as the wire's (see the module docs).
pub fn wire_sample(
    tick: u64,
    t_s: f64,
    s: Option<&shoal_tank::SensorSample>,
) -> shoal_msgs::SensorSample {
    let mut out = shoal_msgs::SensorSample {
        tick,
        t_s,
        depth_m: None,
        roll_rad: None,
        pitch_rad: None,
        yaw_rad: None,
        roll_rate_rad_s: None,
        pitch_rate_rad_s: None,
        yaw_rate_rad_s: None,
        position_ned_m: None,
        velocity_body_m_s: None,
    };
    let Some(s) = s else { return out };
    out.depth_m = s.depth_m;
    out.roll_rad = s.roll_pitch_rad.map(|r| r[0]);
    out.pitch_rad = s.roll_pitch_rad.map(|r| r[1]);
    out.yaw_rad = s.yaw_rad;
    out.yaw_rate_rad_s = s.yaw_rate_rad_s;
    out.position_ned_m = s.position_ned_m;
    if let Some([u, v, w, p, q, r]) = s.velocity_body {
        out.velocity_body_m_s = Some([u, v, w]);
        out.roll_rate_rad_s = Some(p);
        out.pitch_rate_rad_s = Some(q);
        out.yaw_rate_rad_s = Some(r);
    }
    out
}

impl World for ScenarioWorld {
    fn tick(&self) -> u64 {
        self.run.tick()
    }
    fn time_s(&self) -> f64 {
        self.run.time_s()
    }
    fn period_s(&self) -> f64 {
        self.run.period_s
    }
    fn is_done(&self) -> bool {
        self.run.is_done()
    }
    fn sense(&mut self) -> Vec<shoal_msgs::SensorSample> {
        let (k, t) = (self.run.tick(), self.run.time_s());
        self.run
            .sense()
            .iter()
            .map(|s| wire_sample(k, t, s.as_ref()))
            .collect()
    }
    fn actuate(&mut self, commands: Vec<Option<Received>>) -> Result<(), String> {
        let actuations = commands
            .into_iter()
            .enumerate()
            .map(|(i, c)| c.and_then(|c| self.actuation(i, c)))
            .collect();
        self.run.actuate(actuations).map_err(|e| e.to_string())
    }
}

/// Assigns each lane its scenario path by the `path` query, as a shore would (sender
/// `shore`, start epoch 0, the scenario's duration), and requires every ack: `shoal tank`
/// without a shore.
pub async fn assign_scenario_paths(
    session: &Session,
    fleet: &FleetId,
    scenario: &Scenario,
    lanes: &[Lane],
    timeout: Duration,
) -> Result<(), String> {
    let mission = MissionId::new(scenario.spec.name.clone())
        .or_else(|_| MissionId::new("scenario"))
        .map_err(|e| e.to_string())?;
    let mut seq = Sequencer::new(NodeId::shore());
    for lane in lanes {
        let body = PathAssignment {
            mission_id: mission.clone(),
            start_epoch_s: 0.0,
            duration_s: scenario.spec.duration_s,
            axes: wire_path(scenario, lane)?,
        };
        let bytes = encode(&seq.next(0.0), &body).map_err(|e| e.to_string())?;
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

/// `shoal run SCENARIO --transport zenoh`: the tank and every agent in this process, each
/// with its own Zenoh session on 127.0.0.1 (the tank a router on a free port, the agents its
/// clients; no multicast scouting), lockstep with generous deadlines.
pub async fn run_in_process(
    scenario: &Scenario,
    run: Run,
    shore_record: &Path,
    progress: impl FnMut(u64),
) -> Result<ZenohRun, Box<dyn std::error::Error>> {
    let t0 = Instant::now();
    let fleet = FleetId::new("run")?;
    let lanes = lanes(scenario)?;
    let (tank_session, port) = session::open_loopback_router().await?;
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let mut sessions = Vec::new();
    let mut nodes = Vec::new();
    for lane in &lanes {
        let s = session::open(session::loopback_client(port)?, OPEN_TIMEOUT).await?;
        let agent = Agent::new(
            stack_for(scenario, lane)?,
            run_failsafe(),
            run_mission(),
            0.0,
        )?;
        let hal = TankLink::declare(&s, &fleet, &lane.id, Duration::from_secs(30)).await?;
        let config = NodeConfig {
            fleet: fleet.clone(),
            vehicle: lane.id.clone(),
            timing: Timing::Lockstep,
            period_s: scenario.spec.control_period_s,
            state_period_s: 0.2,
            telemetry_period_s: 1.0,
            freshness: Freshness::default(),
        };
        let node = Node::declare(&s, config, agent, hal).await?;
        let mut stop = stop_rx.clone();
        nodes.push(tokio::spawn(node.run(async move {
            let _ = stop.wait_for(|s| *s).await;
        })));
        sessions.push(s);
    }
    let mut world = ScenarioWorld::new(scenario, run, &lanes);
    let mut server =
        TankServer::declare(&tank_session, &fleet, &world.ids, TankOptions::lockstep()).await?;
    server.wait_for_agents().await?;

    // The shore: discovers the agents and assigns each its scenario path, starting at t = 0;
    // the tank's first tick waits for every acknowledgement.
    let shore_session = session::open(session::loopback_client(port)?, OPEN_TIMEOUT).await?;
    let (report_tx, mut reports) = tokio::sync::mpsc::unbounded_channel::<Report>();
    let shore = {
        let mission = scenario_mission(scenario, &lanes, &fleet)?;
        let mut options = NodeOptions::new(shore_record.to_path_buf());
        options.initial_fleet_t_s = Some(0.0);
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
    for s in sessions.into_iter().chain([shore_session, tank_session]) {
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
            Ok(VehicleSpec {
                id: lane.id.to_string(),
                station_ne_m: None,
                duration_s: None,
                path: wire_path(scenario, lane)?,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let spec = MissionSpec {
        mission: MissionId::new(scenario.spec.name.clone())
            .map_or_else(|_| "scenario".to_owned(), |m| m.to_string()),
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

pub fn run(args: &TankArgs) -> CommandResult {
    let scenario = Scenario::load(&args.scenario)?;
    let fleet = FleetId::new(args.fleet.clone())?;
    let lanes = lanes(&scenario)?;
    let zconfig = match &args.zenoh_config {
        Some(p) => session::load_config(p)?,
        None => session::default_client()?,
    };
    let options = TankOptions {
        pace: if args.realtime {
            Pace::RealTime
        } else {
            Pace::Lockstep
        },
        deadline: Duration::from_millis(args.deadline_ms),
        startup_timeout: Duration::from_secs(args.startup_timeout_s),
    };
    let run = Run::new(&scenario, args.seed)?.with_trace(false);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let session = session::open(zconfig, OPEN_TIMEOUT).await?;
        let mut world = ScenarioWorld::new(&scenario, run, &lanes);
        let mut server = TankServer::declare(&session, &fleet, &world.ids, options).await?;
        eprintln!(
            "shoal tank: fleet `{fleet}`, waiting for {}",
            lanes.iter().map(|l| l.id.as_str()).collect::<Vec<_>>().join(", ")
        );
        server.wait_for_agents().await?;
        if !args.no_assign_paths {
            assign_scenario_paths(&session, &fleet, &scenario, &lanes, options.startup_timeout)
                .await?;
        }
        let start = Instant::now();
        let stats = server.run(&mut world, |_| {}).await?;
        let summary = world
            .run
            .summary(Transport::Zenoh, start.elapsed().as_secs_f64());
        drop(server);
        session::close(session, CLOSE_TIMEOUT).await;
        eprintln!(
            "shoal tank: {} ticks in {:.2} s ({:.0} ticks/s), {} missed deadlines, {} late, {} refused; latency p50 {} µs, p99 {} µs",
            stats.ticks,
            stats.wall_s,
            stats.ticks_per_s(),
            stats.missed_deadlines,
            stats.late_commands,
            stats.refused,
            stats.latency_quantile_us(0.5).unwrap_or(0),
            stats.latency_quantile_us(0.99).unwrap_or(0)
        );
        if args.json {
            println!("{}", serde_json::to_string(&summary)?);
        } else {
            crate::run::print_table(&summary);
        }
        Ok::<_, Box<dyn std::error::Error>>(ExitCode::SUCCESS)
    })
}

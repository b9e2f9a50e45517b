//! `shoal tank --scenario FILE [--zenoh-config FILE]`: the tank world as the lockstep time
//! master over Zenoh (`shoal_sim::ScenarioWorld` behind `shoal_link::TankServer`).
//!
//! At every tick the tank publishes each lane's sensor sample, waits for every lane's thrust
//! command (or the deadline), and steps. Paths: the tank hands each agent its scenario path
//! itself, by the same `path` query a shore sends (`shoal_sim::assign_scenario_paths`), unless
//! `--no-assign-paths` leaves it to `shoal shore`. `--write-agent-files DIR` writes the agent
//! file of every vehicle instead of running.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Args;
use shoal_link::session::{self, CLOSE_TIMEOUT, OPEN_TIMEOUT};
use shoal_link::{Pace, TankOptions, TankServer};
use shoal_mavlink::ardusub::PilotGain;
use shoal_msgs::{FleetId, VehicleId};
use shoal_scenario::Scenario;
use shoal_scenario::runner::Run;
use shoal_scenario::summary::Transport;
use shoal_sim::{MavlinkTankOptions, ScenarioWorld, assign_scenario_paths, run_mavlink_tank};

use crate::CommandResult;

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
    /// Lockstep: how far fleet time may run ahead of a live shore's newest heartbeat, s (a shore
    /// starved of CPU is waited for, not left behind for its agents to call lost); 0 = never
    /// wait for the shore
    #[arg(long, value_name = "S", default_value_t = shoal_link::lockstep::DEFAULT_SHORE_LEAD_S)]
    pub shore_lead_s: f64,
    /// How long to wait for every agent to come up, s
    #[arg(long, value_name = "S", default_value_t = 60)]
    pub startup_timeout_s: u64,
    /// Override the scenario's seed
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Print the run summary as one JSON object on stdout
    #[arg(long)]
    pub json: bool,
    /// Write one agent file per vehicle into DIR (`<vehicle>.toml`: the scenario's model,
    /// controller and gains, lockstep on the tank link) and exit; run each with
    /// `shoal agent --config DIR/<vehicle>.toml`
    #[arg(long, value_name = "DIR")]
    pub write_agent_files: Option<PathBuf>,
    /// Expose vehicle ID as a simulated ArduSub on a MAVLink address, e.g.
    /// `auv1=udpout:127.0.0.1:14550` toward an agent listening with `udpin:`; repeat for
    /// every vehicle. The tank then runs in real time and the agents drive it over MAVLink
    /// (`[hardware] kind = "mavlink"`); paths still come over Zenoh
    #[arg(long, value_name = "ID=URL")]
    pub mavlink: Vec<String>,
    /// Physics tick of a MAVLink tank, ms
    #[arg(long, value_name = "MS", default_value_t = 20)]
    pub mavlink_tick_ms: u64,
    /// ArduSub's FS_PILOT_TIMEOUT in a MAVLink tank: no MANUAL_CONTROL for this long → neutral
    /// and disarm, s
    #[arg(long, value_name = "S", default_value_t = 3.0)]
    pub fs_pilot_timeout_s: f64,
    /// ArduSub's JS_GAIN_DEFAULT in a MAVLink tank (the agent file's `pilot_gain` must match)
    #[arg(long, value_name = "GAIN", default_value_t = 0.5)]
    pub js_gain: f64,
}

/// `ID=URL` pairs of `--mavlink`.
fn mavlink_endpoints(args: &[String]) -> Result<Vec<(VehicleId, String)>, String> {
    args.iter()
        .map(|a| {
            let (id, url) = a.split_once('=').ok_or_else(|| {
                format!("--mavlink `{a}`: expected ID=URL, e.g. auv1=udpout:127.0.0.1:14550")
            })?;
            let id = VehicleId::new(id.to_owned()).map_err(|e| format!("--mavlink `{a}`: {e}"))?;
            Ok((id, url.to_owned()))
        })
        .collect()
}

pub fn run(args: &TankArgs) -> CommandResult {
    let scenario = Scenario::load(&args.scenario)?;
    let fleet = FleetId::new(args.fleet.clone())?;
    let lanes = scenario.lanes()?;
    if let Some(dir) = &args.write_agent_files {
        std::fs::create_dir_all(dir).map_err(|e| format!("creating `{}`: {e}", dir.display()))?;
        for lane in &lanes {
            let path = dir.join(format!("{}.toml", lane.id));
            let file = scenario.agent_file(lane, &fleet)?;
            let text = format!(
                "# Agent `{}` of scenario `{}` ({}), written by `shoal tank --write-agent-files`.\n{}",
                lane.id,
                scenario.spec.name,
                scenario.file.display(),
                file.to_toml()
            );
            std::fs::write(&path, text)
                .map_err(|e| format!("writing `{}`: {e}", path.display()))?;
            eprintln!("shoal tank: wrote {}", path.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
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
        shore_lead_s: match args.shore_lead_s {
            0.0 => None,
            s if s.is_finite() && s > 0.0 => Some(s),
            s => {
                return Err(format!("--shore-lead-s must be a finite number >= 0, got {s}").into());
            }
        },
    };
    let run = Run::world(&scenario, args.seed)?.with_trace(false);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    if !args.mavlink.is_empty() {
        if !(args.js_gain > 0.0 && args.js_gain <= 1.0) {
            return Err(format!("--js-gain must be in (0, 1], got {}", args.js_gain).into());
        }
        if !(args.fs_pilot_timeout_s.is_finite() && args.fs_pilot_timeout_s > 0.0) {
            return Err(format!(
                "--fs-pilot-timeout-s must be a finite number > 0, got {}",
                args.fs_pilot_timeout_s
            )
            .into());
        }
        if args.mavlink_tick_ms == 0 {
            return Err("--mavlink-tick-ms must be at least 1".into());
        }
        let options = MavlinkTankOptions {
            endpoints: mavlink_endpoints(&args.mavlink)?,
            tick_s: args.mavlink_tick_ms as f64 / 1000.0,
            pilot_timeout_s: args.fs_pilot_timeout_s,
            gain: PilotGain {
                gain: args.js_gain,
                throttle_gain: 1.0,
            },
            startup_timeout: options.startup_timeout,
            assign_paths: !args.no_assign_paths,
        };
        return rt.block_on(async move {
            let session = session::open(zconfig, OPEN_TIMEOUT).await?;
            for (id, url) in &options.endpoints {
                eprintln!("shoal tank: `{id}` is a simulated ArduSub on {url}");
            }
            eprintln!(
                "shoal tank: fleet `{fleet}`, waiting for {}",
                lanes.iter().map(|l| l.id.as_str()).collect::<Vec<_>>().join(", ")
            );
            let start = Instant::now();
            let bar = crate::run::progress_bar(args.json);
            let out = run_mavlink_tank(&session, &fleet, &scenario, run, &options, |k, n| {
                bar.set_length(n);
                bar.set_position(k);
            })
            .await;
            bar.finish_and_clear();
            session::close(session, CLOSE_TIMEOUT).await;
            let out = out?;
            for (id, v) in &out.vehicles {
                eprintln!(
                    "shoal tank: `{id}` over MAVLink: {} GCS heartbeats, {} MANUAL_CONTROL ({} ignored), {} commands, armed {}, mode {}{}",
                    v.gcs_heartbeats,
                    v.manual_controls,
                    v.ignored_manual_controls,
                    v.commands,
                    v.armed,
                    v.custom_mode,
                    if v.failsafes.is_empty() {
                        String::new()
                    } else {
                        format!(", failsafes: {}", v.failsafes.join("; "))
                    }
                );
            }
            eprintln!(
                "shoal tank: {} ticks of {} ms in {:.2} s, {} late",
                out.run.tick(),
                args.mavlink_tick_ms,
                out.loop_s,
                out.late_ticks
            );
            let summary = out
                .run
                .summary(Transport::Mavlink, start.elapsed().as_secs_f64());
            if args.json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                crate::run::print_table(&summary);
            }
            Ok::<_, Box<dyn std::error::Error>>(ExitCode::SUCCESS)
        });
    }
    rt.block_on(async move {
        let session = session::open(zconfig, OPEN_TIMEOUT).await?;
        let mut world = ScenarioWorld::new(run);
        let mut server = TankServer::declare(&session, &fleet, world.ids(), options).await?;
        eprintln!(
            "shoal tank: fleet `{fleet}`, waiting for {}",
            lanes.iter().map(|l| l.id.as_str()).collect::<Vec<_>>().join(", ")
        );
        server.wait_for_agents().await?;
        if !args.no_assign_paths {
            assign_scenario_paths(
                &session,
                &fleet,
                &scenario,
                &lanes,
                options.startup_timeout,
                (0.0, 0.0),
            )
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
            "shoal tank: {} ticks in {:.2} s ({:.0} ticks/s), {} missed deadlines, {} late, {} refused, {} waits for the shore ({} to the deadline); latency p50 {} µs, p99 {} µs",
            stats.ticks,
            stats.wall_s,
            stats.ticks_per_s(),
            stats.missed_deadlines,
            stats.late_commands,
            stats.refused,
            stats.shore_waits,
            stats.shore_wait_timeouts,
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

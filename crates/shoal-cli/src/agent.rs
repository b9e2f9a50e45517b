//! `shoal agent --config FILE [--vehicle ID] [--zenoh-config FILE] [--print-config]`: the
//! vehicle process.
//!
//! The agent file (`shoal_agent::file`, examples in `deploy/agents/`) names everything the
//! agent needs: fleet, vehicle, timing, hardware, the vehicle's parameter file, controller and
//! gains, failsafe and mission limits. `shoal tank --write-agent-files DIR` writes one per
//! vehicle of a tank scenario. The agent answers path assignments
//! (`shoal/<fleet>/<vehicle>/path`) and operator commands, publishes state, telemetry and
//! failsafe transitions, and holds a liveliness token until it stops (Ctrl-C or SIGTERM).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Args;
use shoal_agent::file::{AgentFile, HardwareSpec};
use shoal_agent::{Hardware, Timing};
use shoal_link::session::{self, CLOSE_TIMEOUT, OPEN_TIMEOUT};
use shoal_link::{AgentNode, NodeConfig, TankLink};
use shoal_msgs::FleetId;

use crate::CommandResult;

#[derive(Debug, Args)]
pub struct AgentArgs {
    /// The agent file (TOML), e.g. deploy/agents/lirmia-gsta.toml
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// The vehicle this process is (overrides the file's `vehicle`)
    #[arg(long, value_name = "ID")]
    pub vehicle: Option<String>,
    /// A Zenoh configuration (JSON5: the node config of `shoal certs init`, or deploy/zenoh/agent-client.json5 on loopback); default: a client
    /// of the router at tcp/127.0.0.1:7447
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// A `[hardware] kind = "tank"` agent's tank link on a Zenoh session of its own, with this
    /// configuration: the simulated vehicle's own bus, apart from its shore link (paths,
    /// commands, heartbeats, state), so that a rehearsal can cut the shore link alone, as a
    /// real vehicle loses its tether or acoustic link but not its autopilot. Default: the
    /// tank link shares the --zenoh-config session
    #[arg(long, value_name = "FILE")]
    pub tank_zenoh_config: Option<PathBuf>,
    /// The MAVLink address of a `[hardware] kind = "mavlink"` agent, instead of the file's
    /// `url`: udpin:ADDR:PORT (listen; what BlueOS and mavlink-router forward to),
    /// udpout:ADDR:PORT, tcpout:ADDR:PORT or serial:PATH:BAUD
    #[arg(long, value_name = "URL")]
    pub hardware_url: Option<String>,
    /// Print the effective configuration (the agent file with every default written out, and
    /// --vehicle and --hardware-url applied) and exit
    #[arg(long)]
    pub print_config: bool,
}

/// Waits for Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(s) => s,
                Err(_) => {
                    let _ = tokio::signal::ctrl_c().await;
                    return;
                }
            };
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

pub fn run(args: &AgentArgs) -> CommandResult {
    let mut file = AgentFile::load(&args.config)?;
    let vehicle = file.vehicle_id(args.vehicle.as_deref())?;
    file.vehicle = Some(vehicle.to_string());
    if let Some(url) = &args.hardware_url {
        file.set_hardware_url(url)?;
    }
    let setup = file.setup(&args.config)?;
    if args.print_config {
        print!("{}", file.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    let zconfig = match &args.zenoh_config {
        Some(p) => session::load_config(p)?,
        None => session::default_client()?,
    };
    let tank_zconfig = match (&args.tank_zenoh_config, &file.hardware) {
        (None, _) => None,
        (Some(p), HardwareSpec::Tank) => Some(session::load_config(p)?),
        (Some(_), HardwareSpec::Mavlink(_)) => {
            return Err(format!(
                "--tank-zenoh-config: {}: the agent drives MAVLink hardware ([hardware] kind = \"mavlink\"), not the tank",
                args.config.display()
            )
            .into());
        }
    };
    let fleet = FleetId::new(file.fleet.clone())?;
    if file.timing == Timing::RealTime
        && let session::LinkSecurity::Unauthenticated { why } = session::link_security(&zconfig)
    {
        eprintln!(
            "shoal agent: {vehicle}: WARNING: UNAUTHENTICATED LINK ({why}). This agent accepts \
             paths and commands from any client that reaches its router; fine on loopback for \
             development, never on a vehicle. Use the mTLS config of `shoal certs init` \
             (docs/deploy.md)."
        );
        tracing::warn!(%vehicle, %why, "real-time agent on an unauthenticated link");
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let session = session::open(zconfig, OPEN_TIMEOUT).await?;
        let config = NodeConfig {
            fleet: fleet.clone(),
            vehicle: vehicle.clone(),
            timing: file.timing,
            period_s: setup.period_s,
            state_period_s: file.state_period_s,
            telemetry_period_s: file.telemetry_period_s,
            freshness: file.freshness,
        };
        // The core is built once the hardware is up: its sensor timeout counts from then.
        let now = || match file.timing {
            Timing::Lockstep => 0.0,
            Timing::RealTime => std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
        };
        let result = match &file.hardware {
            HardwareSpec::Tank => {
                let tank_session = match tank_zconfig {
                    Some(c) => Some(session::open(c, OPEN_TIMEOUT).await?),
                    None => None,
                };
                let bus = tank_session.as_ref().unwrap_or(&session);
                let hal = TankLink::declare(bus, &fleet, &vehicle, Duration::from_secs(30)).await?;
                let result = serve(&session, config, setup.agent(now())?, hal).await;
                if let Some(s) = tank_session {
                    session::close(s, CLOSE_TIMEOUT).await;
                }
                result
            }
            HardwareSpec::Mavlink(spec) => {
                eprintln!(
                    "shoal agent: {vehicle}: connecting to ArduSub at {}",
                    spec.url
                );
                let hal = shoal_mavlink::MavlinkHardware::connect(spec, &setup.vehicle).await?;
                serve(&session, config, setup.agent(now())?, hal).await
            }
        };
        session::close(session, CLOSE_TIMEOUT).await;
        result
    })
}

/// Runs the agent's Zenoh node on `hal` until Ctrl-C, SIGTERM or the end of its samples.
async fn serve<H: Hardware>(
    session: &zenoh::Session,
    config: NodeConfig,
    agent: shoal_agent::Agent,
    hal: H,
) -> CommandResult {
    let (fleet, vehicle, timing) = (config.fleet.clone(), config.vehicle.clone(), config.timing);
    let node = AgentNode::declare(session, config, agent, hal).await?;
    eprintln!(
        "shoal agent: {vehicle} in fleet `{fleet}` ({timing:?}), alive at shoal/{fleet}/{vehicle}/alive"
    );
    let (report, stop) = node.run(shutdown_signal()).await?;
    eprintln!(
        "shoal agent: {vehicle} stopped ({stop:?}): {} samples, {} commands, {} paths accepted of {}, {} failsafe transitions, {} missed deadlines",
        report.samples,
        report.commands,
        report.paths_accepted,
        report.path_requests,
        report.transitions.len(),
        report.missed_deadlines
    );
    Ok(ExitCode::SUCCESS)
}

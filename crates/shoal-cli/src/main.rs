//! `shoal`: the one command of the shoal AUV framework.
//!
//! main.rs only parses and dispatches (and, for `shoal run --transport zenoh`, puts Zenoh on one
//! thread: [`shoal_link::session::ONE_THREAD_ZENOH_RUNTIME`]). Each subcommand lives in its own
//! module with an `Args` type (clap derive) and a `run(&Args) -> CommandResult`; to add one
//! (`run`, `agent`, `shore`, `tank`, `certs`, `router`, …), add a module, a variant to
//! [`Command`] and one match arm in [`dispatch`].

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod agent;
mod certs;
mod gains;
mod plan;
mod replay;
mod router;
mod run;
mod shore;
mod sweep;
mod tank;

/// What a subcommand returns: the exit code on success (a subcommand may succeed in running
/// yet report a negative outcome, e.g. an infeasible LMI), or an error to print.
pub type CommandResult = Result<ExitCode, Box<dyn std::error::Error>>;

#[derive(Debug, Parser)]
#[command(
    name = "shoal",
    version,
    about = "Robust path tracking for fleets of autonomous underwater vehicles (GSTA and block backstepping)",
    long_about = None
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Design and check controller gains: the GSTA LMI (eqs. 26–33) and the block-backstepping
    /// ultimate bound (eqs. 45–54)
    Gains(gains::GainsArgs),
    /// Run a scenario file in-process (direct lockstep transport): metrics table, `--json`
    /// summary, or CSV, plots and report with `--out DIR`
    Run(run::RunArgs),
    /// A robustness study: a sweep file's controllers over a grid of model errors, disturbance
    /// magnitudes and delays, many seeds each, on every core; where GSTA's RMSE is below BBSC's,
    /// and with `--out DIR` CSV, JSON, tables and plots
    Sweep(sweep::SweepArgs),
    /// The vehicle process: control loop, failsafes, path assignment, state and telemetry over
    /// Zenoh (lockstep on the tank's samples or real time on its own timer), on the tank link
    /// or on ArduSub over MAVLink (a BlueROV2)
    Agent(agent::AgentArgs),
    /// The tank world as the lockstep time master over Zenoh: sensor samples out, thrust
    /// commands in, missed deadlines counted; or, with --mavlink, each vehicle behind a
    /// simulated ArduSub in real time
    Tank(tank::TankArgs),
    /// The shore station: discovers the vehicles, deconflicts and assigns a mission's paths,
    /// watches the fleet and raises alerts, and records every message to an MCAP file
    Shore(shore::ShoreArgs),
    /// A mission file planned and checked without a fleet: each vehicle's path (patterns
    /// expanded), start, duration and length, every pair's closest approach, the conflicts
    /// and the limits exceeded
    Plan(plan::PlanArgs),
    /// A fleet's certificates: a CA, a key and certificate per node, each node's mTLS Zenoh
    /// config and the router's config with a default-deny access policy (docs/deploy.md)
    Certs(certs::CertsArgs),
    /// A recording of `shoal shore` played in the console's web page: the post-mission review,
    /// with the tracking-error plots of the whole mission
    Replay(replay::ReplayArgs),
    /// The fleet's Zenoh router (the engine and JSON5 config of `zenohd`), e.g. with the
    /// mTLS and access-control config of `shoal certs init`
    Router(router::RouterArgs),
}

fn dispatch(command: &Command) -> CommandResult {
    match command {
        Command::Gains(args) => gains::run(args),
        Command::Run(args) => run::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Agent(args) => agent::run(args),
        Command::Tank(args) => tank::run(args),
        Command::Shore(args) => shore::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Certs(args) => certs::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Router(args) => router::run(args),
    }
}

/// Logs on stderr: `RUST_LOG` if set (e.g. `RUST_LOG=info`), else warnings, and what the
/// MAVLink backend says about the vehicle (handshake, ArduSub's STATUSTEXT, neutral, disarm).
fn init_logs() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn,shoal_mavlink=info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Command::Run(args) = &cli.command
        && args.uses_zenoh()
    {
        // SAFETY: no other thread exists yet (argument parsing starts none).
        unsafe { shoal_link::session::use_one_zenoh_thread() };
    }
    init_logs();
    match dispatch(&cli.command) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }
}

//! `shoal run SCENARIO [--json] [--out DIR] [--seed N]`: runs a scenario in-process (the direct
//! lockstep transport), deterministically, and reports it.
//!
//! - default: a table of every tracked axis's metrics on stdout;
//! - `--json`: exactly one JSON object on stdout, the shape of
//!   `docs/contracts/run-summary.schema.json`;
//! - `--out DIR`: also `summary.json`, a CSV per vehicle, PNG plots and `report.md` in DIR.
//!
//! A progress bar is drawn on stderr when it is a terminal and `--json` is not given.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use shoal_scenario::runner::Run;
use shoal_scenario::summary::{RunSummary, Transport};
use shoal_scenario::{Scenario, output};

use crate::CommandResult;
use shoal_link::affinity::{self, ChainCpu};

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scenario file (TOML), e.g. scenarios/paper/yaw-sine.toml
    pub scenario: PathBuf,
    /// Print the run summary as one JSON object on stdout (no progress bar)
    #[arg(long)]
    pub json: bool,
    /// Write summary.json, CSV trajectories, PNG plots and report.md into this directory
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override the scenario's seed (sensor noise)
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// How samples and commands travel: `direct` (in-process calls, the fast default) or
    /// `zenoh` (the tank, every agent and a shore in this process, over Zenoh sessions on
    /// 127.0.0.1; metrics bit-identical to direct)
    #[arg(long, value_enum, default_value_t = TransportArg::Direct)]
    pub transport: TransportArg,
    /// With `--transport zenoh`: the agents share one Zenoh session (`shared`, as agents
    /// hosted by one process would: one link, batched) or have one each (`each`, the shape
    /// of a deployment with one `shoal agent` per vehicle)
    #[arg(long, value_enum, default_value_t = AgentSessionsArg::Shared)]
    pub agent_sessions: AgentSessionsArg,
    /// With `--transport zenoh`: the CPU for the lockstep chain (the tank's loop and Zenoh's
    /// thread, which hand every tick to each other): `auto` (the CPU the run starts on, when
    /// there is more than one), `none` (the kernel places every thread) or a CPU number. The
    /// shore and the agents' tasks run on the other CPUs
    #[arg(long, value_name = "auto|none|N", default_value_t = ChainCpu::Auto)]
    pub chain_cpu: ChainCpu,
}

/// `--agent-sessions`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AgentSessionsArg {
    Shared,
    Each,
}

impl RunArgs {
    /// Whether this run opens Zenoh sessions (all in this process).
    pub fn uses_zenoh(&self) -> bool {
        self.transport == TransportArg::Zenoh
    }
}

/// `--transport`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TransportArg {
    Direct,
    Zenoh,
}

/// A tick progress bar on a terminal's stderr; hidden for `--json` or without a terminal.
pub fn progress_bar(json: bool) -> ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40.cyan/blue}] {pos}/{len} ticks, {elapsed_precise} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

pub fn run(args: &RunArgs) -> CommandResult {
    let scenario = Scenario::load(&args.scenario)?;
    let mut run = match args.transport {
        TransportArg::Direct => Run::new(&scenario, args.seed)?,
        TransportArg::Zenoh => Run::world(&scenario, args.seed)?,
    }
    .with_trace(args.out.is_some());
    let bar = progress_bar(args.json);
    bar.set_length(run.n_ticks);
    bar.set_prefix(scenario.spec.name.clone());
    let start = Instant::now();
    let transport = match args.transport {
        TransportArg::Direct => {
            run.run_to_end(|tick, _| {
                if tick % 16 == 0 {
                    bar.set_position(tick);
                }
            })?;
            Transport::Direct
        }
        TransportArg::Zenoh => {
            // The tank, the agents and a shore over Zenoh (shoal_sim::fleet). This thread runs
            // the tank's loop and opens the first session, so Zenoh's thread starts from it
            // and shares its CPU (shoal_link::affinity).
            let placement = affinity::place_chain(args.chain_cpu)
                .map_err(|e| format!("--chain-cpu {}: {e}", args.chain_cpu))?;
            let rt = affinity::fleet_runtime(placement)?;
            // The shore's MCAP file: kept in --out DIR, else a scratch file removed afterwards.
            let record = match &args.out {
                Some(dir) => {
                    std::fs::create_dir_all(dir)
                        .map_err(|e| format!("creating `{}`: {e}", dir.display()))?;
                    dir.join("shore.mcap")
                }
                None => std::env::temp_dir().join(format!("shoal-run-{}.mcap", std::process::id())),
            };
            let sessions = match args.agent_sessions {
                AgentSessionsArg::Shared => shoal_sim::AgentSessions::Shared,
                AgentSessionsArg::Each => shoal_sim::AgentSessions::Each,
            };
            let zrun = rt.block_on(shoal_sim::run_in_process(
                &scenario,
                run,
                &record,
                sessions,
                |tick| {
                    if tick % 16 == 0 {
                        bar.set_position(tick);
                    }
                },
            ));
            if args.out.is_none() {
                let _ = std::fs::remove_file(&record);
            }
            let zrun = zrun?;
            let st = &zrun.stats;
            eprintln!(
                "lockstep over zenoh: {} vehicles, {} ticks in {:.3} s ({:.0} ticks/s; {:.2} s with startup and shutdown); sample -> command latency p50 {} us, p99 {} us; {} missed deadlines; {}",
                zrun.agents.len(),
                st.ticks,
                zrun.loop_s,
                st.ticks as f64 / zrun.loop_s.max(1e-9),
                zrun.total_s,
                st.latency_quantile_us(0.5).unwrap_or(0),
                st.latency_quantile_us(0.99).unwrap_or(0),
                st.missed_deadlines,
                match placement {
                    Some(p) => format!("tank and zenoh on CPU {}", p.chain_cpu),
                    None => "no CPU placement".to_string(),
                }
            );
            let acked = zrun
                .shore
                .last
                .vehicles
                .iter()
                .filter(|v| v.start_epoch_s.is_some())
                .count();
            eprintln!(
                "shore: {acked} of {} path(s) acknowledged, {} warning(s) or alarm(s), {} message(s) recorded{}",
                zrun.shore.last.vehicles.len(),
                zrun.shore_alerts,
                zrun.shore.recorded,
                match &args.out {
                    Some(_) => format!(" to {}", record.display()),
                    None => String::new(),
                }
            );
            run = zrun.run;
            Transport::Zenoh
        }
    };
    bar.finish_and_clear();
    let summary = run.summary(transport, start.elapsed().as_secs_f64());
    if let Some(dir) = &args.out {
        // As a person would type it: `shoal run …`, whatever the binary's path.
        let command = std::iter::once("shoal".to_string())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" ");
        let files = output::write_all(dir, &scenario, &run, &summary, &command)?;
        if !args.json {
            println!("wrote {} files to {}", files.len(), dir.display());
        }
    }
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print_table(&summary);
    }
    let ok = summary.vehicles.iter().all(|v| v.completed);
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}

pub(crate) fn print_table(s: &RunSummary) {
    println!(
        "{}: {:.2} s simulated in {} ticks, {:.2} s wall ({:.0}× real time), seed {}",
        s.scenario, s.sim_time_s, s.ticks, s.wall_time_s, s.realtime_factor, s.seed
    );
    // The vehicle column fits the longest id (variants make long ones).
    let w = s
        .vehicles
        .iter()
        .map(|v| v.id.len())
        .max()
        .unwrap_or(0)
        .max(24);
    println!(
        "{:<w$} {:<10} {:<6} {:>10} {:>10} {:>10} {:>12} {:>10}",
        "vehicle", "controller", "axis", "RMSE", "IAE", "max |e|", "effort", "sat (s)"
    );
    for v in &s.vehicles {
        for (axis, m) in &v.axes {
            println!(
                "{:<w$} {:<10} {:<6} {:>7.4} {:<3}{:>10.3} {:>10.4} {:>12.1} {:>10.2}",
                v.id,
                v.controller.as_str(),
                axis.name(),
                m.rmse,
                m.unit.as_str(),
                m.iae,
                m.max_abs,
                m.effort,
                m.saturated_s
            );
        }
        if let Some(f) = &v.failsafe {
            println!("{:<w$} failsafe at {:.2} s: {}", v.id, f.t_s, f.reason);
        }
    }
    for c in &s.collisions {
        println!(
            "collision at {:.2} s: {} – {} ({:.3} N·s)",
            c.t_s, c.a, c.b, c.impulse
        );
    }
}

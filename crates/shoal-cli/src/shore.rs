//! `shoal shore --mission FILE [--zenoh-config FILE] [--record FILE] [--journal FILE]
//! [--fresh] [--clock tank|wall] [--json]`: the shore station of one fleet running one
//! mission (`shoal_shore`).
//!
//! It validates the mission file (errors name the file, line and field), opens a Zenoh
//! session, discovers the vehicles by their liveliness tokens, deconflicts and assigns the
//! paths with a common start epoch, watches the fleet, and records every message it receives
//! to an MCAP file (never overwriting one: an existing file is kept and the next free name
//! beside it, `shore-m.1.mcap`, … written). Its mission state goes to a journal
//! (`<record stem>.journal.json`); started again with the same arguments, it resumes from the
//! journal instead of planning the mission again (`docs/protocol.md` §13).
//!
//! **Operator commands** come on stdin, one per line: `hold VEHICLE|all`, `resume …`,
//! `surface …`, `abort …` (`shoal_shore::operator`: a hold pauses the vehicle's path, a resume
//! goes on from where it paused), `table` (the fleet table now), `help`. Every
//! `--table-every` seconds the fleet table — per vehicle its link, mode, failsafe state, % of
//! path done, tracking error, age of its last message and what the operator asked — goes to
//! stderr.
//!
//! **The console** (`--console 127.0.0.1:8080`, `shoal_console`): a web page with the vehicles
//! on a plan and a depth view, the fleet table, the alerts and events, the mission's progress,
//! and hold, resume, surface and abort per vehicle and for the fleet — the same commands as
//! stdin's. It listens on loopback unless `--console-public`; every request needs the token
//! printed with its URL at start (or read from `--console-token-file`).
//!
//! Every report is one line on stdout — a sentence, or with `--json` one JSON
//! object per line (`{"t_s":…,"level":…,"vehicle":…,"event":…,"detail":…}`), the last line
//! being `{"event":"summary",…}`. Exit code 0 when every vehicle completed its path, 3 when
//! the mission ended (or was stopped) otherwise, 1 on an error. A journal of a finished
//! mission: nothing is run, the summary is printed again with the code it gave.

use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use clap::{Args, ValueEnum};
use serde::Serialize;
use shoal_link::session::{self, CLOSE_TIMEOUT, OPEN_TIMEOUT};
use shoal_msgs::{CommandKind, VehicleId};
use shoal_shore::deconflict::{Settings, Track, deconflict};
use shoal_shore::journal::{self, Journal};
use shoal_shore::node::{self, ClockSource, Controls, FleetView, NodeOptions, Start};
use shoal_shore::shore::{Target, format_table};
use shoal_shore::{Level, Mission, Report, Summary};
use tokio::sync::{mpsc, watch};

use crate::CommandResult;
use crate::replay::{ConsoleOptions, announce};

#[derive(Debug, Args)]
pub struct ShoreArgs {
    /// The mission file (TOML), e.g. scenarios/missions/two-lirmia.toml
    #[arg(long, value_name = "FILE")]
    pub mission: PathBuf,
    /// A Zenoh configuration (JSON5, e.g. deploy/zenoh/shore-client.json5); default: a client
    /// of the router at tcp/127.0.0.1:7447
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// The MCAP file every received message is written to [default: shore-<mission>.mcap].
    /// An existing file is never overwritten: the first free name of FILE's stem numbered
    /// .1, .2, … is written instead (the summary's `record` names it)
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// The journal of the mission's state [default: <record stem>.journal.json beside the
    /// requested record]. If it exists, the shore resumes from it: same start epoch,
    /// acknowledged paths kept, known outcomes kept. A journal of a finished mission: the
    /// shore prints its summary and exits with its code. A journal of another mission
    /// (name or file content) is an error. Format and rules: docs/protocol.md §13
    #[arg(long, value_name = "FILE")]
    pub journal: Option<PathBuf>,
    /// Start the mission over: an existing journal is renamed aside (the first free name of
    /// its stem numbered .1, .2, …), never deleted
    #[arg(long)]
    pub fresh: bool,
    /// Fleet time: the tank's clock messages (simulation), or Unix time (a real deployment)
    #[arg(long, value_enum, default_value_t = ClockArg::Tank)]
    pub clock: ClockArg,
    /// With `--clock tank`: raise an alarm (`clock_stopped`) when no clock has come from the
    /// tank for this many seconds of wall time — fleet time and the mission stand still until
    /// it does (0: never)
    #[arg(long, value_name = "SECONDS", default_value_t = 30.0)]
    pub clock_timeout_s: f64,
    /// One JSON object per line on stdout instead of sentences
    #[arg(long)]
    pub json: bool,
    /// Print the fleet table to stderr every this many seconds of wall time (0: never; `table`
    /// on stdin prints it at once)
    #[arg(long, value_name = "SECONDS", default_value_t = 5.0)]
    pub table_every: f64,
    /// Serve the live console, a web page (plan and depth views, the fleet table, alerts,
    /// hold/resume/surface/abort), on ADDR, e.g. 127.0.0.1:8080 (port 0: any free port);
    /// loopback only unless --console-public. Its URL, with the token, goes to stderr
    #[arg(long, value_name = "ADDR")]
    pub console: Option<SocketAddr>,
    #[command(flatten)]
    pub console_options: ConsoleOptions,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ClockArg {
    Tank,
    Wall,
}

#[derive(Serialize)]
struct SummaryLine<'a> {
    event: &'static str,
    #[serde(flatten)]
    summary: &'a Summary,
    /// The mission ended by itself (false: stopped by a signal first).
    ended: bool,
    /// The MCAP file this run wrote (the last one, for an already finished mission).
    record: Option<&'a Path>,
    journal: &'a Path,
    /// The journal this run resumed from (`null`: planned afresh).
    resumed_from: Option<&'a Path>,
    /// Nothing was run: the journal's mission was already over.
    already_finished: bool,
    received: u64,
    recorded: u64,
    queries: u64,
}

fn print_report(r: &Report, json: bool) {
    let mut out = std::io::stdout().lock();
    let _ = if json {
        match serde_json::to_string(r) {
            Ok(line) => writeln!(out, "{line}"),
            Err(_) => Ok(()),
        }
    } else {
        let level = match r.level {
            Level::Info => "info ",
            Level::Warn => "WARN ",
            Level::Alarm => "ALARM",
        };
        let who = r
            .vehicle
            .as_ref()
            .map_or("fleet".to_owned(), |v| v.to_string());
        let what = serde_json::to_value(&r.what)
            .ok()
            .and_then(|v| v.get("event").and_then(|e| e.as_str()).map(str::to_owned))
            .unwrap_or_default();
        writeln!(
            out,
            "[t = {:9.2} s] {level} {who:<12} {what}: {}",
            r.t_s, r.detail
        )
    };
    let _ = out.flush();
}

fn print_summary(line: &SummaryLine, json: bool) {
    let mut out = std::io::stdout().lock();
    if json {
        if let Ok(s) = serde_json::to_string(line) {
            let _ = writeln!(out, "{s}");
        }
    } else {
        let s = line.summary;
        let _ = writeln!(
            out,
            "\nmission `{}` {} at t = {:.2} s{}",
            s.mission,
            if s.success {
                "completed"
            } else {
                "ended without every vehicle completing"
            },
            s.t_s,
            if line.ended { "" } else { " (stopped)" }
        );
        let _ = writeln!(
            out,
            "{:<14} {:<15} {:>9} {:>8} {:>5} {:>7}  tracking error (RMS / max)",
            "vehicle", "outcome", "start s", "attempts", "lost", "states"
        );
        for v in &s.vehicles {
            let errors: Vec<String> = v
                .errors
                .iter()
                .map(|e| format!("{} {:.3}/{:.3} {}", e.axis, e.rms, e.max_abs, e.axis.unit()))
                .collect();
            let outcome = serde_json::to_value(v.outcome)
                .ok()
                .and_then(|o| o.as_str().map(str::to_owned))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "{:<14} {:<15} {:>9} {:>8} {:>5} {:>7}  {}",
                v.vehicle.as_str(),
                outcome,
                v.start_epoch_s
                    .map_or("-".to_owned(), |t| format!("{t:.2}")),
                v.attempts,
                v.times_lost,
                v.state_messages,
                errors.join(", ")
            );
        }
        if let Some(record) = line.record {
            let _ = writeln!(
                out,
                "recorded {} messages to {}",
                line.recorded,
                record.display()
            );
        }
    }
    let _ = out.flush();
}

fn exit_code(line: &SummaryLine) -> ExitCode {
    if line.ended && line.summary.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    }
}

/// One line of the command input: a command for a target, the table, or help.
#[derive(Debug, PartialEq)]
enum Input {
    Command(Target, CommandKind),
    Table,
    Help,
}

const INPUT_HELP: &str = "commands: hold|resume|surface|abort VEHICLE|all, table, help";

fn parse_input(line: &str) -> Result<Option<Input>, String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let command = match words.first() {
        None => return Ok(None),
        Some(&"table" | &"status") if words.len() == 1 => return Ok(Some(Input::Table)),
        Some(&"help" | &"?") => return Ok(Some(Input::Help)),
        Some(&"hold" | &"pause") => CommandKind::Hold,
        Some(&"resume") => CommandKind::Resume,
        Some(&"surface") => CommandKind::Surface,
        Some(&"abort") => CommandKind::Abort,
        Some(w) => return Err(format!("unknown command `{w}` ({INPUT_HELP})")),
    };
    let target = match words[1..] {
        ["all"] => Target::Fleet,
        [v] => Target::Vehicle(VehicleId::new(v).map_err(|e| format!("`{v}`: {e}"))?),
        _ => return Err(format!("`{}` takes one vehicle id or `all`", words[0])),
    };
    Ok(Some(Input::Command(target, command)))
}

/// Reads operator commands from stdin until its end (a thread: stdin has no async reader in
/// the std library, and a blocked read must not hold a runtime worker).
fn command_input(
    tx: mpsc::UnboundedSender<(Target, CommandKind)>,
    view: watch::Receiver<FleetView>,
) {
    std::thread::spawn(move || {
        for line in std::io::stdin().lines() {
            let Ok(line) = line else { break };
            match parse_input(&line) {
                Ok(Some(Input::Command(target, command))) => {
                    if tx.send((target, command)).is_err() {
                        break;
                    }
                }
                Ok(Some(Input::Table)) => print_table(&view.borrow()),
                Ok(Some(Input::Help)) => eprintln!("shore: {INPUT_HELP}"),
                Ok(None) => {}
                Err(e) => eprintln!("shore: {e}"),
            }
        }
    });
}

fn print_table(view: &FleetView) {
    let Some(t_s) = view.t_s else {
        eprintln!("shore: no fleet time yet (waiting for the clock)");
        return;
    };
    eprint!("{}", format_table(t_s, &view.vehicles));
}

pub fn run(args: &ShoreArgs) -> CommandResult {
    if !(args.table_every >= 0.0 && args.table_every.is_finite()) {
        return Err(format!(
            "--table-every: {} is not a number of seconds ≥ 0",
            args.table_every
        )
        .into());
    }
    let clock_timeout = match args.clock_timeout_s {
        0.0 => None,
        s if s.is_finite() && s > 0.0 => Some(std::time::Duration::from_secs_f64(s)),
        s => {
            return Err(format!("--clock-timeout-s must be a finite number >= 0, got {s}").into());
        }
    };
    let mission = Mission::load(&args.mission)?;
    let console = match args.console {
        Some(addr) => {
            let fleet = shoal_console::Fleet {
                paths: shoal_console::wire::mission_paths(&mission),
                ..Default::default()
            };
            let (token, fleet) = args.console_options.prepare(addr, fleet)?;
            let info = shoal_console::wire::Info::new(
                shoal_console::Mode::Live,
                mission.id.as_str(),
                mission.fleet.as_str(),
                &fleet,
            );
            let info = serde_json::to_string(&info)?;
            Some((addr, token, info, fleet))
        }
        None => None,
    };
    let record = args
        .record
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("shore-{}.mcap", mission.id)));
    let journal = args
        .journal
        .clone()
        .unwrap_or_else(|| journal::default_path(&record));
    let shore = match node::start(mission.clone(), &journal, args.fresh)? {
        Start::Fresh { shore, set_aside } => {
            if let Some(aside) = set_aside {
                eprintln!(
                    "shore: --fresh: the journal {} is set aside as {}",
                    journal.display(),
                    aside.display()
                );
            }
            shore
        }
        Start::Resume { shore, .. } => {
            eprintln!("shore: resuming from the journal {}", journal.display());
            shore
        }
        Start::Finished { summary, journal } => {
            eprintln!(
                "shore: mission `{}` is already finished (journal {}); --fresh starts it over",
                summary.mission,
                journal.display()
            );
            let records = Journal::load(&journal)?
                .map(|j| j.records)
                .unwrap_or_default();
            let line = SummaryLine {
                event: "summary",
                summary: &summary,
                ended: true,
                record: records.last().map(PathBuf::as_path),
                journal: &journal,
                resumed_from: None,
                already_finished: true,
                received: 0,
                recorded: 0,
                queries: 0,
            };
            print_summary(&line, args.json);
            return Ok(exit_code(&line));
        }
    };
    let config = match &args.zenoh_config {
        Some(f) => session::load_config(f)?,
        None => session::default_client()?,
    };
    // Deconfliction of the whole fleet, as a preview: the decision is taken again for the
    // vehicles actually present when the mission starts.
    let tracks: Vec<Track> = mission.vehicles.iter().map(Track::from).collect();
    match deconflict(&tracks, &Settings::from(&mission.deconfliction)) {
        Ok(shifts) => {
            for (v, s) in mission.vehicles.iter().zip(&shifts) {
                if *s > 0.0 {
                    eprintln!("shore: deconfliction delays `{}` by {s} s", v.id);
                }
            }
        }
        Err(c) => eprintln!(
            "shore: warning: with every vehicle present, the mission would be refused: {c}"
        ),
    }
    eprintln!(
        "shore: mission `{}` (fleet `{}`, {} vehicle(s)) from {}; recording to {}; journal {}",
        mission.id,
        mission.fleet,
        mission.vehicles.len(),
        args.mission.display(),
        record.display(),
        journal.display()
    );
    let mut options = NodeOptions::new(record.clone());
    options.keep_existing_record = true;
    options.journal = Some(journal.clone());
    options.clock = match args.clock {
        ClockArg::Tank => ClockSource::Tank,
        ClockArg::Wall => ClockSource::Wall,
    };
    options.clock_timeout = clock_timeout;
    let resumed_from = shore.resumed_from().map(Path::to_path_buf);
    let json = args.json;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let (command_tx, command_rx) = mpsc::unbounded_channel();
    let (view_tx, view_rx) = watch::channel(FleetView::default());
    let console_commands = console.as_ref().map(|_| command_tx.clone());
    command_input(command_tx, view_rx.clone());
    let controls = Controls {
        commands: Some(command_rx),
        view: Some(view_tx),
        // The console's frames: 10 Hz (the issue asks ≥ 5 Hz); the table alone, 5 Hz.
        view_period: std::time::Duration::from_millis(if console.is_some() { 100 } else { 200 }),
    };
    let table_every = args.table_every;
    let run = runtime.block_on(async move {
        let hub = match (console, console_commands) {
            (Some((addr, token, info, fleet)), Some(to_shore)) => Some(
                start_console(addr, token, info, fleet, to_shore, view_rx.clone(), json).await?,
            ),
            _ => None,
        };
        let session = session::open(config, OPEN_TIMEOUT).await?;
        if table_every > 0.0 {
            let view = view_rx.clone();
            tokio::spawn(async move {
                let mut every =
                    tokio::time::interval(std::time::Duration::from_secs_f64(table_every));
                every.tick().await;
                loop {
                    every.tick().await;
                    print_table(&view.borrow());
                }
            });
        }
        let result = node::run_controlled(
            &session,
            *shore,
            options,
            controls,
            |r| {
                print_report(r, json);
                if let Some(hub) = &hub {
                    hub.publish_report(r);
                }
            },
            shutdown(),
        )
        .await;
        session::close(session, CLOSE_TIMEOUT).await;
        Ok::<_, Box<dyn std::error::Error>>(result?)
    })?;
    let line = SummaryLine {
        event: "summary",
        summary: run.summary.as_ref().unwrap_or(&run.last),
        ended: run.summary.is_some(),
        record: Some(&run.record),
        journal: &journal,
        resumed_from: resumed_from.as_deref(),
        already_finished: false,
        received: run.received,
        recorded: run.recorded,
        queries: run.queries,
    };
    print_summary(&line, json);
    Ok(exit_code(&line))
}

/// Binds and serves the console on the shore's runtime: the fleet view becomes its frames, its
/// commands go to the shore's command path (said on stderr, as stdin's would be carried out:
/// the shore's `operator_command` report follows).
async fn start_console(
    addr: SocketAddr,
    token: shoal_console::Token,
    info: String,
    fleet: shoal_console::Fleet,
    to_shore: mpsc::UnboundedSender<(Target, CommandKind)>,
    view: watch::Receiver<FleetView>,
    json: bool,
) -> Result<Arc<shoal_console::Hub>, Box<dyn std::error::Error>> {
    let (tx, mut rx) = mpsc::unbounded_channel::<(Target, CommandKind)>();
    let hub = shoal_console::Hub::new(token.clone(), info, Some(tx), None);
    let console = shoal_console::Console::bind(addr, hub.clone())
        .await
        .map_err(|e| format!("--console {addr}: {e}"))?;
    announce("shore", console.local_addr()?, &token, json);
    tokio::spawn(async move {
        while let Some((target, command)) = rx.recv().await {
            eprintln!(
                "shore: console: {} {target}",
                shoal_shore::shore::command_name(command)
            );
            if to_shore.send((target, command)).is_err() {
                break;
            }
        }
    });
    tokio::spawn(shoal_console::follow(view, Arc::new(fleet), hub.clone()));
    tokio::spawn(async move {
        if let Err(e) = console.serve(std::future::pending()).await {
            eprintln!("shore: console: {e}");
        }
    });
    Ok(hub)
}

/// Ctrl-C or SIGTERM: stop, and still finish the MCAP file.
async fn shutdown() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_lines_parse_or_say_why_not() {
        let auv2 = VehicleId::new("auv2").unwrap();
        assert_eq!(
            parse_input("hold auv2"),
            Ok(Some(Input::Command(
                Target::Vehicle(auv2.clone()),
                CommandKind::Hold
            )))
        );
        assert_eq!(
            parse_input("  resume   all "),
            Ok(Some(Input::Command(Target::Fleet, CommandKind::Resume)))
        );
        assert_eq!(
            parse_input("abort auv2"),
            Ok(Some(Input::Command(
                Target::Vehicle(auv2),
                CommandKind::Abort
            )))
        );
        assert_eq!(parse_input("table"), Ok(Some(Input::Table)));
        assert_eq!(parse_input(""), Ok(None));
        assert!(
            parse_input("dive auv2")
                .unwrap_err()
                .contains("unknown command `dive`")
        );
        assert!(parse_input("hold").unwrap_err().contains("one vehicle id"));
        assert!(
            parse_input("hold a b")
                .unwrap_err()
                .contains("one vehicle id")
        );
        assert!(parse_input("hold a/b").unwrap_err().contains("`a/b`"));
    }
}

//! `shoal replay FILE.mcap [--console ADDR] [--speed X] [--mission FILE]`: a recording of
//! `shoal shore` played in the console's page (`shoal_console`), the post-mission review —
//! the vehicles on the plan and depth views, the fleet table and the events as they were, and
//! the tracking-error plots of the whole mission, with play, pause, seek and speed on the
//! page. A file cut short (a killed shore) plays up to where it ends. It serves until Ctrl-C.
//!
//! The console options (`--console-token-file`, `--console-public`, `--console-agent`) are
//! also `shoal shore`'s ([`ConsoleOptions`]).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use clap::Args;
use shoal_console::replay::Recording;
use shoal_console::wire::{Fleet, Info, Mode};
use shoal_console::{Console, Hub, Token, check_listen};
use shoal_shore::Mission;

use crate::CommandResult;

/// What `shoal shore --console` and `shoal replay` share.
#[derive(Debug, Clone, Args)]
pub struct ConsoleOptions {
    /// Let the console listen on a non-loopback address: whoever reaches it with the token
    /// commands the fleet, over plain HTTP
    #[arg(long)]
    pub console_public: bool,
    /// The console's access token: the first line of FILE (16 or more of A-Z a-z 0-9 - _)
    /// [default: 128 random bits, printed with the console's URL]
    #[arg(long, value_name = "FILE")]
    pub console_token_file: Option<PathBuf>,
    /// The vehicles' agent file (e.g. scenarios/missions/fleet/two-lirmia-agent.toml): the
    /// console shows thrust as a share of its thrusters' limits and the tank from its geofence
    #[arg(long, value_name = "FILE")]
    pub console_agent: Option<PathBuf>,
}

impl ConsoleOptions {
    /// The token, checked address and agent-file facts, before anything starts.
    pub fn prepare(&self, addr: SocketAddr, fleet: Fleet) -> Result<(Token, Fleet), String> {
        check_listen(addr, self.console_public).map_err(|e| format!("--console: {e}"))?;
        let token = match &self.console_token_file {
            Some(f) => Token::from_file(f).map_err(|e| format!("--console-token-file: {e}"))?,
            None => Token::random().map_err(|e| e.to_string())?,
        };
        let fleet = match &self.console_agent {
            Some(f) => fleet.with_agent(&agent_setup(f)?),
            None => fleet,
        };
        Ok((token, fleet))
    }
}

fn agent_setup(file: &Path) -> Result<shoal_agent::setup::AgentSetup, String> {
    let agent =
        shoal_agent::file::AgentFile::load(file).map_err(|e| format!("--console-agent: {e}"))?;
    agent
        .setup(file)
        .map_err(|e| format!("--console-agent: {e}"))
}

/// The URL to open (with the token), on stderr; with `json`, also `{"event":
/// "console_listening","url":…}` (without the token) on stdout, for scripts.
pub fn announce(who: &str, addr: SocketAddr, token: &Token, json: bool) {
    let host = if addr.ip().is_unspecified() {
        "127.0.0.1".to_owned()
    } else if addr.is_ipv6() {
        format!("[{}]", addr.ip())
    } else {
        addr.ip().to_string()
    };
    let url = format!("http://{host}:{}/", addr.port());
    eprintln!("{who}: console at {url}?token={}", token.as_str());
    if json {
        println!(
            "{}",
            serde_json::json!({ "event": "console_listening", "url": url })
        );
    }
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording: an MCAP file written by `shoal shore`
    pub file: PathBuf,
    /// Where the console listens (port 0: any free port)
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    pub console: SocketAddr,
    /// Playback speed, × real time
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    pub speed: f64,
    /// The mission file it ran: where vehicles whose paths do not drive x-y keep station, for
    /// the plan view
    #[arg(long, value_name = "FILE")]
    pub mission: Option<PathBuf>,
    #[command(flatten)]
    pub options: ConsoleOptions,
    /// Also print `{"event":"console_listening","url":…}` on stdout
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &ReplayArgs) -> CommandResult {
    if !(args.speed > 0.0 && args.speed.is_finite()) {
        return Err(format!("--speed: {} is not a number > 0", args.speed).into());
    }
    let bytes = std::fs::read(&args.file).map_err(|e| format!("{}: {e}", args.file.display()))?;
    let (messages, cut) = shoal_shore::record::read_partial(&bytes);
    if let Some(e) = cut {
        eprintln!(
            "replay: {}: read {} message(s), then: {e} (a recording cut short plays up to there)",
            args.file.display(),
            messages.len()
        );
    }
    let recording =
        Recording::from_messages(&messages).map_err(|e| format!("{}: {e}", args.file.display()))?;
    let mut paths = recording.paths.clone();
    if let Some(file) = &args.mission {
        let mission = Mission::load(file)?;
        for v in &mission.vehicles {
            if let Some(p) = paths.get_mut(&v.id) {
                p.station_ne_m = v.station_ne_m;
            }
        }
    }
    let fleet = Fleet {
        paths,
        ..Fleet::default()
    };
    let (token, fleet) = args.options.prepare(args.console, fleet)?;
    let (t0, t1) = recording.span_s();
    eprintln!(
        "replay: {}: mission `{}` (fleet `{}`), {} vehicle(s), t = {t0:.2} … {t1:.2} s{}",
        args.file.display(),
        recording.mission,
        recording.fleet,
        recording.vehicles().len(),
        match &recording.skipped {
            (0, _) => String::new(),
            (n, Some(topic)) =>
                format!("; {n} message(s) that do not decode left out (first on {topic})"),
            (n, None) => format!("; {n} message(s) left out"),
        }
    );
    let mut info = Info::new(Mode::Replay, &recording.mission, &recording.fleet, &fleet);
    info.replay = Some(&recording.story);
    let info = serde_json::to_string(&info)?;
    let (control_tx, control_rx) = tokio::sync::mpsc::unbounded_channel();
    let hub = Hub::new(token.clone(), info, None, Some(control_tx));
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let speed = args.speed;
    let addr = args.console;
    let json = args.json;
    let recording = Arc::new(recording);
    runtime.block_on(async move {
        let console = Console::bind(addr, hub.clone())
            .await
            .map_err(|e| format!("--console {addr}: {e}"))?;
        announce("replay", console.local_addr()?, &token, json);
        tokio::spawn(shoal_console::play(
            recording,
            Arc::new(fleet),
            hub,
            control_rx,
            speed,
            Duration::from_millis(100),
        ));
        console
            .serve(async {
                let _ = tokio::signal::ctrl_c().await;
            })
            .await?;
        Ok::<_, Box<dyn std::error::Error>>(())
    })?;
    Ok(ExitCode::SUCCESS)
}

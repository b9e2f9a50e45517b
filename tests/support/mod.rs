//! What the whole-system tests share: the `shoal` binary, a router session owned by the test,
//! child processes that are killed (by id) when dropped, their output as lines to wait on, an
//! observer of the fleet's traffic, and a TCP forwarder that can cut a link.
//!
//! Every wait is bounded and, when it runs out, panics with what it was waiting for and the
//! tail of what it saw.

#![allow(dead_code)]

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::Value;
use shoal_link::session;
use zenoh::Session;

/// The `shoal` binary cargo built for these tests.
pub fn shoal() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_shoal"))
}

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("repo root")
}

/// The Python packages of the interop tests, pinned; selenium drives Debian's chromium in
/// tests/console.rs (4.50: 4.55 needs a certifi newer than PyPI serves here).
pub const PYTHON_PACKAGES: &[(&str, &str)] = &[
    ("eclipse-zenoh", "1.10.2"),
    ("pymavlink", "2.4.50"),
    ("selenium", "4.50.0"),
];

fn run_checked(cmd: &mut Command, what: &str) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `target/python-venv` with [`PYTHON_PACKAGES`] installed from PyPI (created or fixed if
/// needed, once per test binary even when tests ask at the same time); its `python`.
pub fn python_venv() -> PathBuf {
    static LOCK: Mutex<()> = Mutex::new(());
    let _one_at_a_time = LOCK.lock().unwrap_or_else(|p| p.into_inner());
    let target = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("target dir")
        .to_path_buf();
    let venv = target.join("python-venv");
    let python = venv.join("bin/python");
    let installed = |p: &Path| {
        let check = PYTHON_PACKAGES
            .iter()
            .map(|(name, v)| format!("m.version('{name}') == '{v}'"))
            .collect::<Vec<_>>()
            .join(" and ");
        Command::new(p)
            .args([
                "-c",
                &format!("import importlib.metadata as m, sys; sys.exit(0 if {check} else 1)"),
            ])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if installed(&python) {
        return python;
    }
    if !python.exists() {
        let system = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        run_checked(
            Command::new(&system)
                .args(["-m", "venv", "--clear"])
                .arg(&venv),
            "creating the Python venv",
        );
    }
    let pins: Vec<String> = PYTHON_PACKAGES
        .iter()
        .map(|(name, v)| format!("{name}=={v}"))
        .collect();
    run_checked(
        Command::new(venv.join("bin/pip"))
            .args([
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "--timeout",
                "60",
                "--retries",
                "3",
            ])
            .args(&pins),
        "pip install of the interop tests' packages",
    );
    assert!(installed(&python), "{pins:?} not importable after install");
    python
}

/// A fresh directory for one test's files, under cargo's target tmp dir.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// The router of a test fleet: a Zenoh session in router mode on a free loopback port, owned
/// by the test (it also observes the traffic).
pub struct Router {
    pub session: Session,
    pub port: u16,
}

impl Router {
    pub async fn open() -> Self {
        let (session, port) = session::open_loopback_router()
            .await
            .expect("router session");
        Self { session, port }
    }

    pub async fn close(self) {
        session::close(self.session, Duration::from_secs(3)).await;
    }

    /// Waits (at most `timeout`) until this router sees the shore's liveliness token of fleet
    /// `lab`; panics with the tail of `shore`'s output if it does not.
    pub async fn wait_shore(&self, shore: &Proc, timeout: Duration) {
        let token = "shoal/lab/shore/alive".to_string();
        shoal_link::wait_alive(&self.session, &token, std::slice::from_ref(&token), timeout)
            .await
            .unwrap_or_else(|e| panic!("{e}\n{}", shore.tail()));
    }
}

/// A client config for the child processes: connect to `port` on 127.0.0.1, listen nowhere.
pub fn client_config(dir: &Path, name: &str, port: u16) -> PathBuf {
    let path = dir.join(format!("{name}.json5"));
    let text = format!(
        r#"{{
  mode: "client",
  connect: {{ endpoints: ["tcp/127.0.0.1:{port}"], timeout_ms: 10000 }},
  listen: {{ endpoints: [] }},
  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
  adminspace: {{ enabled: false }},
}}
"#
    );
    std::fs::write(&path, text).expect("zenoh config");
    path
}

/// Tests that load both cores for long (a fleet of processes whose timing they judge, the
/// 32-vehicle run) take this, one at a time (`ONE_HEAVY_TEST.lock().await`, or
/// `.blocking_lock()` outside a runtime): beside each other, a fleet's shore or a thawed agent
/// is starved for seconds, past what the test is about.
pub static ONE_HEAVY_TEST: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// `v`'s entry in the `vehicles` of a shore summary (`--json`'s `summary` line).
pub fn vehicle_summary<'a>(summary: &'a Value, v: &str) -> &'a Value {
    summary["vehicles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["vehicle"] == v)
        .unwrap_or_else(|| panic!("{v} not in {summary}"))
}

/// A child process: stdout as lines on a channel (and kept), stderr in a log file. Killed and
/// reaped when dropped.
pub struct Proc {
    pub name: String,
    child: Child,
    lines: Receiver<String>,
    seen: Arc<Mutex<VecDeque<String>>>,
    pub log: PathBuf,
}

impl Proc {
    /// `shoal ARGS…` in the repository root.
    pub fn spawn(name: &str, dir: &Path, args: &[&str]) -> Self {
        Self::spawn_program(name, dir, &shoal(), args)
    }

    /// `PROGRAM ARGS…` in the repository root.
    pub fn spawn_program(name: &str, dir: &Path, program: &Path, args: &[&str]) -> Self {
        let log = dir.join(format!("{name}.stderr.log"));
        let stderr = std::fs::File::create(&log).expect("log file");
        let mut child = Command::new(program)
            .args(args)
            .current_dir(repo())
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        let out = child.stdout.take().expect("stdout");
        let (tx, rx) = channel();
        let seen = Arc::new(Mutex::new(VecDeque::new()));
        let keep = seen.clone();
        let tag = name.to_owned();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines() {
                let Ok(line) = line else { break };
                if std::env::var_os("SHOAL_TEST_ECHO").is_some() {
                    eprintln!("[{tag}] {line}");
                }
                let mut k = keep.lock().unwrap();
                k.push_back(line.clone());
                if k.len() > 200 {
                    k.pop_front();
                }
                drop(k);
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self {
            name: name.to_owned(),
            child,
            lines: rx,
            seen,
            log,
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// What the process said recently (stdout) and its stderr log, for a failure message.
    pub fn tail(&self) -> String {
        let out: Vec<String> = self
            .seen
            .lock()
            .unwrap()
            .iter()
            .rev()
            .take(25)
            .rev()
            .cloned()
            .collect();
        let err = std::fs::read_to_string(&self.log).unwrap_or_default();
        let err: Vec<&str> = err
            .lines()
            .rev()
            .take(25)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        format!(
            "--- {} stdout (last lines) ---\n{}\n--- {} stderr ---\n{}",
            self.name,
            out.join("\n"),
            self.name,
            err.join("\n")
        )
    }

    /// The next stdout line that is a JSON object satisfying `pred`, within `timeout`.
    pub fn wait_json(&self, what: &str, timeout: Duration, pred: impl Fn(&Value) -> bool) -> Value {
        let end = Instant::now() + timeout;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    if let Ok(v) = serde_json::from_str::<Value>(&line)
                        && pred(&v)
                    {
                        return v;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    panic!(
                        "{}: timed out after {timeout:?} waiting for {what}\n{}",
                        self.name,
                        self.tail()
                    )
                }
                Err(RecvTimeoutError::Disconnected) => {
                    panic!(
                        "{}: exited while waiting for {what}\n{}",
                        self.name,
                        self.tail()
                    )
                }
            }
        }
    }

    /// Waits for the process to exit by itself (its stdout closing is the event), skipping
    /// any output not read yet.
    pub fn wait_exit(&mut self, timeout: Duration) -> ExitStatus {
        let end = Instant::now() + timeout;
        loop {
            match self
                .lines
                .recv_timeout(end.saturating_duration_since(Instant::now()))
            {
                Ok(_) => {}
                Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) => {
                    panic!(
                        "{}: did not exit within {timeout:?}\n{}",
                        self.name,
                        self.tail()
                    )
                }
            }
        }
        self.child.wait().expect("wait")
    }

    /// SIGKILL, by id.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// SIGTERM, by id: lets the process finish its files.
    pub fn terminate(&self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// One message seen by the test's observer.
#[derive(Debug, Clone)]
pub struct Seen {
    pub key: String,
    pub at: Instant,
    pub msg: Value,
}

/// Subscribes the router session to `pattern`; every sample arrives decoded as JSON.
pub async fn observe(
    session: &Session,
    pattern: &str,
) -> (zenoh::pubsub::Subscriber<()>, Receiver<Seen>) {
    let (tx, rx): (Sender<Seen>, Receiver<Seen>) = channel();
    let tx = Mutex::new(tx);
    let sub = session
        .declare_subscriber(pattern.to_owned())
        .callback(move |s| {
            let key = s.key_expr().as_str().to_owned();
            let msg = serde_json::from_slice(&s.payload().to_bytes()).unwrap_or(Value::Null);
            let _ = tx.lock().unwrap().send(Seen {
                key,
                at: Instant::now(),
                msg,
            });
        })
        .await
        .expect("observer subscriber");
    (sub, rx)
}

/// Waits for the first observed message satisfying `pred`, keeping every message in `log`.
pub fn wait_seen(
    rx: &Receiver<Seen>,
    log: &mut Vec<Seen>,
    what: &str,
    timeout: Duration,
    pred: impl Fn(&Seen) -> bool,
) -> Seen {
    let end = Instant::now() + timeout;
    loop {
        match rx.recv_timeout(end.saturating_duration_since(Instant::now())) {
            Ok(s) => {
                log.push(s.clone());
                if pred(&s) {
                    return s;
                }
            }
            Err(_) => {
                let tail: Vec<String> = log
                    .iter()
                    .rev()
                    .take(10)
                    .map(|s| format!("{} {}", s.key, s.msg))
                    .collect();
                panic!(
                    "observer: timed out after {timeout:?} waiting for {what}; last seen:\n{}",
                    tail.join("\n")
                )
            }
        }
    }
}

/// Everything observed so far, without waiting.
pub fn drain(rx: &Receiver<Seen>, log: &mut Vec<Seen>) {
    while let Ok(s) = rx.try_recv() {
        log.push(s);
    }
}

/// The vehicle of a `shoal/<fleet>/<vehicle>/<topic>` key.
pub fn vehicle_of(key: &str) -> &str {
    key.split('/').nth(2).unwrap_or("")
}

/// A TCP forwarder on 127.0.0.1: everything to `target` until [`Forwarder::cut`], which
/// closes every connection and refuses new ones (a link that goes down and stays down).
pub struct Forwarder {
    pub port: u16,
    cut: Arc<AtomicBool>,
    streams: Arc<Mutex<Vec<TcpStream>>>,
}

impl Forwarder {
    pub fn start(target: u16) -> Self {
        let listener = TcpListener::bind(("127.0.0.1", 0)).expect("forwarder listen");
        let port = listener.local_addr().expect("addr").port();
        let cut = Arc::new(AtomicBool::new(false));
        let streams: Arc<Mutex<Vec<TcpStream>>> = Arc::default();
        let (c, s) = (cut.clone(), streams.clone());
        std::thread::spawn(move || {
            for conn in listener.incoming() {
                let Ok(inbound) = conn else { continue };
                if c.load(Ordering::SeqCst) {
                    let _ = inbound.shutdown(Shutdown::Both);
                    continue;
                }
                let Ok(outbound) = TcpStream::connect(("127.0.0.1", target)) else {
                    continue;
                };
                let _ = inbound.set_nodelay(true);
                let _ = outbound.set_nodelay(true);
                {
                    let mut all = s.lock().unwrap();
                    all.push(inbound.try_clone().expect("clone"));
                    all.push(outbound.try_clone().expect("clone"));
                }
                pipe(
                    inbound.try_clone().expect("clone"),
                    outbound.try_clone().expect("clone"),
                );
                pipe(outbound, inbound);
            }
        });
        Self { port, cut, streams }
    }

    /// Closes every connection now; new ones are refused from now on.
    pub fn cut(&self) {
        self.cut.store(true, Ordering::SeqCst);
        for s in self.streams.lock().unwrap().drain(..) {
            let _ = s.shutdown(Shutdown::Both);
        }
    }
}

fn pipe(mut from: TcpStream, mut to: TcpStream) {
    std::thread::spawn(move || {
        let mut buf = [0u8; 16 * 1024];
        loop {
            match from.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => {
                    if to.write_all(&buf[..n]).is_err() {
                        break;
                    }
                }
            }
        }
        let _ = to.shutdown(Shutdown::Both);
    });
}

impl Router {
    /// A router on `port` again (after [`Router::close`]): the same address the clients
    /// were given, so they can reconnect by themselves. Retries while the port is still
    /// held by the closed session, at most `timeout` in all.
    pub async fn open_on(port: u16, timeout: Duration) -> Self {
        let end = Instant::now() + timeout;
        loop {
            let config = session::loopback_router(port).expect("router config");
            match session::open(config, session::OPEN_TIMEOUT).await {
                Ok(session) => return Self { session, port },
                Err(e) if Instant::now() >= end => {
                    panic!("no router on port {port} again within {timeout:?}: {e}")
                }
                Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
            }
        }
    }
}

/// As [`client_config`], for a client that must outlive its router: once connected, a Zenoh
/// 1.10 client retries a lost router for ever (`connect/retry`, here every 100 ms growing to
/// 500 ms instead of zenoh's 1 s to 4 s); `connect/timeout_ms` and `exit_on_failure` only
/// bound the first connection.
pub fn reconnecting_client_config(dir: &Path, name: &str, port: u16) -> PathBuf {
    let path = dir.join(format!("{name}.json5"));
    let text = format!(
        r#"{{
  mode: "client",
  connect: {{
    endpoints: ["tcp/127.0.0.1:{port}"],
    timeout_ms: 10000,
    exit_on_failure: true,
    retry: {{ period_init_ms: 100, period_max_ms: 500, period_increase_factor: 2 }},
  }},
  listen: {{ endpoints: [] }},
  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
  adminspace: {{ enabled: false }},
}}
"#
    );
    std::fs::write(&path, text).expect("zenoh config");
    path
}

impl Proc {
    /// Sends `signal` (`STOP`, `CONT`, …) to the process, by id.
    pub fn signal(&self, signal: &str) {
        let status = Command::new("kill")
            .args([&format!("-{signal}"), &self.child.id().to_string()])
            .status()
            .unwrap_or_else(|e| panic!("kill -{signal} {}: {e}", self.name));
        assert!(status.success(), "kill -{signal} {}: {status}", self.name);
    }

    /// As [`Proc::wait_json`], keeping every JSON line read on the way in `log` (the lines
    /// a plain wait would skip).
    pub fn wait_json_logged(
        &self,
        log: &mut Vec<Value>,
        what: &str,
        timeout: Duration,
        pred: impl Fn(&Value) -> bool,
    ) -> Value {
        let seen = std::cell::RefCell::new(Vec::new());
        let v = self.wait_json(what, timeout, |v| {
            seen.borrow_mut().push(v.clone());
            pred(v)
        });
        log.extend(seen.into_inner());
        v
    }

    /// Everything the process wrote to stderr so far.
    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Forwarder {
    /// After [`Forwarder::cut`]: accepts and forwards new connections again (the link is
    /// back; connections cut stay closed).
    pub fn restore(&self) {
        self.cut.store(false, Ordering::SeqCst);
    }
}

/// The four-LIRMIA fleet of `tests/fleet.rs` (`scenarios/missions/four-lirmia.toml`).
pub mod rehearsal;

pub mod lab {
    use super::*;
    use std::collections::BTreeMap;

    pub const VEHICLES: [&str; 4] = ["auv1", "auv2", "auv3", "auv4"];
    pub const MISSION: &str = "scenarios/missions/four-lirmia.toml";
    pub const TANK: &str = "scenarios/missions/fleet/four-lirmia-tank.toml";
    pub const AGENT: &str = "scenarios/missions/fleet/four-lirmia-agent.toml";
    /// The tank's lockstep deadline, ms.
    pub const DEADLINE_MS: &str = "250";
    pub const STARTUP: Duration = Duration::from_secs(60);

    /// Shore, tank and agents as processes around a router the test owns (and may replace).
    pub struct Lab {
        pub dir: PathBuf,
        pub shore: Proc,
        pub tank: Proc,
        pub agents: BTreeMap<&'static str, Proc>,
        /// Each node's Zenoh config (`shore`, `tank`, the vehicles).
        pub configs: BTreeMap<String, PathBuf>,
        pub record: PathBuf,
    }

    /// `shoal agent` for vehicle `v` (its `n`-th process) with Zenoh config `config`.
    pub fn agent(dir: &Path, config: &Path, v: &str, n: u32) -> Proc {
        Proc::spawn(
            &format!("{v}-{n}"),
            dir,
            &[
                "agent",
                "--vehicle",
                v,
                "--config",
                AGENT,
                "--zenoh-config",
                config.to_str().unwrap(),
            ],
        )
    }

    /// Starts the shore, the tank (lockstep, [`DEADLINE_MS`]) and the four agents, each a
    /// reconnecting client ([`reconnecting_client_config`]) of `port_of(node)` (`shore`,
    /// `tank` or a vehicle id): the router's port, or a forwarder's in front of it. Returns
    /// once the shore's and every agent's liveliness token are seen by the router.
    pub async fn start(name: &str, router: &Router, port_of: impl Fn(&str) -> u16) -> Lab {
        let dir = scratch(name);
        let mut configs = BTreeMap::new();
        for node in ["shore", "tank"].into_iter().chain(VEHICLES) {
            let c = reconnecting_client_config(&dir, node, port_of(node));
            configs.insert(node.to_owned(), c);
        }
        let record = dir.join("shore.mcap");
        let shore = Proc::spawn(
            "shore",
            &dir,
            &[
                "shore",
                "--mission",
                MISSION,
                "--zenoh-config",
                configs["shore"].to_str().unwrap(),
                "--record",
                record.to_str().unwrap(),
                "--json",
            ],
        );
        router.wait_shore(&shore, STARTUP).await;
        let tank = Proc::spawn(
            "tank",
            &dir,
            &[
                "tank",
                "--scenario",
                TANK,
                "--zenoh-config",
                configs["tank"].to_str().unwrap(),
                "--fleet",
                "lab",
                "--no-assign-paths",
                "--deadline-ms",
                DEADLINE_MS,
                "--startup-timeout-s",
                "60",
                "--json",
            ],
        );
        let agents: BTreeMap<&str, Proc> = VEHICLES
            .iter()
            .map(|v| (*v, agent(&dir, &configs[*v], v, 1)))
            .collect();
        let tokens: Vec<String> = VEHICLES
            .iter()
            .map(|v| format!("shoal/lab/{v}/alive"))
            .collect();
        if let Err(e) =
            shoal_link::wait_alive(&router.session, "shoal/lab/*/alive", &tokens, STARTUP).await
        {
            let tails: Vec<String> = agents.values().map(Proc::tail).collect();
            panic!("{e}\n{}\n{}", tank.tail(), tails.join("\n"));
        }
        Lab {
            dir,
            shore,
            tank,
            agents,
            configs,
            record,
        }
    }

    /// Waits for the shore's `event` report about each of `vehicles` (any order), keeping
    /// every report read in `log`; returns the reports waited for.
    pub fn wait_reports(
        shore: &Proc,
        log: &mut Vec<Value>,
        event: &str,
        vehicles: &[&str],
        timeout: Duration,
    ) -> Vec<Value> {
        let mut missing: std::collections::BTreeSet<&str> = vehicles.iter().copied().collect();
        let mut found = Vec::new();
        while !missing.is_empty() {
            let what = format!("the shore's `{event}` report of {missing:?}");
            let v = shore.wait_json_logged(log, &what, timeout, |v| {
                v["event"] == event && missing.contains(v["vehicle"].as_str().unwrap_or(""))
            });
            missing.remove(v["vehicle"].as_str().unwrap_or(""));
            found.push(v);
        }
        found
    }

    /// The state messages of a recording, per vehicle: (seq, t_s, mode).
    pub fn recorded_states(record: &Path) -> BTreeMap<String, Vec<(u64, f64, String)>> {
        let messages = shoal_shore::record::read_file(record)
            .unwrap_or_else(|e| panic!("{}: {e}", record.display()));
        states_of(&messages)
    }

    /// The state messages among recorded ones, per vehicle: (seq, t_s, mode).
    pub fn states_of(
        messages: &[shoal_shore::record::Recorded],
    ) -> BTreeMap<String, Vec<(u64, f64, String)>> {
        let mut out: BTreeMap<String, Vec<(u64, f64, String)>> = BTreeMap::new();
        for m in messages.iter().filter(|m| m.topic.ends_with("/state")) {
            let v: Value = serde_json::from_slice(&m.payload).expect("recorded JSON");
            out.entry(vehicle_of(&m.topic).to_owned())
                .or_default()
                .push((
                    v["seq"].as_u64().expect("seq"),
                    v["t_s"].as_f64().expect("t_s"),
                    v["body"]["mode"].as_str().unwrap_or_default().to_owned(),
                ));
        }
        out
    }
}

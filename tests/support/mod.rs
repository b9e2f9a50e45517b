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

/// The Python packages of the interop tests, pinned.
pub const PYTHON_PACKAGES: &[(&str, &str)] =
    &[("eclipse-zenoh", "1.10.2"), ("pymavlink", "2.4.50")];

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

//! Sessions on explicit endpoints, and bounded open and close.
//!
//! Zenoh facts this module relies on (checked with zenoh 1.10.2, see `docs/ARCHITECTURE.md`):
//! a session without explicit listen endpoints listens on every interface, so every config
//! built here sets them (or, for a client, none); multicast scouting is off so that nothing
//! leaves the loopback interface; `close()` can block up to 10 s, so [`close`] bounds it.
//!
//! The in-process fleet of `shoal run --transport zenoh` is a star on 127.0.0.1: one session in
//! router mode (the tank's) listening on a free port, every other node (agents, shore) a client
//! connected to it. Clients route everything through the router, so the shore reaches every
//! agent without a mesh, as it does through `zenohd` in a deployment (`deploy/`).

use std::path::Path;
use std::time::Duration;

use zenoh::{Config, Session};

use crate::error::LinkError;

/// How long [`open`] waits for a session by default.
pub const OPEN_TIMEOUT: Duration = Duration::from_secs(10);
/// How long [`close`] waits by default (Zenoh's own bound is 10 s).
pub const CLOSE_TIMEOUT: Duration = Duration::from_secs(3);

/// Zenoh's runtimes on one thread: the `ZENOH_RUNTIME` that `shoal run --transport zenoh`
/// (unless one is set) and the round-trip bench use. Every session of an in-process fleet lives
/// in one process, and one thread hands a message from session to session without waking
/// another: with Zenoh's default pools (two receiving threads, one sending, one accepting) a
/// 16-vehicle lockstep tick cost about 42 context switches, on one thread about 5
/// (docs/performance.md). Zenoh reads the variable once, when it first starts a runtime, so it
/// must be in the environment before the process opens any session.
pub const ONE_THREAD_ZENOH_RUNTIME: &str = "(rx: (handover: app), tx: (handover: app), acc: (handover: app), net: (handover: app), app: (worker_threads: 1))";

/// Puts [`ONE_THREAD_ZENOH_RUNTIME`] into `ZENOH_RUNTIME`, unless the variable is set already
/// (a user's own choice wins).
///
/// # Safety
///
/// No other thread may exist yet: writing the environment while another thread reads it is
/// undefined behaviour. Call it first thing in `main`.
pub unsafe fn use_one_zenoh_thread() {
    if std::env::var_os("ZENOH_RUNTIME").is_none() {
        // SAFETY: the caller guarantees that this is the only thread.
        unsafe { std::env::set_var("ZENOH_RUNTIME", ONE_THREAD_ZENOH_RUNTIME) };
    }
}

fn insert(config: &mut Config, key: &str, json5: &str) -> Result<(), LinkError> {
    config
        .insert_json5(key, json5)
        .map_err(|e| LinkError::zenoh(format!("setting `{key}` to {json5}"), e))
}

fn base(mode: &str) -> Result<Config, LinkError> {
    let mut c = Config::default();
    insert(&mut c, "mode", &format!("\"{mode}\""))?;
    insert(&mut c, "scouting/multicast/enabled", "false")?;
    insert(&mut c, "scouting/gossip/enabled", "false")?;
    // Nothing of shoal uses Zenoh's timestamps or the admin space over the wire.
    insert(&mut c, "adminspace/enabled", "false")?;
    Ok(c)
}

/// The loopback sessions' sending queues, for lockstep bursts.
///
/// A batch goes out as soon as the link's sending task looks at it: Zenoh's default
/// (`batching/time_limit` 1 ms) holds a batch still being filled for up to 1 ms, and a tick's
/// burst of samples, or of commands on a shared agents' session, waited for it
/// (docs/performance.md). And every priority's queue holds 16 batches of 64 KiB instead of 2:
/// on [`ONE_THREAD_ZENOH_RUNTIME`] the agents of a shared session put a whole tick's commands
/// and states from their callbacks before the link's sending task can run on the same thread;
/// a blocking put into a full queue would wait for a task that cannot run, and a dropping one
/// (state, telemetry) would wait 1 ms and drop. 1 MiB is about 1 500 commands with their
/// control reports (~700 bytes each). Batches are allocated when used.
fn lockstep_queues(c: &mut Config) -> Result<(), LinkError> {
    insert(c, "transport/link/tx/queue/batching/time_limit", "0")?;
    insert(
        c,
        "transport/link/tx/queue/size",
        "{control: 16, real_time: 16, interactive_high: 16, interactive_low: 16, data_high: 16, data: 16, data_low: 16, background: 16}",
    )
}

/// A router listening only on `tcp/127.0.0.1:port`.
pub fn loopback_router(port: u16) -> Result<Config, LinkError> {
    let mut c = base("router")?;
    insert(
        &mut c,
        "listen/endpoints",
        &format!("[\"tcp/127.0.0.1:{port}\"]"),
    )?;
    insert(&mut c, "connect/endpoints", "[]")?;
    lockstep_queues(&mut c)?;
    Ok(c)
}

/// A client of the router at `tcp/127.0.0.1:router_port`; it listens nowhere.
pub fn loopback_client(router_port: u16) -> Result<Config, LinkError> {
    let mut c = base("client")?;
    insert(&mut c, "listen/endpoints", "[]")?;
    insert(
        &mut c,
        "connect/endpoints",
        &format!("[\"tcp/127.0.0.1:{router_port}\"]"),
    )?;
    // Fail fast if the router is not there rather than retrying for ever.
    insert(&mut c, "connect/timeout_ms", "5000")?;
    lockstep_queues(&mut c)?;
    Ok(c)
}

/// The default of `shoal agent` and `shoal tank` without `--zenoh-config`: a client of a
/// router (`zenohd`, see `deploy/zenohd.json5`) on this machine, `tcp/127.0.0.1:7447`.
pub fn default_client() -> Result<Config, LinkError> {
    loopback_client(7447)
}

/// Reads a Zenoh configuration file (JSON5, Zenoh's own format; see `deploy/`).
pub fn load_config(file: &Path) -> Result<Config, LinkError> {
    if !file.is_file() {
        return Err(LinkError::Config {
            file: file.to_owned(),
            problem: "no such file".into(),
        });
    }
    Config::from_file(file).map_err(|e| LinkError::Config {
        file: file.to_owned(),
        problem: e.to_string(),
    })
}

/// Whether a session made from a config authenticates both ends (`docs/deploy.md`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkSecurity {
    /// Every endpoint is `quic/` or `tls/` and the client shows its certificate (mTLS): the
    /// router's access control knows who this node is.
    Mtls,
    /// Something else: plain TCP, TLS without a client certificate, or no endpoint named.
    Unauthenticated { why: String },
}

/// What [`LinkSecurity`] a config gives: its connect (client) or listen (router) endpoints,
/// and `transport/link/tls/enable_mtls`.
pub fn link_security(config: &Config) -> LinkSecurity {
    let mode = config.get_json("mode").unwrap_or_default();
    let which = if mode.contains("router") {
        "listen/endpoints"
    } else {
        "connect/endpoints"
    };
    let endpoints: Vec<String> = config
        .get_json(which)
        .ok()
        .and_then(|j| serde_json::from_str::<serde_json::Value>(&j).ok())
        .map(|v| {
            let list = v.get("endpoints").cloned().unwrap_or(v);
            list.as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|e| e.as_str().map(str::to_owned))
                        .collect()
                })
                .unwrap_or_default()
        })
        .unwrap_or_default();
    if endpoints.is_empty() {
        return LinkSecurity::Unauthenticated {
            why: format!("no {which}"),
        };
    }
    if let Some(plain) = endpoints
        .iter()
        .find(|e| !e.starts_with("tls/") && !e.starts_with("quic/"))
    {
        return LinkSecurity::Unauthenticated {
            why: format!("endpoint `{plain}` is not TLS"),
        };
    }
    if config
        .get_json("transport/link/tls/enable_mtls")
        .ok()
        .as_deref()
        != Some("true")
    {
        return LinkSecurity::Unauthenticated {
            why: "TLS without client certificates (transport/link/tls/enable_mtls is not true)"
                .into(),
        };
    }
    LinkSecurity::Mtls
}

/// A TCP port on 127.0.0.1 that was free a moment ago (the OS chose it). A session that then
/// fails to listen on it (taken in between) is retried by [`open_loopback_router`].
pub fn free_loopback_port() -> Result<u16, LinkError> {
    std::net::TcpListener::bind(("127.0.0.1", 0))
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| LinkError::zenoh("choosing a free port on 127.0.0.1", e))
}

/// Opens a session, waiting at most `timeout`.
pub async fn open(config: Config, timeout: Duration) -> Result<Session, LinkError> {
    match tokio::time::timeout(timeout, zenoh::open(config)).await {
        Ok(Ok(s)) => Ok(s),
        Ok(Err(e)) => Err(LinkError::zenoh("opening a session", e)),
        Err(_) => Err(LinkError::timeout("opening a zenoh session", timeout)),
    }
}

/// Opens a router on a free loopback port (retrying a few ports if one is taken in between);
/// returns the session and its port.
pub async fn open_loopback_router() -> Result<(Session, u16), LinkError> {
    let mut last = None;
    for _ in 0..5 {
        let port = free_loopback_port()?;
        match open(loopback_router(port)?, OPEN_TIMEOUT).await {
            Ok(s) => return Ok((s, port)),
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| LinkError::zenoh("opening a router", "no attempt made")))
}

/// Closes a session, waiting at most `timeout` (Zenoh's `close()` may block up to 10 s).
/// Returns whether it closed in time; either way the session is gone.
pub async fn close(session: Session, timeout: Duration) -> bool {
    matches!(
        tokio::time::timeout(timeout, session.close()).await,
        Ok(Ok(()))
    )
}

#[cfg(test)]
mod tests {
    use super::{LinkSecurity, link_security, load_config, loopback_client};
    use std::path::Path;

    #[test]
    fn every_shipped_zenoh_config_loads() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/zenoh");
        let mut n = 0;
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "json5") {
                load_config(&p).unwrap_or_else(|e| panic!("{e}"));
                n += 1;
            }
        }
        assert!(n >= 4, "{n} configs in {}", dir.display());
    }

    #[test]
    fn plain_tcp_is_unauthenticated_and_generated_mtls_is_not() {
        assert!(matches!(
            link_security(&loopback_client(7447).unwrap()),
            LinkSecurity::Unauthenticated { .. }
        ));
        let fleet = shoal_msgs::FleetId::new("lab").unwrap();
        let paths = crate::certs::Paths::in_dir("/etc/shoal/tls");
        let text = crate::certs::client_config("auv1", &fleet, "quic/localhost:7447", &paths);
        let config = zenoh::Config::from_json5(&text).unwrap();
        assert_eq!(link_security(&config), LinkSecurity::Mtls);
        let router = crate::certs::router_config(&fleet, "quic/0.0.0.0:7447", &[], &paths);
        let config = zenoh::Config::from_json5(&router).unwrap();
        assert_eq!(link_security(&config), LinkSecurity::Mtls);
    }
}

//! The HTTP and WebSocket server (axum on the caller's tokio runtime).
//!
//! | route | what | token |
//! |---|---|---|
//! | `GET /`, `/console.js`, `/console.css` | the page (embedded in the binary) | no: it holds no data |
//! | `GET /api/info` | [`crate::wire::Info`] | yes |
//! | `GET /api/view` | the latest frame | yes |
//! | `POST /api/command` | `{"target": "auv1" or "all", "command": "hold"}`: queued for the shore's command path (202), its outcome comes as reports | yes |
//! | `POST /api/replay` | `{"action": "play" / "pause" / "seek", "t_s": …, "speed": …}` (replay only) | yes |
//! | `GET /ws` | WebSocket: the info, the reports so far, then every frame and report | yes |
//!
//! The token goes as `Authorization: Bearer …`, `X-Shoal-Token: …` or `?token=…`; without it
//! the answer is 401 and nothing else. Frames go through a `watch` channel, so a slow browser
//! skips frames instead of queueing them; reports go through a bounded broadcast (a client too
//! far behind is told how many it missed).

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};

use axum::Router;
use axum::body::Bytes;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{ConnectInfo, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::Deserialize;
use shoal_msgs::{CommandKind, VehicleId};
use shoal_shore::Report;
use shoal_shore::shore::Target;
use tokio::net::TcpListener;
use tokio::sync::{broadcast, mpsc, watch};

use crate::token::Token;
use crate::wire::report_json;

/// Reports a newly connected page gets (the newest).
pub const HISTORY: usize = 500;
/// Reports a connected page may fall behind by before it is told it missed some.
const BACKLOG: usize = 1024;

const INDEX_HTML: &str = include_str!("../assets/index.html");
const CONSOLE_JS: &str = include_str!("../assets/console.js");
const CONSOLE_CSS: &str = include_str!("../assets/console.css");

/// A replay's controls from the page.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum ReplayControl {
    Play,
    Pause,
    Seek { t_s: f64 },
    Speed { speed: f64 },
}

/// What every connection shares: the token, what to send, where commands go.
pub struct Hub {
    token: Token,
    info: Arc<str>,
    frames: watch::Sender<Arc<str>>,
    reports: broadcast::Sender<Arc<str>>,
    history: Mutex<VecDeque<Arc<str>>>,
    commands: Option<mpsc::UnboundedSender<(Target, CommandKind)>>,
    replay: Option<mpsc::UnboundedSender<ReplayControl>>,
}

impl Hub {
    /// `info`: the [`crate::wire::Info`] JSON; `commands`: where operator commands go (live);
    /// `replay`: where playback controls go (replay).
    pub fn new(
        token: Token,
        info: String,
        commands: Option<mpsc::UnboundedSender<(Target, CommandKind)>>,
        replay: Option<mpsc::UnboundedSender<ReplayControl>>,
    ) -> Arc<Self> {
        Arc::new(Self {
            token,
            info: info.into(),
            frames: watch::channel(Arc::from("{\"type\":\"waiting\"}")).0,
            reports: broadcast::channel(BACKLOG).0,
            history: Mutex::new(VecDeque::new()),
            commands,
            replay,
        })
    }

    /// Pages connected now (each WebSocket holds one frame subscription).
    pub fn watchers(&self) -> usize {
        self.frames.receiver_count()
    }

    /// A new frame for every page (the pages skip to the newest).
    pub fn publish_frame(&self, json: String) {
        self.frames.send_replace(json.into());
    }

    /// A report for every page, and the history of pages yet to connect.
    pub fn publish_report(&self, report: &Report) {
        let line: Arc<str> = report_json(report).into();
        let mut history = self.history.lock().unwrap_or_else(|p| p.into_inner());
        if history.len() == HISTORY {
            history.pop_front();
        }
        history.push_back(line.clone());
        let _ = self.reports.send(line); // no page connected: nothing to do
    }

    fn authorized(&self, headers: &HeaderMap, uri: &Uri) -> bool {
        let header = |name: &str| headers.get(name).and_then(|v| v.to_str().ok());
        let bearer = header(header::AUTHORIZATION.as_str())
            .and_then(|v| v.strip_prefix("Bearer "))
            .map(str::trim);
        let given = bearer.or(header("x-shoal-token")).or_else(|| {
            uri.query()?
                .split('&')
                .find_map(|kv| kv.strip_prefix("token="))
        });
        given.is_some_and(|t| self.token.matches(t))
    }
}

/// A bound console, ready to serve.
pub struct Console {
    listener: TcpListener,
    hub: Arc<Hub>,
}

impl Console {
    /// Listens on `addr` (port 0: any free port). Whether the address is allowed is the
    /// caller's check ([`crate::token::check_listen`]).
    pub async fn bind(addr: SocketAddr, hub: Arc<Hub>) -> std::io::Result<Self> {
        Ok(Self {
            listener: TcpListener::bind(addr).await?,
            hub,
        })
    }

    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    /// Serves until `shutdown` completes (open WebSockets are then dropped).
    pub async fn serve(
        self,
        shutdown: impl std::future::Future<Output = ()> + Send + 'static,
    ) -> std::io::Result<()> {
        let app = router(self.hub);
        axum::serve(
            self.listener,
            app.into_make_service_with_connect_info::<SocketAddr>(),
        )
        .with_graceful_shutdown(shutdown)
        .await
    }
}

fn router(hub: Arc<Hub>) -> Router {
    Router::new()
        .route(
            "/",
            get(|| async { page(INDEX_HTML, "text/html; charset=utf-8") }),
        )
        .route(
            "/console.js",
            get(|| async { page(CONSOLE_JS, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/console.css",
            get(|| async { page(CONSOLE_CSS, "text/css; charset=utf-8") }),
        )
        .route("/api/info", get(info))
        .route("/api/view", get(view))
        .route("/api/command", post(command))
        .route("/api/replay", post(replay))
        .route("/ws", get(ws))
        .with_state(hub)
}

/// An embedded asset, with a policy that lets it load nothing from anywhere else.
fn page(body: &'static str, content_type: &'static str) -> Response {
    let mut r = body.into_response();
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'self'; connect-src 'self'; img-src 'self' data:; frame-ancestors 'none'",
        ),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    r
}

fn json(status: StatusCode, body: impl Into<String>) -> Response {
    (
        status,
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body.into(),
    )
        .into_response()
}

fn error(status: StatusCode, message: &str) -> Response {
    json(status, serde_json::json!({ "error": message }).to_string())
}

fn refused() -> Response {
    error(
        StatusCode::UNAUTHORIZED,
        "no valid console token: give it as ?token=, X-Shoal-Token or Authorization: Bearer \
         (the shore printed the console's URL with its token when it started)",
    )
}

async fn info(State(hub): State<Arc<Hub>>, headers: HeaderMap, uri: Uri) -> Response {
    if !hub.authorized(&headers, &uri) {
        return refused();
    }
    json(StatusCode::OK, hub.info.to_string())
}

async fn view(State(hub): State<Arc<Hub>>, headers: HeaderMap, uri: Uri) -> Response {
    if !hub.authorized(&headers, &uri) {
        return refused();
    }
    let frame = hub.frames.borrow().clone();
    json(StatusCode::OK, frame.to_string())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CommandRequest {
    /// A vehicle id, or `all`.
    target: String,
    command: CommandKind,
}

/// Parses a command request's body (the page's, or a script's).
fn parse_command(body: &[u8]) -> Result<(Target, CommandKind), String> {
    let req: CommandRequest = serde_json::from_slice(body).map_err(|e| {
        format!(
            "{e}: the body is {{\"target\": VEHICLE or \"all\", \"command\": \"hold\", \"resume\", \"surface\" or \"abort\"}}"
        )
    })?;
    let target = if req.target == "all" {
        Target::Fleet
    } else {
        Target::Vehicle(VehicleId::new(req.target.as_str()).map_err(|e| format!("target: {e}"))?)
    };
    Ok((target, req.command))
}

async fn command(
    State(hub): State<Arc<Hub>>,
    ConnectInfo(from): ConnectInfo<SocketAddr>,
    headers: HeaderMap,
    uri: Uri,
    body: Bytes,
) -> Response {
    if !hub.authorized(&headers, &uri) {
        return refused();
    }
    let Some(commands) = &hub.commands else {
        return error(
            StatusCode::CONFLICT,
            "this console plays a recording: there is no fleet to command",
        );
    };
    let (target, kind) = match parse_command(&body) {
        Ok(c) => c,
        Err(e) => return error(StatusCode::BAD_REQUEST, &e),
    };
    let name = shoal_shore::shore::command_name(kind);
    tracing::info!("console: {name} {target} from {from}");
    let target_json = match &target {
        Target::Fleet => "all".to_owned(),
        Target::Vehicle(v) => v.to_string(),
    };
    if commands.send((target, kind)).is_err() {
        return error(
            StatusCode::SERVICE_UNAVAILABLE,
            "the shore has stopped taking commands (its mission ended)",
        );
    }
    json(
        StatusCode::ACCEPTED,
        serde_json::json!({ "queued": true, "target": target_json, "command": name }).to_string(),
    )
}

async fn replay(
    State(hub): State<Arc<Hub>>,
    headers: HeaderMap,
    uri: Uri,
    body: Bytes,
) -> Response {
    if !hub.authorized(&headers, &uri) {
        return refused();
    }
    let Some(replay) = &hub.replay else {
        return error(StatusCode::CONFLICT, "this console is live, not a replay");
    };
    let control: ReplayControl = match serde_json::from_slice(&body) {
        Ok(c) => c,
        Err(e) => {
            return error(
                StatusCode::BAD_REQUEST,
                &format!(
                    "{e}: the body is {{\"action\": \"play\"}}, {{\"action\": \"pause\"}}, {{\"action\": \"seek\", \"t_s\": T}} or {{\"action\": \"speed\", \"speed\": X}}"
                ),
            );
        }
    };
    match control {
        ReplayControl::Seek { t_s } if !t_s.is_finite() => {
            return error(StatusCode::BAD_REQUEST, "t_s must be a finite number");
        }
        ReplayControl::Speed { speed } if !(speed > 0.0 && speed.is_finite()) => {
            return error(StatusCode::BAD_REQUEST, "speed must be a number > 0");
        }
        _ => {}
    }
    if replay.send(control).is_err() {
        return error(StatusCode::SERVICE_UNAVAILABLE, "the replay has stopped");
    }
    json(StatusCode::ACCEPTED, "{\"queued\":true}")
}

async fn ws(
    State(hub): State<Arc<Hub>>,
    headers: HeaderMap,
    uri: Uri,
    upgrade: WebSocketUpgrade,
) -> Response {
    if !hub.authorized(&headers, &uri) {
        return refused();
    }
    upgrade.on_upgrade(move |socket| client(socket, hub))
}

async fn send(socket: &mut WebSocket, text: &str) -> bool {
    socket.send(Message::Text(text.into())).await.is_ok()
}

/// One page: the info, the reports so far, then frames and reports as they come.
async fn client(mut socket: WebSocket, hub: Arc<Hub>) {
    let (history, mut reports) = {
        // Under the history's lock: no report is both in the history and received, or lost
        // between them.
        let h = hub.history.lock().unwrap_or_else(|p| p.into_inner());
        let lines: Vec<&str> = h.iter().map(|s| &**s).collect();
        (
            format!("{{\"type\":\"batch\",\"messages\":[{}]}}", lines.join(",")),
            hub.reports.subscribe(),
        )
    };
    let mut frames = hub.frames.subscribe();
    frames.mark_changed();
    if !(send(&mut socket, &hub.info).await && send(&mut socket, &history).await) {
        return;
    }
    loop {
        tokio::select! {
            changed = frames.changed() => {
                if changed.is_err() {
                    break;
                }
                let frame = frames.borrow_and_update().clone();
                if !send(&mut socket, &frame).await {
                    break;
                }
            }
            report = reports.recv() => {
                let ok = match report {
                    Ok(line) => send(&mut socket, &line).await,
                    Err(broadcast::error::RecvError::Lagged(n)) => {
                        send(&mut socket, &format!("{{\"type\":\"lagged\",\"missed\":{n}}}")).await
                    }
                    Err(broadcast::error::RecvError::Closed) => false,
                };
                if !ok {
                    break;
                }
            }
            incoming = socket.recv() => match incoming {
                None | Some(Err(_)) | Some(Ok(Message::Close(_))) => break,
                Some(Ok(_)) => {} // the page sends nothing but pings
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_bodies_parse_or_say_why_not() {
        let (t, c) = parse_command(br#"{"target":"auv2","command":"hold"}"#).unwrap();
        assert_eq!(t, Target::Vehicle(VehicleId::new("auv2").unwrap()));
        assert_eq!(c, CommandKind::Hold);
        let (t, c) = parse_command(br#"{"target":"all","command":"abort"}"#).unwrap();
        assert_eq!((t, c), (Target::Fleet, CommandKind::Abort));
        let e = parse_command(br#"{"target":"auv2","command":"dive"}"#).unwrap_err();
        assert!(e.contains("dive") && e.contains("\"resume\""), "{e}");
        let e = parse_command(br#"{"target":"a/b","command":"hold"}"#).unwrap_err();
        assert!(e.starts_with("target:"), "{e}");
        let e = parse_command(br#"{"target":"auv2","command":"hold","x":1}"#).unwrap_err();
        assert!(e.contains("unknown field"), "{e}");
    }

    #[test]
    fn the_token_is_taken_from_a_header_or_the_query() {
        let token = Token::parse("0123456789abcdef0123456789abcdef").unwrap();
        let hub = Hub::new(token, "{}".into(), None, None);
        let none = HeaderMap::new();
        let uri = |s: &str| s.parse::<Uri>().unwrap();
        assert!(!hub.authorized(&none, &uri("/api/info")));
        assert!(hub.authorized(
            &none,
            &uri("/ws?x=1&token=0123456789abcdef0123456789abcdef")
        ));
        assert!(!hub.authorized(&none, &uri("/ws?token=0123456789abcdef0123456789abcde0")));
        let mut h = HeaderMap::new();
        h.insert(
            header::AUTHORIZATION,
            HeaderValue::from_static("Bearer 0123456789abcdef0123456789abcdef"),
        );
        assert!(hub.authorized(&h, &uri("/api/info")));
        let mut h = HeaderMap::new();
        h.insert(
            "x-shoal-token",
            HeaderValue::from_static("0123456789abcdef0123456789abcdef"),
        );
        assert!(hub.authorized(&h, &uri("/api/info")));
        let mut h = HeaderMap::new();
        h.insert("x-shoal-token", HeaderValue::from_static("wrong"));
        assert!(!hub.authorized(&h, &uri("/api/info")));
    }
}

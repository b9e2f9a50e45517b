//! # shoal-console
//!
//! The shore's live console, in a browser: what pMarineViewer, Neptus or QGroundControl show
//! an operator — each vehicle on a plan view with its heading, trail and planned path, a depth
//! view, a row per vehicle (mode, failsafe, depth, heading, tracking error, % of path, age of
//! its last message, thrust saturation), the alerts, the mission's progress — and the
//! operator's hold, resume, surface and abort, per vehicle and for the fleet (abort asks first).
//!
//! - [`server`]: HTTP and WebSocket on the shore's tokio runtime; every request but the page's
//!   own files needs the [`token`]. The page (`assets/`: hand-written HTML, CSS and JavaScript,
//!   canvas drawing, no framework, nothing fetched from elsewhere) is compiled into the binary.
//! - [`wire`]: the JSON the page gets: [`wire::Info`] once, then frames of the shore's
//!   [`shoal_shore::node::FleetView`] with a few per-vehicle extras, and the reports.
//! - [`replay`]: a recording (the shore's MCAP file) played back into the same frames and
//!   reports, with the tracking-error series of the whole mission.
//! - [`follow`] (live: the shore's fleet view → frames) and [`play`] (a recording → frames at
//!   a chosen speed, with play, pause and seek from the page).
//!
//! Commands from the page go into the shore's own command path (`shoal_shore::node::Controls`):
//! the same queries, retries, reports and recording as the shore's stdin commands.
//!
//! **Why axum.** The shore already runs tokio; axum is tokio's own HTTP framework (hyper
//! underneath), with WebSocket upgrades built in, and with its default features off (only
//! `tokio`, `http1`, `ws`, `json`) it adds hyper, tower and tungstenite and little else. A
//! hand-written HTTP/WebSocket server would be less code to build but more to get right
//! (upgrade handshake, framing, keep-alive); a larger framework would bring what the console
//! does not use.

pub mod replay;
pub mod server;
pub mod token;
pub mod wire;

use std::sync::Arc;
use std::time::Duration;

use shoal_shore::node::FleetView;
use tokio::sync::{mpsc, watch};

pub use server::{Console, Hub, ReplayControl};
pub use token::{Token, TokenError, check_listen};
pub use wire::{Fleet, Mode};

/// Turns each new fleet view of the shore into a frame for the pages, until the view's sender
/// is dropped (the shore stopped).
pub async fn follow(mut view: watch::Receiver<FleetView>, fleet: Arc<Fleet>, hub: Arc<Hub>) {
    while view.changed().await.is_ok() {
        let frame = {
            let v = view.borrow_and_update();
            wire::frame_json(&v, &fleet, None)
        };
        hub.publish_frame(frame);
    }
}

/// Plays `recording` to the pages: from its first message at `speed` × real time, a frame
/// every `period`, controlled from the page ([`ReplayControl`]); at the end it pauses there.
/// Runs until `controls` closes (the hub is gone).
pub async fn play(
    recording: Arc<replay::Recording>,
    fleet: Arc<Fleet>,
    hub: Arc<Hub>,
    mut controls: mpsc::UnboundedReceiver<ReplayControl>,
    speed: f64,
    period: Duration,
) {
    let (t0, t1) = recording.span_s();
    let mut playback = replay::Playback {
        t_s: t0,
        t0_s: t0,
        t1_s: t1,
        speed,
        playing: true,
    };
    let mut player = recording.player();
    let mut ticker = tokio::time::interval(period);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut last = tokio::time::Instant::now();
    // The clock starts with the first page: a short recording at a high speed would otherwise
    // have played to its end before anyone watched (the browser test raced it on a loaded
    // machine).
    let mut watched = false;
    loop {
        tokio::select! {
            _ = ticker.tick() => {}
            c = controls.recv() => match c {
                None => return,
                Some(ReplayControl::Play) => {
                    if playback.t_s >= t1 {
                        playback.t_s = t0; // from the start again
                    }
                    playback.playing = true;
                }
                Some(ReplayControl::Pause) => playback.playing = false,
                Some(ReplayControl::Seek { t_s }) => playback.t_s = t_s.clamp(t0, t1),
                Some(ReplayControl::Speed { speed }) => playback.speed = speed,
            },
        }
        let now = tokio::time::Instant::now();
        watched |= hub.watchers() > 0;
        if playback.playing && watched {
            playback.t_s += (now - last).as_secs_f64() * playback.speed;
            if playback.t_s >= t1 {
                playback.t_s = t1;
                playback.playing = false;
            }
        }
        last = now;
        let view = recording.view_at(&mut player, playback.t_s);
        hub.publish_frame(wire::frame_json(&view, &fleet, Some(&playback)));
    }
}

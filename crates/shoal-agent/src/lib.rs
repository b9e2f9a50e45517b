//! # shoal-agent
//!
//! The vehicle agent's functional core, sans-I/O in the manner of quinn-proto: plain values
//! driven by `handle(event, now)` that return actions, so every rule can be unit-tested
//! without Zenoh, a clock or a thread.
//!
//! - [`failsafe`]: the failsafe state machine (shore link, sensors, control deadlines, depth,
//!   geofence, non-finite output, operator commands).
//! - [`mission`]: path-assignment validation (ack / nack with a reason) and progress.
//! - [`path`]: evaluation of wire references and their bounds.
//!
//! The Zenoh shell (a later step) owns the sessions and timers: it decodes payloads through
//! [`shoal_msgs::Inbox`], turns them into [`failsafe::Event`]s and [`mission::Mission`]
//! calls, and publishes what comes back.

pub mod error;
pub mod failsafe;
pub mod mission;
pub mod path;

pub use error::Error;
pub use failsafe::{
    Action, Directive, Event, Failsafe, FailsafeConfig, Geofence, Observation, Response, State,
};
pub use mission::{Mission, MissionConfig, Rejection, ack, nack_for};

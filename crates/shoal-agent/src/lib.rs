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
//! - [`control`]: the control stack (sensor hold, autopilot, thrust allocation) toward targets.
//! - [`agent`]: [`Agent`], the whole agent's logic: the stack, the failsafe machine and the
//!   mission wired together, still without I/O.
//!
//! The imperative shell:
//!
//! - [`hal`]: [`hal::Hardware`], sensors in and thrusters out (the Zenoh tank link is one).
//! - [`node`]: [`node::Node`], the Zenoh shell: it owns the session and the timers, decodes
//!   payloads through [`shoal_msgs::Inbox`], feeds the [`Agent`] and publishes what comes back,
//!   clocked by the sensor stream (lockstep) or by its own timer (real time).

pub mod agent;
pub mod control;
pub mod error;
pub mod failsafe;
pub mod file;
pub mod hal;
pub mod mission;
pub mod path;
pub mod setup;

pub use agent::{Agent, Step};
pub use control::{ControlStack, OpenLoopProgram, Output};
pub use hal::{HalError, Hardware, Timing};

pub use error::Error;
pub use failsafe::{
    Action, Directive, Event, Failsafe, FailsafeConfig, Geofence, Observation, Response, State,
};
pub use mission::{Assignment, MissionConfig, Rejection, ack, nack_for};

//! # shoal-agent
//!
//! The vehicle agent's core, sans-I/O in the manner of quinn-proto: plain values driven by
//! `handle(event, now)` that return actions, so every rule can be unit-tested without Zenoh, a
//! clock or a thread. It is the one control path of shoal: `shoal run --transport direct`,
//! the Zenoh tank link and a real vehicle all drive [`Agent`]. No async runtime and no Zenoh
//! are in its dependencies (`cargo tree -p shoal-agent`).
//!
//! - [`failsafe`]: the failsafe state machine (shore link, sensors, control deadlines, depth,
//!   geofence, non-finite output, operator commands).
//! - [`mission`]: path-assignment validation (ack / nack with a reason) and the accepted
//!   [`Assignment`]'s targets and progress.
//! - [`path`]: paths between the domain and the wire, and their bounds.
//! - [`control`]: the control stack (sensor hold, autopilot or open-loop programme, thrust
//!   allocation) toward targets.
//! - [`agent`]: [`Agent`], the whole agent's logic: the stack, the failsafe machine and the
//!   assignment wired together.
//! - [`setup`]: [`setup::AgentSetup`], what an agent is built from, and the file vocabulary of
//!   controllers and gains shared with scenario files.
//! - [`file`]: [`file::AgentFile`], the deployable agent file (`deploy/agents/`).
//! - [`hal`]: [`Hardware`], sensors in and thrusters out, which every backend implements.
//!
//! The shell that runs it over Zenoh is `shoal_link::AgentNode`.

pub mod actuator;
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

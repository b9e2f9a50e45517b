//! # shoal-link
//!
//! shoal over Zenoh: the imperative shell's plumbing, shared by the agent, the tank and the
//! shore. It knows the wire protocol of [`shoal_msgs`] and Zenoh, and nothing of control or
//! physics.
//!
//! - [`session`]: configs with explicit endpoints (loopback router and clients for in-process
//!   fleets, files for deployments), bounded `open` and `close`.
//! - [`typed`]: [`Outbox`], a publisher that numbers and encodes one message kind; bounded
//!   waits for matching subscribers and liveliness tokens.
//! - [`lockstep`]: the tank link, both ends: [`TankServer`] (the lockstep time master over a
//!   [`World`]) and [`TankLink`] (an agent's sensors in, thrust out).
//!
//! Every wait is bounded and fails with an error that says what it waited for.

pub mod agent_node;
pub mod error;
pub mod lockstep;
pub mod session;
pub mod typed;

pub use agent_node::{AgentNode, NodeConfig, NodeReport, Stop};
pub use error::LinkError;
pub use lockstep::{Pace, Received, TankLink, TankOptions, TankServer, TankStats, World};
pub use typed::{Outbox, Qos, key_and_payload, wait_alive};
pub use zenoh;

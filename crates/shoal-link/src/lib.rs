//! # shoal-link
//!
//! shoal over Zenoh: the imperative shell of the agent and the tank, and the plumbing the shore
//! shares. It knows the wire protocol of [`shoal_msgs`], Zenoh and the agent core's interface
//! ([`shoal_agent::Agent`], [`shoal_agent::Hardware`]), and nothing of control laws or physics.
//!
//! - [`session`]: configs with explicit endpoints (loopback router and clients for in-process
//!   fleets, files for deployments), bounded `open` and `close`.
//! - [`typed`]: [`Outbox`], a publisher that numbers and encodes one message kind; bounded
//!   waits for matching subscribers and liveliness tokens.
//! - [`lockstep`]: the tank link, both ends: [`TankServer`] (the lockstep time master over a
//!   [`World`]) and [`TankLink`] (an agent's sensors in, thrust out: a [`shoal_agent::Hardware`]).
//! - [`agent_node`]: [`AgentNode`], the agent's Zenoh shell: it owns the session and the
//!   timers, decodes payloads through [`shoal_msgs::Inbox`], feeds the [`shoal_agent::Agent`]
//!   and publishes what comes back, clocked by the sensor stream (lockstep) or its own timer.
//!
//! - [`affinity`]: the in-process fleet's lockstep chain (the tank's loop and Zenoh's thread)
//!   on one CPU, the runtime's workers on the others.
//! - [`certs`]: a fleet's CA, node certificates, mTLS client configs and the router's
//!   access-control policy (`shoal certs`).
//!
//! Every wait is bounded and fails with an error that says what it waited for.

pub mod affinity;
pub mod agent_node;
pub mod certs;
pub mod error;
pub mod lockstep;
pub mod session;
pub mod typed;

pub use agent_node::{AgentNode, NodeConfig, NodeReport, Stop};
pub use error::LinkError;
pub use lockstep::{Pace, Received, TankLink, TankOptions, TankServer, TankStats, World};
pub use typed::{Outbox, Qos, declare_keys, fleet_stream_keys, key_and_payload, wait_alive};
pub use zenoh;

//! # shoal-mavlink
//!
//! MAVLink 2 to ArduSub, both ways:
//!
//! - [`ardusub`]: ArduSub's joystick scaling and vectored-6DOF mixer as plain numbers, and the
//!   per-axis wrench a full stick gives (pure, unit-tested).
//! - [`backend`]: [`MavlinkHardware`], the agent's [`shoal_agent::Hardware`] for a vehicle
//!   whose thrusters belong to ArduSub (a BlueROV2): handshake (heartbeat, ArduSub check,
//!   MANUAL mode, arm), telemetry in, MANUAL_CONTROL out, neutral and disarm at stop.
//! - [`vehicle`]: [`SimVehicle`], an ArduSub-like MAVLink endpoint in front of a tank vehicle
//!   (`shoal tank --mavlink`), for CI and bench work without a vehicle.
//!
//! Why the `mavlink` crate: it is the MAVLink project's own Rust binding, generated from the
//! same XML as pymavlink (so CRC extras and message ids agree by construction), with the
//! transports the agent file names (`udpin`, `udpout`, `tcpout`, `serial`) and a Tokio API.
//! Only its `ardupilotmega` dialect is built.

pub mod ardusub;
pub mod backend;
pub mod vehicle;

pub use backend::MavlinkHardware;
pub use vehicle::SimVehicle;

/// The generated messages of the `ardupilotmega` dialect (it includes `common`).
pub use mavlink::dialects::ardupilotmega as dialect;

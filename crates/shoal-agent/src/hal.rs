//! The hardware abstraction: where samples come from and where thrust goes.
//!
//! [`Hardware`] is all the agent's shell needs of a vehicle. Two implementations: the tank
//! link over Zenoh (`shoal_link::TankLink`) and ArduSub over MAVLink
//! (`shoal_mavlink::MavlinkHardware`, a BlueROV2); `docs/hardware.md` says how to add one. The agent's logic does not know which it drives. The
//! trait names no async runtime: a backend brings its own I/O, the shell
//! (`shoal_link::AgentNode`) polls it.

use std::future::Future;

use shoal_msgs::SensorSample;

use crate::agent::Step;

/// A hardware failure, in words a person can act on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("hardware: {0}")]
pub struct HalError(pub String);

/// Sensors in, thrusters out.
pub trait Hardware: Send {
    /// Waits for the next sensor sample. In lockstep each sample is a tick of the tank's clock
    /// (stamped with its tick and time); in real time, whatever the drivers read. `Ok(None)`:
    /// the sensors are gone for good (the link closed). Must be cancel-safe: the shell waits
    /// for it beside timers and queries.
    fn next_sample(
        &mut self,
    ) -> impl Future<Output = Result<Option<SensorSample>, HalError>> + Send;

    /// Drives the thrusters with one control step's command.
    fn actuate(&mut self, step: &Step) -> impl Future<Output = Result<(), HalError>> + Send;

    /// The agent is stopping (shutdown signal or abort): command neutral, then disarm, where
    /// the backend can. The default does nothing, for backends whose other end stops by itself
    /// when commands stop (the tank's command watchdog).
    fn stop(&mut self) -> impl Future<Output = Result<(), HalError>> + Send {
        async { Ok(()) }
    }
}

// What every implementation must guarantee (docs/hardware.md, "Writing a backend"):
// - `next_sample` returns readings as they were measured; a sensor that stopped reading gives
//   `None` fields or no sample at all (the failsafe's sensor timeout sees it), never a
//   repeated old value;
// - no fresh command for a watchdog time → zero thrust, on the backend's side where it can
//   (the tank's `command_timeout_s`; the MAVLink backend's `command_timeout_s` → neutral
//   sticks; ArduSub's FS_PILOT_INPUT when the agent is killed);
// - `stop` leaves the thrusters at neutral (and disarmed where the backend armed them).

/// What clocks the control loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Timing {
    /// One control step per sensor sample, for the sample's tick (the tank is the clock).
    Lockstep,
    /// One control step per period of the agent's own timer; fleet time is Unix time.
    RealTime,
}

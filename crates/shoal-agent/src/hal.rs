//! The hardware abstraction: where samples come from and where thrust goes.
//!
//! [`Hardware`] is all the agent's shell needs of a vehicle. The tank link over Zenoh
//! ([`shoal_link::TankLink`]) is one implementation; a real vehicle's drivers (a pressure
//! sensor and AHRS on a serial line, ESCs on PWM) would be another, and the tests use an
//! in-memory one. The agent's logic does not know which it drives.

use std::future::Future;

use shoal_link::{ControlReport, TankLink};
use shoal_msgs::SensorSample;

use crate::agent::Step;
use crate::control::Output;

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
}

/// The control report of a step's output (the tank link's attachment).
pub fn report(o: &Output) -> ControlReport {
    let a = |v: &nalgebra::Vector6<f64>| std::array::from_fn(|i| v[i]);
    ControlReport {
        wrench_body: a(&o.wrench_body),
        achieved_body: a(&o.achieved_body),
        saturated: o.saturated,
        estimate: a(&o.estimate),
        rate: a(&o.rate),
        fault: o.fault.clone(),
    }
}

impl Hardware for TankLink {
    async fn next_sample(&mut self) -> Result<Option<SensorSample>, HalError> {
        TankLink::next_sample(self)
            .await
            .map_err(|e| HalError(e.to_string()))
    }

    async fn actuate(&mut self, step: &Step) -> Result<(), HalError> {
        self.send(&step.command, Some(&report(&step.output)))
            .await
            .map_err(|e| HalError(e.to_string()))
    }
}

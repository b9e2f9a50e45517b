//! # shoal-tank
//! (docs to come)

pub mod config;
mod convert;
pub mod disturbance;
mod hull;
pub mod sensors;
mod tank;

pub use config::{Coupling, TankConfig};
pub use disturbance::{Disturbance, Dof, Effect};
pub use sensors::{ChannelConfig, SensorConfig, SensorSample};
pub use tank::{Actuator, CollisionEvent, Tank, TankError, TankStats, VehicleIndex, VehicleSpec};

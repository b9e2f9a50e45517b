//! # shoal-dynamics
//!
//! The vehicle side of shoal, as a pure library: Fossen's 6-DOF model of an underwater vehicle
//! (paper eq. 1), its earth-frame form (eq. 2) for the controllers, the vehicle parameter sets
//! (LIRMIA III, BlueROV2 Heavy) as data files, thrusters (allocation, saturation, curves, lag)
//! and an RK4 reference integrator.
//!
//! No I/O beyond reading a parameter file, no threads, no clock: time steps are passed in.
//! Frames: NED earth frame (z down, depth positive), body frame forward–starboard–down.
//! Units: SI throughout, angles in radians.

pub mod integrate;
pub mod kinematics;
pub mod model;
pub mod params;
pub mod thrusters;

pub use integrate::{State, derivative, rk4_step};
pub use kinematics::{GimbalLock, Kinematics, wrap_angle};
pub use model::{BodyTerms, DriftTerms, EarthFrame, Environment, Vehicle, m2c, restoring_forces};
pub use params::{BUILTIN_IDS, ParamsError, VehicleParams};
pub use thrusters::{Actuator, Allocation, ThrustCurve, Thruster, ThrusterSet};

pub use nalgebra;

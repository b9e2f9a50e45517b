//! # shoal-tank
//!
//! A tank world for shoal: several underwater vehicles in a box of water with walls, a floor
//! and a free surface, simulated with the Fossen 6-DOF model of `shoal-dynamics` for the
//! hydrodynamics and rapier3d (`rapier3d-f64`) for contacts. Disturbances (pushes, damping
//! plates, floats, currents, dead thrusters) and sensor models (noise, bias, quantization, rate,
//! dropouts) make it the stand-in for the paper's pool: controllers see [`SensorSample`]s, never
//! the true state.
//!
//! No I/O, no clock, no threads: time is counted in physics substeps ([`Tank::ticks`]) and
//! advanced by [`Tank::step`]; every random number comes from a seeded ChaCha8 stream per
//! vehicle per sensor, and vehicles are stepped in insertion order, so a run is bit-for-bit
//! reproducible (rapier's `enhanced-determinism` feature makes that hold across platforms).
//!
//! ```
//! use nalgebra::Vector6;
//! use shoal_dynamics::Vehicle;
//! use shoal_tank::{Tank, TankConfig, VehicleSpec};
//!
//! let mut tank = Tank::new(TankConfig::new([10.0, 6.0], 3.0))?;
//! let lirmia = Vehicle::builtin("lirmia3")?;
//! let v = tank.add_vehicle(VehicleSpec::new("lirmia", lirmia, Vector6::new(0.0, 0.0, 1.5, 0.0, 0.0, 0.0)))?;
//! for tick in 0..10 {
//!     let sample = tank.sense(v, tick, tank.time_s()); // what the controller sees
//!     let _yaw = sample.and_then(|s| s.yaw_rad);
//!     tank.set_thrust(v, &[2.0, 2.0, 5.0, 4.0])?; // N per thruster
//!     tank.step(0.18)?;                      // the paper's control period, 18 substeps
//! }
//! assert!(tank.drain_collisions().is_empty());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Frames and units
//!
//! NED earth frame (x north, y east, z down, the surface at z = 0, the floor at z = depth),
//! body frame forward–starboard–down with its origin at the body origin CO; SI units, radians.
//! The rapier world frame *is* NED and a rapier body's frame *is* the Fossen body frame (both
//! right-handed), so no axis is swapped; gravity is switched off in rapier (its default is
//! −Y), since weight and buoyancy are the Fossen restoring forces. Dynamics stay in nalgebra;
//! the one module `convert` turns them into rapier's glam types and back.
//!
//! ## Hydrodynamics in rapier: how, and why this way
//!
//! rapier knows a scalar mass and a 3×3 inertia; the Fossen model has a 6×6 mass matrix with
//! added mass M_A, Coriolis terms C_RB(ν)ν + C_A(ν_r)ν_r, damping D(ν_r)ν_r on the velocity
//! relative to the current, and restoring forces g(η). Each rapier body carries the vehicle's
//! *rigid* mass and principal inertia about its centre of gravity r_g (gyroscopic forces off:
//! C_RB is in the model). Two couplings are implemented ([`Coupling`]); both were measured
//! against `shoal_dynamics::rk4_step` over 60 s with thrust and a current
//! (`tests/free_motion.rs`):
//!
//! * **[`Coupling::RapierForces`]** — the approach of the design notes. Every substep the tank
//!   computes ν̇ = M⁻¹(τ + w − Cν − Dν_r − g) and applies the force and torque that give exactly
//!   that acceleration to the rigid body: ν̇ is the derivative of *body-frame* components about
//!   CO, so the world acceleration of the centre of mass is R(ν̇₁ + ν₂×ν₁ + ν̇₂×r_g +
//!   ν₂×(ν₂×r_g)) (the ω×v term included) and the torque is R I_g ν̇₂. rapier then integrates
//!   with its semi-implicit Euler and the force held over the substep: first order. Measured:
//!   5.7 mm on LIRMIA III and 0.14 rad on the (light, weakly self-righting, here tumbling)
//!   BlueROV2 Heavy after 60 s at h = 10 ms, halving with h.
//! * **[`Coupling::Rk4`]** (default) — every substep the tank integrates the Fossen model with
//!   `rk4_step` from the current state to a target (η', ν'), and hands rapier the velocity that
//!   carries the body there: the centre-of-mass displacement over h and the rotation vector of
//!   R'Rᵀ over h. rapier's contact solver sees the hulls moving at that velocity and changes it
//!   where they touch. A body that no contact impulse touched this substep takes the RK4 state
//!   exactly (rapier's own first-order quaternion update is not used for it); a touched body
//!   takes rapier's pose, and its velocity is the RK4 target's world velocity plus the change
//!   rapier's contacts made (Δv, Δω), re-expressed in the new body frame. Measured: free motion
//!   is bit-identical to `rk4_step` for both vehicles, with or without rapier stepping.
//!
//! `Rk4` is the default because it *is* the reference integrator in free motion, with contacts
//! still solved by rapier. A side benefit: where no hull can reach a wall, the floor or another
//! hull within the substep (a conservative bounding-volume test), rapier's pipeline is skipped
//! altogether ([`TankConfig::skip_idle_physics`]) without changing any result.
//!
//! Contact impulses act on the rigid mass only: rapier does not see the added mass, so an
//! impact changes velocity as for a body in air (an underestimate of the water's inertia in the
//! impact, conservative for collision severity). Hulls are boxes of `params.hull.size_m`
//! centred on CO, with restitution and friction from [`TankConfig`].
//!
//! ## The surface
//!
//! There is no lid. Buoyancy (nominal plus any extra) is scaled by the fraction of the hull's
//! world-vertical height below z = 0 ([`shoal_dynamics::Environment::buoyancy_fraction`]), so a
//! positively buoyant vehicle floats with the fraction W/B submerged. A thruster above the
//! surface gives no thrust, and an ideal wrench is scaled by the submerged fraction, so nothing
//! can lift a vehicle clear of the water; one that breaches fast coasts up ballistically for a
//! few centimetres and falls back (the buoyancy moment of a partly submerged hull is kept at the
//! nominal centre of buoyancy — an approximation near the surface).
//!
//! ## Collisions
//!
//! rapier's contact-force events (threshold 0) give each touching pair's impulse per substep.
//! A [`CollisionEvent`] is reported once per contact episode — on the first substep in which the
//! pair carries an impulse — with that impulse; the episode lasts while rapier keeps a contact
//! (within its prediction distance) between the pair. Walls and floor are named `"wall"` and
//! `"floor"`.
//!
//! ## Limits
//!
//! The state is η with Euler angles, as in the model: a vehicle pitched to within 0.57° of ±90°
//! makes [`Tank::step`] fail with [`TankError::GimbalLock`]. (The BlueROV2 Heavy parameter set
//! has its horizontal thrusters 8.5 cm above the CG and only 1 cm of BG: strong surge commands
//! pitch it over.)

pub mod config;
mod convert;
pub mod disturbance;
mod hull;
pub mod sensors;
mod tank;

pub use config::{Coupling, TankConfig};
pub use disturbance::{Disturbance, Dof, Effect};
pub use sensors::{ChannelConfig, SensorConfig, SensorSample};
pub use shoal_dynamics::Actuator;
pub use tank::{CollisionEvent, Tank, TankError, TankStats, VehicleIndex, VehicleSpec};

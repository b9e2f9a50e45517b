//! The integration tests of `shoal-tank`, in one binary (one link of its dependencies instead of
//! one per file).

mod api;
mod collisions;
mod determinism;
mod disturbances;
mod free_motion;
mod surface;

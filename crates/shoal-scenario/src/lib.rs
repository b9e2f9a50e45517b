//! # shoal-scenario
//!
//! Scenario files (`scenarios/*.toml`) and everything `shoal run` does with them:
//!
//! - [`spec`]: the file's types, strict (`deny_unknown_fields`); [`Scenario::load`] parses and
//!   validates, with errors that name the file, the line and the field path.
//! - [`runner`]: the direct-transport lockstep loop, a sans-I/O [`runner::Run`] value stepped
//!   one control tick at a time (sensor samples out, commands in, physics to the next tick).
//! - [`summary`]: the run summary, the shape of `docs/contracts/run-summary.schema.json`.
//! - [`output`]: CSV trajectories, PNG plots in the style of the paper's figures, `report.md`.
//! - [`paper`]: the paper's published RMSE tables.
//! - [`sweep`]: robustness sweeps (`shoal sweep`): controllers over a grid of model errors,
//!   disturbances and delays, many seeds each, aggregated.

pub mod agents;
pub mod error;
pub mod gains;
pub mod lmi;
pub mod load;
pub mod output;
pub mod paper;
pub mod runner;
pub mod spec;
pub mod summary;
pub mod sweep;
pub mod validate;

pub use agents::{Lane, sim_failsafe, sim_mission};
pub use error::ScenarioError;
pub use load::{Problem, Scenario};
pub use spec::{Axis, Controller, ScenarioSpec};
pub use summary::RunSummary;

//! # shoal-shore
//!
//! The shore station: it discovers a fleet's vehicles by their liveliness tokens, validates a
//! mission file, deconflicts the paths, assigns each vehicle its path with a common start
//! epoch (retrying until acknowledged), watches state and tracking error, raises alerts, and
//! records every message it receives to an MCAP file.
//!
//! - [`mission`]: mission files (`scenarios/missions/*.toml`), strict, with errors that name
//!   the file, the line and the field.
//! - [`plan`]: the patterns people plan (lawnmower surveys, split surveys, loiter, station,
//!   timed transits, formations, the paper's depth profile) made into paths; the kinematics
//!   of a path (exact speed and acceleration bounds).
//! - [`limits`]: each vehicle's limits (mission, agent file, its own), checked before sending.
//! - [`deconflict`]: the pure deconfliction function (reject, or delay later vehicles), with
//!   hull radii, a bound between samples, and a windowed sweep that scales.
//! - [`retime`]: the rest of a path from a later epoch (late or rejoining vehicles).
//! - [`shore`]: the sans-I/O core, [`Shore::handle`]`(event, now) -> Vec<Action>`.
//! - [`record`]: the MCAP recorder.
//! - [`journal`]: the journal file a restarted shore resumes its mission from.
//! - [`node`]: the Zenoh shell that feeds the core and the recorder.
//!
//! The core does no I/O and reads no clock, as the agent's failsafe and mission code
//! (quinn-proto's habit); [`node`] is the thin tokio shell that `shoal shore` runs.

pub mod deconflict;
pub mod error;
pub mod journal;
pub mod limits;
pub mod mission;
pub mod node;
pub mod plan;
pub mod record;
pub mod retime;
pub mod shore;

pub use error::ShoreError;
pub use journal::Journal;
pub use mission::{Mission, Plan};
pub use record::Recorder;
pub use shore::{Action, Event, Level, Outcome, Report, Shore, Summary, What};

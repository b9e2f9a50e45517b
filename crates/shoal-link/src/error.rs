//! The one error type of this crate.

use std::path::PathBuf;

/// What can go wrong on a Zenoh link. Every variant says what was being done, so that the
/// message alone tells a person where to look.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// A Zenoh call failed (opening a session, declaring, publishing, querying).
    #[error("zenoh: {what}: {message}")]
    Zenoh { what: String, message: String },
    /// A bounded wait ran out.
    #[error("timed out after {after_s:.1} s {what}")]
    Timeout { what: String, after_s: f64 },
    /// A Zenoh configuration file could not be read or is invalid.
    #[error("zenoh config `{}`: {problem}", file.display())]
    Config { file: PathBuf, problem: String },
    /// A message could not be encoded or a received one was refused.
    #[error(transparent)]
    Msg(#[from] shoal_msgs::Error),
    /// The other side went away (a channel or subscriber closed).
    #[error("{0}: the link is closed")]
    Closed(String),
    /// The agent's hardware failed (its message says what and where).
    #[error(transparent)]
    Hardware(#[from] shoal_agent::HalError),
    /// The lockstep world refused a step.
    #[error("world: {0}")]
    World(String),
}

impl LinkError {
    pub(crate) fn zenoh(what: impl Into<String>, e: impl std::fmt::Display) -> Self {
        LinkError::Zenoh {
            what: what.into(),
            message: e.to_string(),
        }
    }

    pub(crate) fn timeout(what: impl Into<String>, after: std::time::Duration) -> Self {
        LinkError::Timeout {
            what: what.into(),
            after_s: after.as_secs_f64(),
        }
    }
}

//! The one error type of this crate.

use crate::envelope::Kind;

/// Which kind of identifier an [`Error::BadId`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdRole {
    Fleet,
    Vehicle,
    /// A message sender: a vehicle, `shore` or `tank`.
    Node,
    Mission,
}

impl std::fmt::Display for IdRole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            IdRole::Fleet => "fleet",
            IdRole::Vehicle => "vehicle",
            IdRole::Node => "sender",
            IdRole::Mission => "mission",
        })
    }
}

/// Everything that can be wrong with a message, a key or an identifier.
///
/// Each variant says *what* (the message kind, the field, the id) and *where* (the key, the
/// line and column of the payload, the field path such as `body.axes.z.knots[2].t_s`), so that a
/// log line or a nack reason is enough to find the problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A fleet, vehicle, sender or mission identifier breaks the id rules.
    #[error("{role} id `{id}`: {problem}")]
    BadId {
        role: IdRole,
        id: String,
        problem: &'static str,
    },
    /// A key expression that is not part of the scheme.
    #[error("key `{key}`: {problem}")]
    BadKey { key: String, problem: String },
    /// The payload is larger than [`crate::MAX_PAYLOAD_BYTES`].
    #[error("payload of {len} bytes exceeds the limit of {max} bytes")]
    TooLarge { len: usize, max: usize },
    /// The payload is not a well-formed message of the expected kind (bad JSON, wrong type,
    /// missing or unknown field, number out of range).
    #[error("malformed `{expected}` message at line {line} column {column}: {message}")]
    Malformed {
        expected: Kind,
        line: usize,
        column: usize,
        message: String,
    },
    /// The envelope's `v` is not [`crate::PROTOCOL_VERSION`].
    #[error("protocol version {got}, but this build speaks version {expected}")]
    VersionMismatch { got: u64, expected: u32 },
    /// The envelope's `kind` is not the kind expected here.
    #[error("expected a `{expected}` message, got kind `{got}`")]
    WrongKind { expected: Kind, got: String },
    /// A number is NaN or infinite (refused at encode; JSON cannot carry it at decode).
    #[error("`{kind}` field `{field}` is not finite ({value})")]
    NonFinite {
        kind: Kind,
        field: String,
        value: f64,
    },
    /// A field is well-typed but out of its admissible range or inconsistent.
    #[error("`{kind}` field `{field}`: {problem}")]
    Invalid {
        kind: Kind,
        field: String,
        problem: String,
    },
    /// The sequence number is not after the last one accepted from this sender on this key.
    #[error(
        "`{kind}` from `{sender}` on `{key}`: sequence number {seq} is not after {last} (stale or replayed)"
    )]
    Replayed {
        kind: Kind,
        sender: String,
        key: String,
        seq: u64,
        last: u64,
    },
    /// The sequence number leaps further ahead than any real loss of messages explains (a
    /// forged message trying to block the sender's later ones).
    #[error(
        "`{kind}` from `{sender}` on `{key}`: sequence number {seq} leaps more than {max_jump} past {last} (refused: no sender loses that many)"
    )]
    SequenceJump {
        kind: Kind,
        sender: String,
        key: String,
        seq: u64,
        last: u64,
        max_jump: u64,
    },
    /// The timestamp is too old.
    #[error(
        "`{kind}` from `{sender}` on `{key}`: stamped t = {t_s} s, {age_s} s old at t = {now_s} s (limit {max_age_s} s)"
    )]
    Stale {
        kind: Kind,
        sender: String,
        key: String,
        t_s: f64,
        now_s: f64,
        age_s: f64,
        max_age_s: f64,
    },
    /// The timestamp is too far in the future (clock skew or a forged stamp).
    #[error(
        "`{kind}` from `{sender}` on `{key}`: stamped t = {t_s} s, {ahead_s} s ahead of t = {now_s} s (limit {max_ahead_s} s)"
    )]
    FromFuture {
        kind: Kind,
        sender: String,
        key: String,
        t_s: f64,
        now_s: f64,
        ahead_s: f64,
        max_ahead_s: f64,
    },
    /// The key names a vehicle that is not in the receiver's roster.
    #[error("unknown vehicle `{vehicle}` on `{key}`")]
    UnknownVehicle { vehicle: String, key: String },
    /// The key belongs to another fleet.
    #[error("key `{key}` belongs to fleet `{got}`, this receiver serves fleet `{expected}`")]
    WrongFleet {
        key: String,
        got: String,
        expected: String,
    },
    /// A message kind arrived on a key that does not carry it.
    #[error("a `{kind}` message does not belong on `{key}`")]
    WrongTopic { kind: Kind, key: String },
    /// The sender is not the node that may publish on this key.
    #[error("`{kind}` on `{key}` must come from `{expected}`, not from `{sender}`")]
    WrongSender {
        kind: Kind,
        key: String,
        sender: String,
        expected: String,
    },
}

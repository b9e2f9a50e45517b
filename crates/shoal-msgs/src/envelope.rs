//! The envelope every message travels in, and the one encoding: JSON (UTF-8).
//!
//! ```json
//! {"v":1,"kind":"command","sender":"shore","seq":7,"t_s":12.5,"body":{"command":"hold"}}
//! ```
//!
//! Why JSON: any language decodes it with its standard library (Python's `json`), a payload
//! can be read in a log or with `z_sub`, and serde_json with `float_roundtrip` gives f64 a
//! bit-exact round trip (ryu prints the shortest string that parses back to the same bits),
//! which bit-identical lockstep over Zenoh depends on. What it costs is measured in
//! `benches/codec.rs` (see `docs/protocol.md`): a few microseconds per message, against a
//! loopback Zenoh round trip of ~150–200 µs.
//!
//! JSON has no NaN or infinity. serde_json would silently write them as `null`, so [`encode`]
//! refuses non-finite numbers with the field's path; at decode, a number that overflows f64
//! (`1e400`) is refused by the parser.

use std::fmt;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::id::NodeId;
use crate::messages::*;
use crate::validate::{At, Validate, Violation};

/// The protocol version this build speaks. Any change to a message's shape or meaning bumps
/// it; receivers refuse any other version (there is no negotiation).
pub const PROTOCOL_VERSION: u32 = 1;

/// Largest payload accepted or produced, in bytes.
pub const MAX_PAYLOAD_BYTES: usize = 1 << 20;

/// The message kinds, as written in the envelope's `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    VehicleState,
    Telemetry,
    SensorSample,
    ThrustCommand,
    Clock,
    PathAssignment,
    Command,
    Heartbeat,
    Ack,
    FailsafeTransition,
}

impl Kind {
    pub const ALL: [Kind; 10] = [
        Kind::VehicleState,
        Kind::Telemetry,
        Kind::SensorSample,
        Kind::ThrustCommand,
        Kind::Clock,
        Kind::PathAssignment,
        Kind::Command,
        Kind::Heartbeat,
        Kind::Ack,
        Kind::FailsafeTransition,
    ];

    /// The wire name (`"sensor_sample"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Kind::VehicleState => "vehicle_state",
            Kind::Telemetry => "telemetry",
            Kind::SensorSample => "sensor_sample",
            Kind::ThrustCommand => "thrust_command",
            Kind::Clock => "clock",
            Kind::PathAssignment => "path_assignment",
            Kind::Command => "command",
            Kind::Heartbeat => "heartbeat",
            Kind::Ack => "ack",
            Kind::FailsafeTransition => "failsafe_transition",
        }
    }
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A message body: it knows its kind and can validate itself.
pub trait Message: Serialize + DeserializeOwned + Validate {
    const KIND: Kind;
}

macro_rules! message {
    ($($t:ty => $k:ident),* $(,)?) => {
        $(impl Message for $t {
            const KIND: Kind = Kind::$k;
        })*
    };
}

message!(
    VehicleState => VehicleState,
    Telemetry => Telemetry,
    SensorSample => SensorSample,
    ThrustCommand => ThrustCommand,
    Clock => Clock,
    PathAssignment => PathAssignment,
    Command => Command,
    Heartbeat => Heartbeat,
    Ack => Ack,
    FailsafeTransition => FailsafeTransition,
);

/// Who sent a message, its place in the sender's stream, and when.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    pub sender: NodeId,
    /// The sender's session: a random number its [`Sequencer`] draws when it starts (below 2⁵³, so that every JSON reader keeps it exact). Sequence numbers are guarded per
    /// session, so a restarted sender counts from 1 again and a forged session cannot block
    /// the real one ([`crate::SequenceGuard`]). 0: not given (simple clients may omit it).
    pub boot: u64,
    /// Strictly increasing per sender, session and key, starting at 1 (see
    /// [`crate::SequenceGuard`]).
    pub seq: u64,
    /// Fleet time the message refers to, s: the tank's sim time in lockstep (as on the `clock`
    /// key), Unix time in real-time deployments.
    pub t_s: f64,
}

/// A decoded message.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope<M> {
    pub header: Header,
    pub body: M,
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

#[derive(Serialize)]
struct WireOut<'a, M> {
    v: u32,
    kind: Kind,
    sender: &'a str,
    #[serde(skip_serializing_if = "is_zero")]
    boot: u64,
    seq: u64,
    t_s: f64,
    body: &'a M,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WireIn<M> {
    v: u64,
    kind: Kind,
    sender: NodeId,
    #[serde(default)]
    boot: u64,
    seq: u64,
    t_s: f64,
    body: M,
}

/// What the envelope says about itself, read leniently to explain a failed decode.
#[derive(Deserialize)]
struct Probe {
    v: Option<u64>,
    kind: Option<String>,
}

impl Violation {
    /// Attaches the message kind.
    pub fn into_error(self, kind: Kind) -> Error {
        match self {
            Violation::NonFinite { field, value } => Error::NonFinite { kind, field, value },
            Violation::Invalid { field, problem } => Error::Invalid {
                kind,
                field,
                problem,
            },
        }
    }
}

pub(crate) fn check<M: Message>(t_s: f64, body: &M) -> Result<(), Error> {
    At::root("t_s")
        .finite(t_s)
        .and_then(|()| body.validate(At::root("body")))
        .map_err(|v| v.into_error(M::KIND))
}

/// Encodes a message, appending to `buf`. Refuses non-finite numbers and invalid fields with
/// the field's path.
pub fn encode_into<M: Message>(buf: &mut Vec<u8>, header: &Header, body: &M) -> Result<(), Error> {
    check(header.t_s, body)?;
    let start = buf.len();
    let wire = WireOut {
        v: PROTOCOL_VERSION,
        kind: M::KIND,
        sender: header.sender.as_str(),
        boot: header.boot,
        seq: header.seq,
        t_s: header.t_s,
        body,
    };
    // Writing to a Vec cannot fail, and every value was checked to be representable.
    serde_json::to_writer(&mut *buf, &wire).map_err(|e| Error::Invalid {
        kind: M::KIND,
        field: "body".into(),
        problem: e.to_string(),
    })?;
    let len = buf.len() - start;
    if len > MAX_PAYLOAD_BYTES {
        buf.truncate(start);
        return Err(Error::TooLarge {
            len,
            max: MAX_PAYLOAD_BYTES,
        });
    }
    Ok(())
}

/// Encodes a message into a new buffer.
pub fn encode<M: Message>(header: &Header, body: &M) -> Result<Vec<u8>, Error> {
    let mut buf = Vec::with_capacity(256);
    encode_into(&mut buf, header, body)?;
    Ok(buf)
}

/// Decodes and validates a message of kind `M`. Never panics, whatever the bytes.
///
/// Checks, in order: size; JSON syntax and shape (unknown fields are refused); protocol
/// version; kind; every number finite and every field in range. Sequence numbers, timestamps,
/// senders and vehicles are checked against the receiver's state by [`crate::Inbox`].
pub fn decode<M: Message>(bytes: &[u8]) -> Result<Envelope<M>, Error> {
    if bytes.len() > MAX_PAYLOAD_BYTES {
        return Err(Error::TooLarge {
            len: bytes.len(),
            max: MAX_PAYLOAD_BYTES,
        });
    }
    let wire: WireIn<M> = match serde_json::from_slice(bytes) {
        Ok(w) => w,
        Err(e) => return Err(diagnose(M::KIND, bytes, e)),
    };
    if wire.v != u64::from(PROTOCOL_VERSION) {
        return Err(Error::VersionMismatch {
            got: wire.v,
            expected: PROTOCOL_VERSION,
        });
    }
    if wire.kind != M::KIND {
        return Err(Error::WrongKind {
            expected: M::KIND,
            got: wire.kind.name().to_owned(),
        });
    }
    check(wire.t_s, &wire.body)?;
    Ok(Envelope {
        header: Header {
            sender: wire.sender,
            boot: wire.boot,
            seq: wire.seq,
            t_s: wire.t_s,
        },
        body: wire.body,
    })
}

/// A failed strict parse: report a version or kind mismatch first (a v2 message should say
/// "version 2", not "unknown field"), else the parser's own error with its position.
fn diagnose(expected: Kind, bytes: &[u8], e: serde_json::Error) -> Error {
    if let Ok(p) = serde_json::from_slice::<Probe>(bytes) {
        if let Some(v) = p.v.filter(|&v| v != u64::from(PROTOCOL_VERSION)) {
            return Error::VersionMismatch {
                got: v,
                expected: PROTOCOL_VERSION,
            };
        }
        if let Some(got) = p.kind.filter(|k| k != expected.name()) {
            return Error::WrongKind { expected, got };
        }
    }
    Error::Malformed {
        expected,
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    }
}

/// A fresh session id: random, non-zero, below 2⁵³ (exact in any JSON reader). From the
/// standard library's random hash keys (new ones at every call): no clock, no extra
/// dependency.
pub fn new_boot_id() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(u64::from(std::process::id()));
    (h.finish() & ((1 << 53) - 1)).max(1)
}

/// Numbers one publisher's messages: one per sender and key, `seq` starting at 1, under a
/// session id of its own ([`new_boot_id`]): a sender that starts again (a new process, or a
/// new node in the same process) is a new session.
#[derive(Debug, Clone)]
pub struct Sequencer {
    sender: NodeId,
    boot: u64,
    next_seq: u64,
}

impl Sequencer {
    pub fn new(sender: NodeId) -> Self {
        Self {
            sender,
            boot: new_boot_id(),
            next_seq: 1,
        }
    }

    /// The header of the next message, stamped `t_s`.
    pub fn next(&mut self, t_s: f64) -> Header {
        let seq = self.next_seq;
        self.next_seq = self.next_seq.saturating_add(1);
        Header {
            sender: self.sender.clone(),
            boot: self.boot,
            seq,
            t_s,
        }
    }

    pub fn sender(&self) -> &NodeId {
        &self.sender
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Header {
        Header {
            sender: NodeId::shore(),
            boot: 0,
            seq: 7,
            t_s: 12.5,
        }
    }

    #[test]
    fn command_round_trip_and_exact_form() {
        let body = Command {
            command: CommandKind::Hold,
        };
        let bytes = encode(&header(), &body).unwrap();
        assert_eq!(
            std::str::from_utf8(&bytes).unwrap(),
            r#"{"v":1,"kind":"command","sender":"shore","seq":7,"t_s":12.5,"body":{"command":"hold"}}"#
        );
        let env = decode::<Command>(&bytes).unwrap();
        assert_eq!(env.header, header());
        assert_eq!(env.body, body);
    }

    #[test]
    fn kind_names_match_serde() {
        for k in Kind::ALL {
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{k}\""));
        }
    }

    #[test]
    fn refuses_non_finite_at_encode_with_the_field() {
        let mut h = header();
        let cmd = ThrustCommand {
            tick: 3,
            t_s: 0.54,
            actuation: Actuation::ThrustN(vec![1.0, f64::NAN]),
        };
        let err = encode(&h, &cmd).unwrap_err();
        assert!(
            matches!(&err, Error::NonFinite { kind: Kind::ThrustCommand, field, .. } if field == "body.actuation.thrust_n[1]"),
            "{err}"
        );
        h.t_s = f64::INFINITY;
        let err = encode(
            &h,
            &Command {
                command: CommandKind::Hold,
            },
        )
        .unwrap_err();
        assert!(err.to_string().contains("`t_s`"), "{err}");
    }

    #[test]
    fn version_and_kind_mismatch_are_reported_as_such() {
        let v2 = br#"{"v":2,"kind":"command","sender":"shore","seq":1,"t_s":0,"body":{"command":"hold","why":"x"}}"#;
        assert_eq!(
            decode::<Command>(v2).unwrap_err(),
            Error::VersionMismatch {
                got: 2,
                expected: 1
            }
        );
        let wrong = br#"{"v":1,"kind":"heartbeat","sender":"shore","seq":1,"t_s":0,"body":{"role":"shore","period_s":1}}"#;
        assert!(matches!(
            decode::<Command>(wrong).unwrap_err(),
            Error::WrongKind { expected: Kind::Command, got } if got == "heartbeat"
        ));
        let unknown = br#"{"v":1,"kind":"teleport","sender":"shore","seq":1,"t_s":0,"body":{}}"#;
        assert!(matches!(
            decode::<Command>(unknown).unwrap_err(),
            Error::WrongKind { got, .. } if got == "teleport"
        ));
    }

    #[test]
    fn malformed_says_where() {
        let typo = br#"{"v":1,"kind":"command","sender":"shore","seq":1,"t_s":0,"body":{"command":"hodl"}}"#;
        let err = decode::<Command>(typo).unwrap_err();
        let text = err.to_string();
        assert!(text.contains("hodl") && text.contains("column"), "{text}");
        let bad_sender =
            br#"{"v":1,"kind":"command","sender":"a/b","seq":1,"t_s":0,"body":{"command":"hold"}}"#;
        assert!(
            decode::<Command>(bad_sender)
                .unwrap_err()
                .to_string()
                .contains("a/b")
        );
        let huge = br#"{"v":1,"kind":"command","sender":"shore","seq":1,"t_s":1e400,"body":{"command":"hold"}}"#;
        assert!(matches!(
            decode::<Command>(huge).unwrap_err(),
            Error::Malformed { .. }
        ));
        let nan = br#"{"v":1,"kind":"command","sender":"shore","seq":1,"t_s":NaN,"body":{"command":"hold"}}"#;
        assert!(decode::<Command>(nan).is_err());
        let extra = br#"{"v":1,"kind":"command","sender":"shore","seq":1,"t_s":0,"body":{"command":"hold"},"sig":""}"#;
        assert!(
            decode::<Command>(extra)
                .unwrap_err()
                .to_string()
                .contains("sig")
        );
    }

    #[test]
    fn semantic_errors_carry_the_path() {
        let bytes = br#"{"v":1,"kind":"heartbeat","sender":"shore","seq":1,"t_s":0,"body":{"role":"shore","period_s":-1}}"#;
        let err = decode::<Heartbeat>(bytes).unwrap_err();
        assert!(
            matches!(&err, Error::Invalid { field, .. } if field == "body.period_s"),
            "{err}"
        );
    }

    #[test]
    fn sequencer_counts_from_one() {
        let mut s = Sequencer::new(NodeId::tank());
        assert_eq!(s.next(0.0).seq, 1);
        let h = s.next(0.18);
        assert_eq!((h.seq, h.t_s, h.sender.as_str()), (2, 0.18, "tank"));
    }

    #[test]
    fn too_large_is_refused_before_parsing() {
        let big = vec![b' '; MAX_PAYLOAD_BYTES + 1];
        assert!(matches!(
            decode::<Command>(&big).unwrap_err(),
            Error::TooLarge { .. }
        ));
    }
}

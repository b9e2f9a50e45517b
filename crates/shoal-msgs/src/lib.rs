//! # shoal-msgs
//!
//! shoal's wire protocol as a pure library: every message type, the envelope (protocol
//! version, sender, sequence number, timestamp), the key-expression scheme, the one encoding
//! (JSON) and the validation a receiver applies. No I/O and no Zenoh: the agent, shore and tank
//! shells move the bytes this crate produces and checks.
//!
//! Conventions: SI units and radians, unit in the field name; NED earth frame (z down, depth
//! positive), body frame forward–starboard–down. `docs/protocol.md` documents all of it for a
//! client in another language.
//!
//! ```
//! use shoal_msgs::*;
//!
//! let fleet = FleetId::new("f1")?;
//! let auv = VehicleId::new("auv1")?;
//! let key = Key::vehicle(&fleet, &auv, VehicleTopic::Cmd).to_string();
//! assert_eq!(key, "shoal/f1/auv1/cmd");
//!
//! let mut seq = Sequencer::new(NodeId::shore());
//! let bytes = encode(&seq.next(12.5), &Command { command: CommandKind::Hold })?;
//!
//! let mut inbox = Inbox::new(fleet).with_roster([auv]);
//! let env = inbox.receive::<Command>(&key, &bytes, 12.6)?;
//! assert_eq!(env.body.command, CommandKind::Hold);
//! # Ok::<(), shoal_msgs::Error>(())
//! ```

pub mod envelope;
pub mod error;
pub mod examples;
pub mod id;
pub mod inbox;
pub mod keys;
pub mod messages;
pub mod reference;
pub mod report;
pub mod validate;

pub use envelope::{
    Envelope, Header, Kind, MAX_PAYLOAD_BYTES, Message, PROTOCOL_VERSION, Sequencer, decode,
    encode, encode_into, new_boot_id,
};
pub use error::{Error, IdRole};
pub use id::{FleetId, MissionId, NodeId, SHORE, TANK, VehicleId};
pub use inbox::{ClockGuard, Freshness, Inbox, SeqRefusal, SequenceGuard};
pub use keys::{Key, ShoreTopic, TankTopic, VehicleTopic};
pub use messages::*;
pub use reference::{Axis, PathAxes, Reference, SplineBoundary};
pub use report::ControlReport;
pub use validate::{At, Validate, Violation};

//! Validated identifiers: fleets, vehicles, senders and missions.
//!
//! Ids become key-expression chunks, so they must not contain anything Zenoh gives a meaning:
//! the rules are 1 to [`MAX_ID_LEN`] printable ASCII characters (`!` to `~`), none of
//! `/ * $ # ? @`. Vehicle ids additionally must not be one of [`RESERVED_VEHICLE_IDS`], which
//! name the other nodes in the key scheme.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::error::{Error, IdRole};

/// Longest id, in bytes.
pub const MAX_ID_LEN: usize = 64;

/// Characters an id must not contain: the key separator, wildcards, the `$` of Zenoh's
/// key-expression DSL, `#` and `?` (reserved by Zenoh for selectors and fragments) and `@`
/// (Zenoh's admin/verbatim chunks).
pub const FORBIDDEN_ID_CHARS: &[char] = &['/', '*', '$', '#', '?', '@'];

/// Names that already have a place in the key scheme (`shoal/<fleet>/shore/...`,
/// `shoal/<fleet>/tank/...`, `shoal/<fleet>/clock`) and so cannot be vehicle ids.
pub const RESERVED_VEHICLE_IDS: &[&str] = &["shore", "tank", "clock"];

/// The sender id of the shore station.
pub const SHORE: &str = "shore";
/// The sender id of the tank (the simulated world and its clock).
pub const TANK: &str = "tank";

fn check(role: IdRole, id: &str) -> Result<(), Error> {
    let bad = |problem| {
        Err(Error::BadId {
            role,
            id: id.to_owned(),
            problem,
        })
    };
    if id.is_empty() {
        return bad("is empty");
    }
    if id.len() > MAX_ID_LEN {
        return bad("is longer than 64 bytes");
    }
    if !id.chars().all(|c| c.is_ascii_graphic()) {
        return bad("must be printable ASCII without spaces");
    }
    if id.contains(FORBIDDEN_ID_CHARS) {
        return bad("must not contain any of / * $ # ? @");
    }
    if role == IdRole::Vehicle && RESERVED_VEHICLE_IDS.contains(&id) {
        return bad("is reserved (shore, tank and clock name other nodes)");
    }
    Ok(())
}

macro_rules! id_type {
    ($(#[$doc:meta])* $name:ident, $role:expr) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
        #[serde(try_from = "String", into = "String")]
        pub struct $name(String);

        impl $name {
            /// Checks the id rules (see the module docs).
            pub fn new(id: impl Into<String>) -> Result<Self, Error> {
                let id = id.into();
                check($role, &id)?;
                Ok(Self(id))
            }

            pub fn as_str(&self) -> &str {
                &self.0
            }
        }

        impl TryFrom<String> for $name {
            type Error = Error;
            fn try_from(id: String) -> Result<Self, Error> {
                Self::new(id)
            }
        }

        impl TryFrom<&str> for $name {
            type Error = Error;
            fn try_from(id: &str) -> Result<Self, Error> {
                Self::new(id)
            }
        }

        impl From<$name> for String {
            fn from(id: $name) -> String {
                id.0
            }
        }

        impl AsRef<str> for $name {
            fn as_ref(&self) -> &str {
                &self.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(&self.0)
            }
        }

        impl PartialEq<str> for $name {
            fn eq(&self, other: &str) -> bool {
                self.0 == other
            }
        }

        impl PartialEq<&str> for $name {
            fn eq(&self, other: &&str) -> bool {
                self.0 == *other
            }
        }
    };
}

id_type!(
    /// A fleet: the second chunk of every key (`shoal/<fleet>/...`).
    FleetId,
    IdRole::Fleet
);
id_type!(
    /// A vehicle (also the agent's sender id). Not `shore`, `tank` or `clock`.
    VehicleId,
    IdRole::Vehicle
);
id_type!(
    /// The sender of a message: a vehicle id, [`SHORE`] or [`TANK`].
    NodeId,
    IdRole::Node
);
id_type!(
    /// A mission, chosen by the shore and echoed in acks and progress reports.
    MissionId,
    IdRole::Mission
);

impl NodeId {
    /// The shore station.
    pub fn shore() -> Self {
        Self(SHORE.to_owned())
    }

    /// The tank (simulated world and clock).
    pub fn tank() -> Self {
        Self(TANK.to_owned())
    }
}

impl From<VehicleId> for NodeId {
    fn from(v: VehicleId) -> Self {
        Self(v.0)
    }
}

impl From<&VehicleId> for NodeId {
    fn from(v: &VehicleId) -> Self {
        Self(v.0.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_plain_ids() {
        for id in ["auv1", "lirmia-3", "BlueROV2_Heavy.7", "a", "x~!"] {
            VehicleId::new(id).unwrap();
            FleetId::new(id).unwrap();
        }
        FleetId::new("a".repeat(64)).unwrap();
    }

    #[test]
    fn refuses_bad_ids_and_names_them() {
        for (id, why) in [
            ("", "empty"),
            ("a/b", "/ *"),
            ("a*", "/ *"),
            ("$x", "/ *"),
            ("a#", "/ *"),
            ("a?", "/ *"),
            ("@a", "/ *"),
            ("a b", "printable"),
            ("é", "printable"),
            ("a\n", "printable"),
        ] {
            let err = VehicleId::new(id).unwrap_err();
            let text = err.to_string();
            assert!(text.contains(why), "{id:?}: {text}");
            assert!(text.contains(&format!("`{id}`")), "{text}");
            assert!(matches!(
                err,
                Error::BadId {
                    role: IdRole::Vehicle,
                    ..
                }
            ));
        }
        assert!(FleetId::new("a".repeat(65)).is_err());
    }

    #[test]
    fn reserved_names_are_not_vehicles_but_are_senders() {
        for id in RESERVED_VEHICLE_IDS {
            assert!(
                VehicleId::new(*id)
                    .unwrap_err()
                    .to_string()
                    .contains("reserved")
            );
            NodeId::new(*id).unwrap();
        }
        assert_eq!(NodeId::shore(), "shore");
    }

    #[test]
    fn serde_validates() {
        let v: VehicleId = serde_json::from_str("\"auv1\"").unwrap();
        assert_eq!(serde_json::to_string(&v).unwrap(), "\"auv1\"");
        let err = serde_json::from_str::<VehicleId>("\"a/b\"").unwrap_err();
        assert!(err.to_string().contains("a/b"), "{err}");
    }
}

//! The key-expression scheme.
//!
//! ```text
//! shoal/<fleet>/<vehicle>/state          VehicleState         vehicle → all
//! shoal/<fleet>/<vehicle>/telemetry      Telemetry            vehicle → all
//! shoal/<fleet>/<vehicle>/failsafe       FailsafeTransition   vehicle → all
//! shoal/<fleet>/<vehicle>/path           PathAssignment       shore → vehicle (query), Ack reply
//! shoal/<fleet>/<vehicle>/cmd            Command              shore → vehicle (put or query), Ack reply
//! shoal/<fleet>/<vehicle>/alive          liveliness token of the agent
//! shoal/<fleet>/tank/<vehicle>/sensors   SensorSample         tank → vehicle
//! shoal/<fleet>/tank/<vehicle>/thrust    ThrustCommand        vehicle → tank
//! shoal/<fleet>/shore/heartbeat          Heartbeat            shore → all
//! shoal/<fleet>/shore/alive              liveliness token of the shore
//! shoal/<fleet>/clock                    Clock                tank → all
//! ```
//!
//! Chunks are validated ids ([`crate::id`]), so keys never have a leading or trailing `/`,
//! empty chunks, wildcards or `@`. Build keys with [`Key`] and print them with `Display`.

use std::fmt;

use crate::envelope::Kind;
use crate::error::Error;
use crate::id::{FleetId, SHORE, TANK, VehicleId};

/// The first chunk of every key.
pub const ROOT: &str = "shoal";

/// Keys below `shoal/<fleet>/<vehicle>/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VehicleTopic {
    State,
    Telemetry,
    Failsafe,
    Path,
    Cmd,
    Alive,
}

/// Keys below `shoal/<fleet>/tank/<vehicle>/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TankTopic {
    Sensors,
    Thrust,
}

/// Keys below `shoal/<fleet>/shore/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShoreTopic {
    Heartbeat,
    Alive,
}

impl VehicleTopic {
    pub const ALL: [VehicleTopic; 6] = [
        VehicleTopic::State,
        VehicleTopic::Telemetry,
        VehicleTopic::Failsafe,
        VehicleTopic::Path,
        VehicleTopic::Cmd,
        VehicleTopic::Alive,
    ];

    pub fn name(self) -> &'static str {
        match self {
            VehicleTopic::State => "state",
            VehicleTopic::Telemetry => "telemetry",
            VehicleTopic::Failsafe => "failsafe",
            VehicleTopic::Path => "path",
            VehicleTopic::Cmd => "cmd",
            VehicleTopic::Alive => "alive",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == s)
    }
}

impl TankTopic {
    pub fn name(self) -> &'static str {
        match self {
            TankTopic::Sensors => "sensors",
            TankTopic::Thrust => "thrust",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        [TankTopic::Sensors, TankTopic::Thrust]
            .into_iter()
            .find(|t| t.name() == s)
    }
}

impl ShoreTopic {
    pub fn name(self) -> &'static str {
        match self {
            ShoreTopic::Heartbeat => "heartbeat",
            ShoreTopic::Alive => "alive",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        [ShoreTopic::Heartbeat, ShoreTopic::Alive]
            .into_iter()
            .find(|t| t.name() == s)
    }
}

/// One concrete key of the scheme.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Key {
    Vehicle {
        fleet: FleetId,
        vehicle: VehicleId,
        topic: VehicleTopic,
    },
    Tank {
        fleet: FleetId,
        vehicle: VehicleId,
        topic: TankTopic,
    },
    Shore {
        fleet: FleetId,
        topic: ShoreTopic,
    },
    Clock {
        fleet: FleetId,
    },
}

impl Key {
    pub fn vehicle(fleet: &FleetId, vehicle: &VehicleId, topic: VehicleTopic) -> Self {
        Key::Vehicle {
            fleet: fleet.clone(),
            vehicle: vehicle.clone(),
            topic,
        }
    }

    pub fn tank(fleet: &FleetId, vehicle: &VehicleId, topic: TankTopic) -> Self {
        Key::Tank {
            fleet: fleet.clone(),
            vehicle: vehicle.clone(),
            topic,
        }
    }

    pub fn shore(fleet: &FleetId, topic: ShoreTopic) -> Self {
        Key::Shore {
            fleet: fleet.clone(),
            topic,
        }
    }

    pub fn clock(fleet: &FleetId) -> Self {
        Key::Clock {
            fleet: fleet.clone(),
        }
    }

    /// Parses a concrete key (no wildcards). Errors name the key and what is wrong with it.
    pub fn parse(key: &str) -> Result<Self, Error> {
        let bad = |problem: String| Error::BadKey {
            key: key.to_owned(),
            problem,
        };
        let chunks: Vec<&str> = key.split('/').collect();
        if chunks.len() > 5 {
            return Err(bad(format!("has {} chunks, at most 5", chunks.len())));
        }
        if chunks[0] != ROOT {
            return Err(bad(format!("does not start with `{ROOT}/`")));
        }
        let fleet = || FleetId::new(chunks[1]).map_err(|e| bad(e.to_string()));
        let vehicle = |c: &str| VehicleId::new(c).map_err(|e| bad(e.to_string()));
        match chunks[..] {
            [_, _, "clock"] => Ok(Key::Clock { fleet: fleet()? }),
            [_, _, SHORE, topic] => match ShoreTopic::parse(topic) {
                Some(topic) => Ok(Key::Shore {
                    fleet: fleet()?,
                    topic,
                }),
                None => Err(bad(format!("unknown shore topic `{topic}`"))),
            },
            [_, _, TANK, v, topic] => match TankTopic::parse(topic) {
                Some(topic) => Ok(Key::Tank {
                    fleet: fleet()?,
                    vehicle: vehicle(v)?,
                    topic,
                }),
                None => Err(bad(format!(
                    "unknown tank topic `{topic}` (sensors, thrust)"
                ))),
            },
            [_, _, v, topic] => match VehicleTopic::parse(topic) {
                Some(topic) => Ok(Key::Vehicle {
                    fleet: fleet()?,
                    vehicle: vehicle(v)?,
                    topic,
                }),
                None => Err(bad(format!(
                    "unknown vehicle topic `{topic}` (state, telemetry, failsafe, path, cmd, alive)"
                ))),
            },
            _ => Err(bad("is not a key of the shoal scheme".into())),
        }
    }

    pub fn fleet(&self) -> &FleetId {
        match self {
            Key::Vehicle { fleet, .. }
            | Key::Tank { fleet, .. }
            | Key::Shore { fleet, .. }
            | Key::Clock { fleet } => fleet,
        }
    }

    /// The vehicle the key is about, if any.
    pub fn vehicle_id(&self) -> Option<&VehicleId> {
        match self {
            Key::Vehicle { vehicle, .. } | Key::Tank { vehicle, .. } => Some(vehicle),
            Key::Shore { .. } | Key::Clock { .. } => None,
        }
    }

    /// The only node that may send a `kind` message on this key, or `None` if the key does not
    /// carry that kind (liveliness keys carry no message at all).
    pub fn sender_of(&self, kind: Kind) -> Option<&str> {
        use Kind as K;
        match (self, kind) {
            (
                Key::Vehicle {
                    vehicle,
                    topic: VehicleTopic::State,
                    ..
                },
                K::VehicleState,
            )
            | (
                Key::Vehicle {
                    vehicle,
                    topic: VehicleTopic::Telemetry,
                    ..
                },
                K::Telemetry,
            )
            | (
                Key::Vehicle {
                    vehicle,
                    topic: VehicleTopic::Failsafe,
                    ..
                },
                K::FailsafeTransition,
            )
            | (
                Key::Vehicle {
                    vehicle,
                    topic: VehicleTopic::Path | VehicleTopic::Cmd,
                    ..
                },
                K::Ack,
            )
            | (
                Key::Tank {
                    vehicle,
                    topic: TankTopic::Thrust,
                    ..
                },
                K::ThrustCommand,
            ) => Some(vehicle.as_str()),
            (
                Key::Vehicle {
                    topic: VehicleTopic::Path,
                    ..
                },
                K::PathAssignment,
            )
            | (
                Key::Vehicle {
                    topic: VehicleTopic::Cmd,
                    ..
                },
                K::Command,
            )
            | (
                Key::Shore {
                    topic: ShoreTopic::Heartbeat,
                    ..
                },
                K::Heartbeat,
            ) => Some(SHORE),
            (
                Key::Tank {
                    topic: TankTopic::Sensors,
                    ..
                },
                K::SensorSample,
            )
            | (Key::Clock { .. }, K::Clock) => Some(TANK),
            _ => None,
        }
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Key::Vehicle {
                fleet,
                vehicle,
                topic,
            } => write!(f, "{ROOT}/{fleet}/{vehicle}/{}", topic.name()),
            Key::Tank {
                fleet,
                vehicle,
                topic,
            } => write!(f, "{ROOT}/{fleet}/{TANK}/{vehicle}/{}", topic.name()),
            Key::Shore { fleet, topic } => write!(f, "{ROOT}/{fleet}/{SHORE}/{}", topic.name()),
            Key::Clock { fleet } => write!(f, "{ROOT}/{fleet}/clock"),
        }
    }
}

/// `shoal/<fleet>/*/<topic>`: one topic of every vehicle (what the shore subscribes to).
pub fn every_vehicle(fleet: &FleetId, topic: VehicleTopic) -> String {
    format!("{ROOT}/{fleet}/*/{}", topic.name())
}

/// `shoal/<fleet>/tank/*/<topic>`: one tank topic of every vehicle (what the tank subscribes to).
pub fn every_tank_vehicle(fleet: &FleetId, topic: TankTopic) -> String {
    format!("{ROOT}/{fleet}/{TANK}/*/{}", topic.name())
}

/// `shoal/<fleet>/**`: everything of a fleet (recorders, ACL rules).
pub fn whole_fleet(fleet: &FleetId) -> String {
    format!("{ROOT}/{fleet}/**")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids() -> (FleetId, VehicleId) {
        (FleetId::new("f1").unwrap(), VehicleId::new("auv1").unwrap())
    }

    #[test]
    fn every_key_prints_and_parses_back() {
        let (f, v) = ids();
        let mut keys: Vec<Key> = VehicleTopic::ALL
            .into_iter()
            .map(|t| Key::vehicle(&f, &v, t))
            .collect();
        keys.push(Key::tank(&f, &v, TankTopic::Sensors));
        keys.push(Key::tank(&f, &v, TankTopic::Thrust));
        keys.push(Key::shore(&f, ShoreTopic::Heartbeat));
        keys.push(Key::shore(&f, ShoreTopic::Alive));
        keys.push(Key::clock(&f));
        let printed: Vec<String> = keys.iter().map(Key::to_string).collect();
        assert_eq!(printed[0], "shoal/f1/auv1/state");
        assert_eq!(printed[4], "shoal/f1/auv1/cmd");
        assert_eq!(printed[6], "shoal/f1/tank/auv1/sensors");
        assert_eq!(printed[8], "shoal/f1/shore/heartbeat");
        assert_eq!(printed[10], "shoal/f1/clock");
        for (k, s) in keys.iter().zip(&printed) {
            assert_eq!(&Key::parse(s).unwrap(), k, "{s}");
        }
        assert_eq!(every_vehicle(&f, VehicleTopic::State), "shoal/f1/*/state");
        assert_eq!(
            every_tank_vehicle(&f, TankTopic::Thrust),
            "shoal/f1/tank/*/thrust"
        );
        assert_eq!(whole_fleet(&f), "shoal/f1/**");
    }

    #[test]
    fn bad_keys_name_the_problem() {
        for (key, why) in [
            ("", "does not start"),
            ("/shoal/f/v/state", "does not start"),
            ("zenoh/f/v/state", "does not start"),
            ("shoal/f/v/state/", "not a key"),
            ("shoal/f/v", "not a key"),
            ("shoal//v/state", "fleet id ``"),
            ("shoal/f/*/state", "vehicle id `*`"),
            ("shoal/f/v/teleport", "unknown vehicle topic `teleport`"),
            ("shoal/f/tank/v/fuel", "unknown tank topic"),
            ("shoal/f/shore/state", "unknown shore topic"),
            ("shoal/f/tank/shore/sensors", "reserved"),
            ("shoal/f/a/b/c/d", "chunks"),
            ("shoal/f@/v/state", "fleet id `f@`"),
        ] {
            let err = Key::parse(key).unwrap_err().to_string();
            assert!(err.contains(why), "{key:?}: {err}");
            assert!(err.contains(&format!("key `{key}`")), "{err}");
        }
    }

    #[test]
    fn senders_per_key_and_kind() {
        let (f, v) = ids();
        let path = Key::vehicle(&f, &v, VehicleTopic::Path);
        assert_eq!(path.sender_of(Kind::PathAssignment), Some("shore"));
        assert_eq!(path.sender_of(Kind::Ack), Some("auv1"));
        assert_eq!(path.sender_of(Kind::Command), None);
        let sensors = Key::tank(&f, &v, TankTopic::Sensors);
        assert_eq!(sensors.sender_of(Kind::SensorSample), Some("tank"));
        assert_eq!(
            Key::tank(&f, &v, TankTopic::Thrust).sender_of(Kind::ThrustCommand),
            Some("auv1")
        );
        assert_eq!(
            Key::vehicle(&f, &v, VehicleTopic::Alive).sender_of(Kind::VehicleState),
            None
        );
        // Every kind has a home.
        let all: Vec<Key> = VehicleTopic::ALL
            .into_iter()
            .map(|t| Key::vehicle(&f, &v, t))
            .chain([
                Key::tank(&f, &v, TankTopic::Sensors),
                Key::tank(&f, &v, TankTopic::Thrust),
                Key::shore(&f, ShoreTopic::Heartbeat),
                Key::clock(&f),
            ])
            .collect();
        for kind in Kind::ALL {
            assert!(all.iter().any(|k| k.sender_of(kind).is_some()), "{kind}");
        }
    }
}

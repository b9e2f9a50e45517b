// Shared by the integration tests (`mod common;`).
#![allow(dead_code)]

use shoal_msgs::*;

/// Decodes `bytes` as a message of `kind` and, on success, encodes it again.
pub fn decode_reencode(kind: Kind, bytes: &[u8]) -> Result<Vec<u8>, Error> {
    fn go<M: Message>(bytes: &[u8]) -> Result<Vec<u8>, Error> {
        let env = decode::<M>(bytes)?;
        encode(&env.header, &env.body)
    }
    match kind {
        Kind::VehicleState => go::<VehicleState>(bytes),
        Kind::Telemetry => go::<Telemetry>(bytes),
        Kind::SensorSample => go::<SensorSample>(bytes),
        Kind::ThrustCommand => go::<ThrustCommand>(bytes),
        Kind::Clock => go::<Clock>(bytes),
        Kind::PathAssignment => go::<PathAssignment>(bytes),
        Kind::Command => go::<Command>(bytes),
        Kind::Heartbeat => go::<Heartbeat>(bytes),
        Kind::Ack => go::<Ack>(bytes),
        Kind::FailsafeTransition => go::<FailsafeTransition>(bytes),
    }
}

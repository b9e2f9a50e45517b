//! The control report: what the control law asked for at a tick, sent as the Zenoh
//! attachment of the agent's `thrust` sample.
//!
//! The tank drives the actuators from the [`shoal_msgs::ThrustCommand`] alone. An experiment
//! also measures control effort ∫u² dt, chattering Σ|u_{k+1} − u_k| and saturation time on the
//! wrench the law *requested*, and records the pose the law *estimated* — things only the agent
//! knows. They travel beside the command, in the attachment, so that the wire message stays
//! what a thruster driver needs and a client that ignores attachments loses nothing.
//!
//! Encoding: one JSON object (`serde_json`, shortest round-trip floats, parsed bit-exactly),
//! e.g. `{"wrench_body":[0.0,0.0,12.5,0.0,0.0,-0.8],"achieved_body":[...],"saturated":[false,...],
//! "estimate":[...],"rate":[...],"fault":null}`. SI units, body frame (X, Y, Z, K, M, N) for the
//! wrenches, η = (x, y, z, φ, θ, ψ) for `estimate` and η̇ for `rate`.

use serde::{Deserialize, Serialize};

/// Longest `fault` text accepted, bytes.
pub const MAX_FAULT_LEN: usize = 1024;

/// See the module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlReport {
    /// The body wrench the law asked for, N and N·m.
    pub wrench_body: [f64; 6],
    /// The body wrench the allocated thrusts give (= `wrench_body` for an ideal actuator).
    pub achieved_body: [f64; 6],
    /// Per wrench component: cut by the law's limits or by a saturated thruster serving it.
    pub saturated: [bool; 6],
    /// The pose η the law used (sensor readings held between samples), SI.
    pub estimate: [f64; 6],
    /// The rates η̇ the law used (measured or estimated), SI.
    pub rate: [f64; 6],
    /// Why the controller gave up, if it did (it then commands zero thrust for good).
    pub fault: Option<String>,
}

impl ControlReport {
    pub fn encode(&self) -> Vec<u8> {
        // Serialising plain arrays, bools and a string cannot fail.
        serde_json::to_vec(self).unwrap_or_default()
    }

    /// Decodes and checks a report; the error says what is wrong.
    pub fn decode(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() > 8 * 1024 {
            return Err(format!(
                "control report of {} bytes is too large",
                bytes.len()
            ));
        }
        let r: Self = serde_json::from_slice(bytes).map_err(|e| format!("control report: {e}"))?;
        for (name, v) in [
            ("wrench_body", &r.wrench_body),
            ("achieved_body", &r.achieved_body),
            ("estimate", &r.estimate),
            ("rate", &r.rate),
        ] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(format!("control report: {name}[{i}] is not finite"));
            }
        }
        if r.fault.as_ref().is_some_and(|f| f.len() > MAX_FAULT_LEN) {
            return Err("control report: fault text is too long".into());
        }
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_bit_exact() {
        let r = ControlReport {
            wrench_body: [0.1 + 0.2, -0.0, 1e-300, 12.5, f64::MAX, f64::MIN_POSITIVE],
            achieved_body: [1.0 / 3.0; 6],
            saturated: [true, false, true, false, false, true],
            estimate: [std::f64::consts::PI, 2.0, -7.25e-12, 0.0, 0.0, 0.0],
            rate: [0.0; 6],
            fault: Some("controller fault at t = 1.00 s: x".into()),
        };
        let back = ControlReport::decode(&r.encode()).unwrap();
        for (a, b) in r.wrench_body.iter().zip(&back.wrench_body) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert_eq!(back, r);
    }

    #[test]
    fn refuses_bad_reports() {
        assert!(ControlReport::decode(b"{}").is_err());
        assert!(ControlReport::decode(b"not json").is_err());
        let mut text = String::from_utf8(
            ControlReport {
                wrench_body: [0.0; 6],
                achieved_body: [0.0; 6],
                saturated: [false; 6],
                estimate: [0.0; 6],
                rate: [0.0; 6],
                fault: None,
            }
            .encode(),
        )
        .unwrap();
        text = text.replacen("\"fault\":null", "\"fault\":null,\"x\":1", 1);
        let err = ControlReport::decode(text.as_bytes()).unwrap_err();
        assert!(err.contains('x'), "{err}");
    }
}

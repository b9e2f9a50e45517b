//! The control report: what the control law asked for at a tick, sent as the Zenoh
//! attachment of the agent's `thrust` sample.
//!
//! The tank drives the actuators from the [`shoal_msgs::ThrustCommand`] alone. An experiment
//! also measures control effort ∫u² dt, chattering Σ|u_{k+1} − u_k| and saturation time on the
//! wrench the law *requested*, and records the pose the law *estimated* — things only the agent
//! knows. They travel beside the command, in the attachment, so that the wire message stays
//! what a thruster driver needs and a client that ignores attachments loses nothing.
//!
//! Encoding: a fixed little-endian layout (docs/protocol.md §10.4), not JSON like the payloads.
//! Every number travels as its 8 bytes, so it arrives bit for bit; and the tank decodes 16 or
//! more of these a tick on the lockstep path, where a JSON report (24 floats) cost about a
//! tenth of the in-process fleet's Zenoh thread (docs/performance.md, "2026-12-18, evening").
//!
//! | bytes | content |
//! |---|---|
//! | 0 | layout version, `1` |
//! | 1 | flags: bit i (0–5) = `saturated[i]`, bit 6 = a `fault` text follows; bit 7 is zero |
//! | 2–193 | 24 × f64, little-endian: `wrench_body`, `achieved_body`, `estimate`, `rate` |
//! | 194– | the `fault` text, UTF-8 (only with bit 6; at most [`MAX_FAULT_LEN`] bytes) |
//!
//! SI units, body frame (X, Y, Z, K, M, N) for the wrenches, η = (x, y, z, φ, θ, ψ) for
//! `estimate` and η̇ for `rate`.

/// Longest `fault` text accepted, bytes.
pub const MAX_FAULT_LEN: usize = 1024;

/// The layout version in byte 0 (module docs).
pub const REPORT_LAYOUT: u8 = 1;

/// Bytes before the fault text: version, flags, 24 floats.
const FIXED_LEN: usize = 2 + 24 * 8;
const FAULT_FLAG: u8 = 1 << 6;
/// The arrays in the order of the layout.
const ARRAYS: [&str; 4] = ["wrench_body", "achieved_body", "estimate", "rate"];

/// See the module docs.
#[derive(Debug, Clone, PartialEq)]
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
    /// The report in the layout of the module docs.
    pub fn encode(&self) -> Vec<u8> {
        let fault = self.fault.as_deref();
        let mut out = Vec::with_capacity(FIXED_LEN + fault.map_or(0, str::len));
        let mut flags = 0u8;
        for (i, &s) in self.saturated.iter().enumerate() {
            flags |= u8::from(s) << i;
        }
        if fault.is_some() {
            flags |= FAULT_FLAG;
        }
        out.extend_from_slice(&[REPORT_LAYOUT, flags]);
        for a in self.arrays() {
            for x in a {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        if let Some(f) = fault {
            out.extend_from_slice(f.as_bytes());
        }
        out
    }

    fn arrays(&self) -> [&[f64; 6]; 4] {
        [
            &self.wrench_body,
            &self.achieved_body,
            &self.estimate,
            &self.rate,
        ]
    }

    /// Decodes and checks a report; the error says what is wrong.
    pub fn decode(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < FIXED_LEN {
            return Err(format!(
                "control report of {} bytes is shorter than its {FIXED_LEN}-byte layout",
                bytes.len()
            ));
        }
        if bytes[0] != REPORT_LAYOUT {
            return Err(format!(
                "control report layout {} (this build reads {REPORT_LAYOUT})",
                bytes[0]
            ));
        }
        let flags = bytes[1];
        if flags & 0x80 != 0 {
            return Err("control report: flag bit 7 is set".into());
        }
        let mut floats = bytes[2..FIXED_LEN].chunks_exact(8).map(|c| {
            // chunks_exact(8) gives 8-byte slices.
            f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))
        });
        let mut arrays = [[0.0; 6]; 4];
        for (name, a) in ARRAYS.iter().zip(&mut arrays) {
            for (i, x) in a.iter_mut().enumerate() {
                *x = floats.next().unwrap_or(f64::NAN);
                if !x.is_finite() {
                    return Err(format!("control report: {name}[{i}] is not finite"));
                }
            }
        }
        let text = &bytes[FIXED_LEN..];
        let fault = if flags & FAULT_FLAG != 0 {
            if text.len() > MAX_FAULT_LEN {
                return Err(format!(
                    "control report: fault text of {} bytes is longer than {MAX_FAULT_LEN}",
                    text.len()
                ));
            }
            let f = std::str::from_utf8(text)
                .map_err(|e| format!("control report: fault text is not UTF-8: {e}"))?;
            Some(f.to_owned())
        } else if !text.is_empty() {
            return Err(format!(
                "control report: {} bytes after the layout without the fault flag",
                text.len()
            ));
        } else {
            None
        };
        let [wrench_body, achieved_body, estimate, rate] = arrays;
        Ok(Self {
            wrench_body,
            achieved_body,
            saturated: std::array::from_fn(|i| flags & (1 << i) != 0),
            estimate,
            rate,
            fault,
        })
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

    fn zero() -> ControlReport {
        ControlReport {
            wrench_body: [0.0; 6],
            achieved_body: [0.0; 6],
            saturated: [false; 6],
            estimate: [0.0; 6],
            rate: [0.0; 6],
            fault: None,
        }
    }

    #[test]
    fn the_layout_is_the_documented_one() {
        let mut r = zero();
        r.saturated = [false, true, false, false, false, true];
        r.achieved_body[0] = 1.5;
        let b = r.encode();
        assert_eq!(b.len(), 194);
        assert_eq!(b[0], 1);
        assert_eq!(b[1], 0b0010_0010);
        // achieved_body[0] is the 7th float.
        assert_eq!(&b[2 + 6 * 8..2 + 7 * 8], &1.5f64.to_le_bytes());
        r.fault = Some(String::new());
        let b = r.encode();
        assert_eq!((b.len(), b[1]), (194, 0b0110_0010));
        assert_eq!(
            ControlReport::decode(&b).unwrap().fault.as_deref(),
            Some("")
        );
    }

    #[test]
    fn refuses_bad_reports() {
        let good = zero().encode();
        let err = |b: &[u8]| ControlReport::decode(b).unwrap_err();
        assert!(err(b"{}").contains("shorter"), "{}", err(b"{}"));
        let mut b = good.clone();
        b[0] = 2;
        assert!(err(&b).contains("layout 2"), "{}", err(&b));
        let mut b = good.clone();
        b[1] = 0x80;
        assert!(err(&b).contains("bit 7"), "{}", err(&b));
        // estimate[2] is float 6 + 6 + 2.
        let mut b = good.clone();
        b[2 + 14 * 8..2 + 15 * 8].copy_from_slice(&f64::NAN.to_le_bytes());
        assert!(err(&b).contains("estimate[2] is not finite"), "{}", err(&b));
        let mut b = good.clone();
        b.push(b'x');
        assert!(err(&b).contains("without the fault flag"), "{}", err(&b));
        let mut b = good.clone();
        b[1] = FAULT_FLAG;
        b.extend_from_slice(&[0xff, 0xfe]);
        assert!(err(&b).contains("UTF-8"), "{}", err(&b));
        let mut b = good;
        b[1] = FAULT_FLAG;
        b.extend(std::iter::repeat_n(b'a', MAX_FAULT_LEN + 1));
        assert!(err(&b).contains("longer"), "{}", err(&b));
    }
}

//! The encoding is readable by a stock decoder: Python's standard-library `json` reads every
//! message and writes it back, and what it writes decodes to the same bits. (CPython prints a
//! float as the shortest repr that reads back exactly, like serde_json, so f64 survives a
//! Python client bit for bit.)

use std::io::Write;
use std::process::{Command, Stdio};

use shoal_msgs::*;

const SCRIPT: &str = r#"
import json, sys
for line in sys.stdin:
    msg = json.loads(line)
    assert msg["v"] == 1 and isinstance(msg["body"], dict), msg
    print(json.dumps(msg, separators=(",", ":"), allow_nan=False))
"#;

/// xorshift64*: a fixed-seed source of arbitrary bit patterns without a dependency.
struct Bits(u64);
impl Bits {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn finite(&mut self) -> f64 {
        loop {
            let x = f64::from_bits(self.next());
            if x.is_finite() {
                return x;
            }
        }
    }
}

#[test]
fn python_json_reads_and_writes_every_message_bit_exactly() {
    let mut inputs: Vec<(Kind, Vec<u8>)> = examples::all()
        .into_iter()
        .map(|e| (e.kind, e.bytes))
        .collect();
    let mut bits = Bits(0x05EE_D0F5_A0A1);
    let awkward = [
        5e-324,
        -0.0,
        1e16,
        0.1 + 0.2,
        f64::MAX,
        f64::MIN_POSITIVE,
        2.0f64.powi(53) + 2.0,
    ];
    for i in 0..400 {
        let mut s = examples::sensor_sample();
        let mut x = || {
            if i < awkward.len() {
                awkward[i]
            } else {
                bits.finite()
            }
        };
        s.t_s = x();
        s.depth_m = Some(x());
        s.yaw_rad = Some(x());
        s.position_ned_m = Some([x(), x(), x()]);
        let h = Header {
            sender: NodeId::tank(),
            boot: 9,
            seq: i as u64 + 1,
            t_s: x(),
        };
        inputs.push((Kind::SensorSample, encode(&h, &s).unwrap()));
    }

    let mut child = Command::new("python3")
        .args(["-c", SCRIPT])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 must be installed for this test (CPython 3 with its standard library)");
    let mut stdin = child.stdin.take().unwrap();
    let payload: Vec<u8> = inputs
        .iter()
        .flat_map(|(_, b)| b.iter().copied().chain([b'\n']))
        .collect();
    let writer = std::thread::spawn(move || stdin.write_all(&payload));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(
        out.status.success(),
        "python3 failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&[u8]> = out
        .stdout
        .split(|b| *b == b'\n')
        .filter(|l| !l.is_empty())
        .collect();
    assert_eq!(lines.len(), inputs.len());
    for ((kind, original), from_python) in inputs.iter().zip(lines) {
        let again = crate::common::decode_reencode(*kind, from_python)
            .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(from_python)));
        assert_eq!(
            String::from_utf8_lossy(&again),
            String::from_utf8_lossy(original),
            "python wrote {}",
            String::from_utf8_lossy(from_python)
        );
    }
}

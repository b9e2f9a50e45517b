//! Decoding never panics, whatever arrives: random bytes, mutated valid messages, and
//! structured garbage (deep nesting, huge numbers, wrong types, oversized payloads). Anything
//! that does decode is a valid message (it encodes again).

use proptest::prelude::*;
use shoal_msgs::examples;
use shoal_msgs::*;

fn any_kind() -> impl Strategy<Value = Kind> {
    proptest::sample::select(Kind::ALL.to_vec())
}

/// Decoding either fails with an error or yields a message that encodes again.
fn check(kind: Kind, bytes: &[u8]) -> Result<(), TestCaseError> {
    match crate::common::decode_reencode(kind, bytes) {
        Ok(_) => Ok(()),
        // Everything that decodes must encode; an encode error after a decode is a bug.
        Err(Error::NonFinite { .. } | Error::TooLarge { .. }) if decodes(kind, bytes) => {
            Err(TestCaseError::fail(format!(
                "decoded but could not re-encode: {:?}",
                String::from_utf8_lossy(bytes)
            )))
        }
        Err(_) => Ok(()),
    }
}

fn decodes(kind: Kind, bytes: &[u8]) -> bool {
    fn go<M: Message>(b: &[u8]) -> bool {
        decode::<M>(b).is_ok()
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

#[derive(Debug, Clone)]
enum Mutation {
    Flip(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    Truncate(usize),
    Duplicate(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let snippet = prop_oneof![
        proptest::collection::vec(any::<u8>(), 1..8),
        proptest::sample::select(vec![
            b"null".to_vec(),
            b"1e400".to_vec(),
            b"-1e400".to_vec(),
            b"NaN".to_vec(),
            b"Infinity".to_vec(),
            b"\"".to_vec(),
            b"{".to_vec(),
            b"}".to_vec(),
            b"[".to_vec(),
            b"]".to_vec(),
            b",".to_vec(),
            b":".to_vec(),
            b"\"x\":1,".to_vec(),
            b"99999999999999999999999".to_vec(),
            b"-0".to_vec(),
            b"\\u0000".to_vec(),
            b"\xff\xfe".to_vec(),
            b"[[[[[[[[".to_vec(),
            b"true".to_vec(),
        ]),
    ];
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Flip(i, b)),
        (any::<usize>(), snippet).prop_map(|(i, s)| Mutation::Insert(i, s)),
        (any::<usize>(), 1usize..16).prop_map(|(i, n)| Mutation::Delete(i, n)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), 1usize..32).prop_map(|(i, n)| Mutation::Duplicate(i, n)),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let len = bytes.len().max(1);
    match m {
        Mutation::Flip(i, b) => {
            if !bytes.is_empty() {
                let i = i % bytes.len();
                bytes[i] ^= b | 1;
            }
        }
        Mutation::Insert(i, s) => {
            let i = i % (bytes.len() + 1);
            bytes.splice(i..i, s.iter().copied());
        }
        Mutation::Delete(i, n) => {
            let i = i % len;
            let end = (i + n).min(bytes.len());
            if i < end {
                bytes.drain(i..end);
            }
        }
        Mutation::Truncate(i) => bytes.truncate(i % len),
        Mutation::Duplicate(i, n) => {
            let i = i % len;
            let end = (i + n).min(bytes.len());
            if i < end {
                let copy = bytes[i..end].to_vec();
                bytes.splice(end..end, copy);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(kind in any_kind(), bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        check(kind, &bytes)?;
    }

    #[test]
    fn mutated_messages_never_panic(
        which in 0usize..64,
        as_kind in prop_oneof![Just(None), any_kind().prop_map(Some)],
        mutations in proptest::collection::vec(mutation(), 1..6),
    ) {
        let all = examples::all();
        let e = &all[which % all.len()];
        let mut bytes = e.bytes.clone();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        check(as_kind.unwrap_or(e.kind), &bytes)?;
    }

    #[test]
    fn random_keys_never_panic(key in "[a-z0-9/*$#?@ ]{0,40}", payload in proptest::collection::vec(any::<u8>(), 0..64)) {
        let _ = Key::parse(&key);
        let mut inbox = Inbox::new(examples::fleet()).with_freshness(Freshness::default());
        let _ = inbox.receive::<Command>(&key, &payload, 0.0);
        let _ = inbox.receive::<SensorSample>(&format!("shoal/tank1/{key}"), &payload, f64::NAN);
    }

    /// Every example with one field's value replaced by a value of another JSON type: an error, or a valid message.
    #[test]
    fn wrong_types_never_panic(which in 0usize..64, field in 0usize..64, replacement in prop_oneof![
        Just("null"), Just("\"text\""), Just("[]"), Just("{}"), Just("true"), Just("-1"), Just("1.5"), Just("1e308"),
    ]) {
        let all = examples::all();
        let e = &all[which % all.len()];
        let mut value: serde_json::Value = serde_json::from_slice(&e.bytes).unwrap();
        let mut leaves = Vec::new();
        collect_leaves(&value, String::new(), &mut leaves);
        let path = &leaves[field % leaves.len()];
        *value.pointer_mut(path).unwrap() = serde_json::from_str(replacement).unwrap();
        check(e.kind, &serde_json::to_vec(&value).unwrap())?;
    }
}

fn collect_leaves(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(m) => m
            .iter()
            .for_each(|(k, v)| collect_leaves(v, format!("{at}/{k}"), out)),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, v)| collect_leaves(v, format!("{at}/{i}"), out)),
        _ => out.push(at),
    }
}

fn wrap(body: &str) -> Vec<u8> {
    format!(r#"{{"v":1,"kind":"path_assignment","sender":"shore","seq":1,"t_s":0,"body":{body}}}"#)
        .into_bytes()
}

#[test]
fn structured_garbage_is_refused_with_an_error() {
    let deep_array = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    let deep_object = format!("{}1{}", r#"{"a":"#.repeat(50_000), "}".repeat(50_000));
    let many_knots = format!(
        r#"{{"mission_id":"m","start_epoch_s":0,"duration_s":10,"axes":{{"z":{{"kind":"piecewise-linear","knots":[{}]}}}}}}"#,
        (0..5000)
            .map(|i| format!("[{i},1]"))
            .collect::<Vec<_>>()
            .join(",")
    );
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (deep_array.clone().into_bytes(), "malformed"),
        (wrap(&deep_array), "malformed"),
        (wrap(&deep_object), "malformed"),
        (br#"{"v":1,"kind":"path_assignment","sender":"shore","seq":123456789012345678901234567890,"t_s":0,"body":{}}"#.to_vec(), "malformed"),
        (br#"{"v":1,"kind":"path_assignment","sender":"shore","seq":-1,"t_s":0,"body":{}}"#.to_vec(), "malformed"),
        (br#"{"v":1,"kind":"path_assignment","sender":"shore","seq":1,"t_s":1e999999,"body":{}}"#.to_vec(), "malformed"),
        (br#"{"v":1.5,"kind":"path_assignment","sender":"shore","seq":1,"t_s":0,"body":{}}"#.to_vec(), "malformed"),
        (br#"{"v":18446744073709551616,"kind":"x"}"#.to_vec(), "malformed"),
        (br#"{"v":4294967297,"kind":"path_assignment"}"#.to_vec(), "version 4294967297"),
        (wrap(r#"{"mission_id":"m","start_epoch_s":0,"duration_s":10,"axes":{"z":{"kind":"sine","offset":1e308,"amplitude":1e308,"period_s":1}}}"#), "unbounded"),
        (wrap(r#"{"mission_id":"m","start_epoch_s":0,"duration_s":1e300,"axes":{"z":{"kind":"constant","value":1}}}"#), "duration_s"),
        (wrap(r#"{"mission_id":"m","start_epoch_s":0,"duration_s":10,"axes":{}}"#), "at least one axis"),
        (wrap(r#"{"mission_id":"m","mission_id":"n","start_epoch_s":0,"duration_s":10,"axes":{}}"#), "duplicate field"),
        (wrap(r#"{"mission_id":"m/1","start_epoch_s":0,"duration_s":10,"axes":{}}"#), "m/1"),
        (wrap(r#"{"mission_id":"m","start_epoch_s":"0","duration_s":10,"axes":{}}"#), "invalid type"),
        (wrap(r#"[]"#), "invalid"),
        (wrap(&many_knots), "at most 4096"),
        (b"".to_vec(), "EOF"),
        (b"\xef\xbb\xbf{}".to_vec(), "malformed"),
        (vec![b'"'; MAX_PAYLOAD_BYTES + 1], "exceeds"),
        (br#"{"v":1,"kind":"path_assignment","sender":"shore","seq":1,"t_s":0,"body":{"mission_id":"m","start_epoch_s":0,"duration_s":10,"axes":{"z":{"kind":"constant","value":1}}}}  x"#.to_vec(), "trailing"),
    ];
    for (bytes, want) in cases {
        let err = decode::<PathAssignment>(&bytes)
            .expect_err(&String::from_utf8_lossy(&bytes[..bytes.len().min(200)]));
        let text = err.to_string();
        assert!(text.contains(want), "{want:?} not in {text}");
    }
}

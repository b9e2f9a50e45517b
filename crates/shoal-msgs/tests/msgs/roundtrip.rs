//! f64 round-trips bit-exactly through the encoding (bit-identical lockstep over Zenoh depends
//! on it), and non-finite numbers are refused with the field named.

use proptest::prelude::*;
use shoal_msgs::*;

/// Every finite f64, weighted towards the awkward ones.
fn finite_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        // Uniform over bit patterns: every exponent, subnormals included.
        any::<u64>().prop_map(f64::from_bits),
        any::<f64>(),
        (0u64..(1 << 52)).prop_map(f64::from_bits), // positive subnormals
        (0u64..(1 << 52)).prop_map(|b| -f64::from_bits(b)),
        Just(-0.0),
        Just(0.0),
        Just(f64::MAX),
        Just(f64::MIN),
        Just(f64::MIN_POSITIVE),
        Just(f64::EPSILON),
        Just(0.1 + 0.2),
        Just(1e16),
        Just(9007199254740993.0),
        -1e3..1e3f64,
    ]
    .prop_filter("finite", |x| x.is_finite())
}

fn header(seq: u64, t_s: f64) -> Header {
    Header {
        sender: NodeId::tank(),
        boot: 3,
        seq,
        t_s,
    }
}

fn bits(xs: &[f64]) -> Vec<u64> {
    xs.iter().map(|x| x.to_bits()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn sensor_sample_is_bit_exact(
        xs in proptest::collection::vec(finite_f64(), 16),
        tick in any::<u64>(),
        seq in any::<u64>(),
        present in any::<u16>(),
    ) {
        let opt = |i: usize| (present >> i & 1 == 1).then_some(xs[i]);
        let s = SensorSample {
            tick,
            t_s: xs[0],
            depth_m: opt(1),
            roll_rad: opt(2),
            pitch_rad: opt(3),
            yaw_rad: opt(4),
            roll_rate_rad_s: opt(5),
            pitch_rate_rad_s: opt(6),
            yaw_rate_rad_s: opt(7),
            position_ned_m: (present >> 8 & 1 == 1).then_some([xs[8], xs[9], xs[10]]),
            velocity_body_m_s: (present >> 11 & 1 == 1).then_some([xs[11], xs[12], xs[13]]),
        };
        let bytes = encode(&header(seq, xs[15]), &s).unwrap();
        let env = decode::<SensorSample>(&bytes).unwrap();
        let flat = |s: &SensorSample| {
            let mut v = vec![s.t_s];
            for o in [s.depth_m, s.roll_rad, s.pitch_rad, s.yaw_rad, s.roll_rate_rad_s, s.pitch_rate_rad_s, s.yaw_rate_rad_s] {
                v.extend(o);
            }
            v.extend(s.position_ned_m.into_iter().flatten());
            v.extend(s.velocity_body_m_s.into_iter().flatten());
            v
        };
        prop_assert_eq!(bits(&flat(&env.body)), bits(&flat(&s)));
        prop_assert_eq!(env.header.t_s.to_bits(), xs[15].to_bits());
        prop_assert_eq!((env.header.seq, env.body.tick), (seq, tick));
        // The encoding is canonical: encoding what was decoded gives the same bytes.
        prop_assert_eq!(encode(&env.header, &env.body).unwrap(), bytes);
    }

    #[test]
    fn thrust_command_is_bit_exact(thrust in proptest::collection::vec(finite_f64(), 1..=MAX_THRUSTERS), t in finite_f64()) {
        let c = ThrustCommand { tick: 7, t_s: t, actuation: Actuation::ThrustN(thrust.clone()) };
        let env = decode::<ThrustCommand>(&encode(&header(1, t), &c).unwrap()).unwrap();
        let Actuation::ThrustN(back) = &env.body.actuation else { panic!("{:?}", env.body) };
        prop_assert_eq!(bits(back), bits(&thrust));
        prop_assert_eq!(env.body.t_s.to_bits(), t.to_bits());
    }

    #[test]
    fn path_knots_are_bit_exact(values in proptest::collection::vec(finite_f64(), 1..50)) {
        // Knot times strictly increasing and moderate so that the path is valid.
        let knots: Vec<[f64; 2]> = values.iter().enumerate().map(|(i, v)| [i as f64 * 0.5, v.clamp(-1e100, 1e100)]).collect();
        let p = PathAssignment {
            mission_id: MissionId::new("m").unwrap(),
            start_epoch_s: 0.0,
            duration_s: 10.0,
            axes: PathAxes { z: Some(Reference::PiecewiseLinear { knots: knots.clone() }), ..PathAxes::default() },
        };
        let env = decode::<PathAssignment>(&encode(&header(1, 0.0), &p).unwrap()).unwrap();
        let Some(Reference::PiecewiseLinear { knots: back }) = &env.body.axes.z else { panic!() };
        let flat = |k: &[[f64; 2]]| k.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(flat(back), flat(&knots));
    }

    #[test]
    fn non_finite_is_refused_at_encode_naming_the_field(
        which in 0usize..4,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY), Just(-f64::NAN)],
    ) {
        let mut s = shoal_msgs::examples::sensor_sample();
        let mut h = header(1, 0.0);
        let field = match which {
            0 => { h.t_s = bad; "t_s" }
            1 => { s.depth_m = Some(bad); "body.depth_m" }
            2 => { s.position_ned_m = Some([0.0, bad, 0.0]); "body.position_ned_m[1]" }
            _ => { s.t_s = bad; "body.t_s" }
        };
        let err = encode(&h, &s).unwrap_err();
        let is_non_finite = matches!(&err, Error::NonFinite { field: f, kind: Kind::SensorSample, .. } if f == field);
        prop_assert!(is_non_finite, "{}", err);
    }
}

#[test]
fn awkward_values_print_as_expected() {
    let c = ThrustCommand {
        tick: 0,
        t_s: -0.0,
        actuation: Actuation::ThrustN(vec![5e-324, -0.0, 1e16, 0.1 + 0.2, f64::MAX]),
    };
    let bytes = encode(&header(1, 0.0), &c).unwrap();
    let text = std::str::from_utf8(&bytes).unwrap();
    assert!(
        text.contains(r#""t_s":-0.0,"actuation":{"thrust_n":[5e-324,-0.0,1e+16,0.30000000000000004,1.7976931348623157e+308]}"#),
        "{text}"
    );
    let back = decode::<ThrustCommand>(&bytes).unwrap();
    assert!(back.body.t_s.is_sign_negative());
}

#[test]
fn every_example_round_trips_canonically() {
    for e in shoal_msgs::examples::all() {
        let again = crate::common::decode_reencode(e.kind, &e.bytes)
            .unwrap_or_else(|err| panic!("{}: {err}", e.name));
        assert_eq!(again, e.bytes, "{}", e.name);
        assert!(e.key.sender_of(e.kind).is_some(), "{} on {}", e.name, e.key);
    }
}

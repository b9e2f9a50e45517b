//! Cost of the JSON encoding on the lockstep hot path: one sensor sample (tank → agent) and one
//! thrust command (agent → tank) per vehicle per tick. Results in docs/protocol.md.
//!
//! cargo bench -p shoal-msgs --bench codec

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use shoal_msgs::examples;
use shoal_msgs::*;

fn header() -> Header {
    Header {
        sender: NodeId::tank(),
        boot: 4_503_599_627_370_495,
        seq: 43,
        t_s: 7.56,
    }
}

fn codec(c: &mut Criterion) {
    let sample = examples::sensor_sample();
    let mut full = sample;
    full.position_ned_m = Some([0.4172, -1.2093, 1.9731]);
    full.velocity_body_m_s = Some([0.0132, -0.0021, 0.1512]);
    full.roll_rate_rad_s = Some(0.0011);
    full.pitch_rate_rad_s = Some(-0.0007);
    let thrust = ThrustCommand {
        tick: 42,
        t_s: 7.56,
        actuation: Actuation::ThrustN(vec![
            3.2511, 3.2489, -1.5032, 1.4977, 0.0123, -0.7764, 2.0001, -2.0044,
        ]),
    };
    let h = header();
    let mut buf = Vec::with_capacity(512);

    for (name, s) in [("sensor_sample", sample), ("sensor_sample_full", full)] {
        let bytes = encode(&h, &s).unwrap();
        c.bench_function(&format!("{name}/encode ({} B)", bytes.len()), |b| {
            b.iter(|| {
                buf.clear();
                encode_into(&mut buf, black_box(&h), black_box(&s)).unwrap();
            })
        });
        c.bench_function(&format!("{name}/decode"), |b| {
            b.iter(|| decode::<SensorSample>(black_box(&bytes)).unwrap())
        });
        c.bench_function(&format!("{name}/encode+decode"), |b| {
            b.iter(|| {
                buf.clear();
                encode_into(&mut buf, black_box(&h), black_box(&s)).unwrap();
                decode::<SensorSample>(black_box(&buf)).unwrap()
            })
        });
    }

    let bytes = encode(&h, &thrust).unwrap();
    c.bench_function(
        &format!("thrust_command_8/encode ({} B)", bytes.len()),
        |b| {
            b.iter(|| {
                buf.clear();
                encode_into(&mut buf, black_box(&h), black_box(&thrust)).unwrap();
            })
        },
    );
    c.bench_function("thrust_command_8/decode", |b| {
        b.iter(|| decode::<ThrustCommand>(black_box(&bytes)).unwrap())
    });
    c.bench_function("thrust_command_8/encode+decode", |b| {
        b.iter(|| {
            buf.clear();
            encode_into(&mut buf, black_box(&h), black_box(&thrust)).unwrap();
            decode::<ThrustCommand>(black_box(&buf)).unwrap()
        })
    });

    // The attachment of every thrust command: its own layout, not JSON (report.rs).
    let report = ControlReport {
        wrench_body: [0.1 + 0.2, -3.25, 12.5, 0.0, 0.0125, -0.8],
        achieved_body: [0.3, -3.25, 12.0, 0.0, 0.0125, -0.8],
        saturated: [false, false, true, false, false, false],
        estimate: [0.4172, -1.2093, 1.9731, 0.001, -0.002, 1.745],
        rate: [0.0132, -0.0021, 0.1512, 0.0011, -0.0007, 0.0003],
        fault: None,
    };
    let bytes = report.encode();
    c.bench_function(&format!("control_report/encode ({} B)", bytes.len()), |b| {
        b.iter(|| black_box(&report).encode())
    });
    c.bench_function("control_report/decode", |b| {
        b.iter(|| ControlReport::decode(black_box(&bytes)).unwrap())
    });

    // The full receive path of the agent: key parse, decode, sender, freshness and sequence checks.
    let key = Key::tank(&examples::fleet(), &examples::vehicle(), TankTopic::Sensors).to_string();
    let mut seq = Sequencer::new(NodeId::tank());
    let mut inbox = Inbox::new(examples::fleet())
        .with_roster([examples::vehicle()])
        .with_freshness(Freshness::default());
    c.bench_function("sensor_sample/encode+inbox.receive", |b| {
        b.iter(|| {
            buf.clear();
            encode_into(&mut buf, &seq.next(7.56), black_box(&sample)).unwrap();
            inbox
                .receive::<SensorSample>(black_box(&key), &buf, 7.56)
                .unwrap()
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = codec
}
criterion_main!(benches);

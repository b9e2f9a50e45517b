//! Planning and deconfliction of `scenarios/missions/survey-fifty.toml`: fifty vehicles splitting
//! a 600 m × 1500 m lawnmower survey, an hour each (≈ 3640 s, 3643 knots per axis).
//!
//! * `plan/parse_and_plan_50`: the file read into a `Plan` — the survey split, every route
//!   sampled into splines, every path measured (kinematics) and checked against its limits.
//! * `plan/deconflict_50`: `deconflict` as the shore calls it at the start of the mission
//!   (`time-shift`, 0.1 s samples over 3670 s, 1225 pairs): the windowed sweep.
//! * `plan/separations_50`: every pair's closest approach (what `shoal plan` prints).
//! * `plan/windowed_10` and `plan/brute_force_10`: the first ten vehicles (45 pairs), the
//!   windowed check against comparing every pair at every sample — the same answer (a unit
//!   test checks it), and their ratio the gain of the windows.
//!
//! Run: `cargo bench -p shoal-shore --bench plan -- --warm-up-time 1 --measurement-time 3`.
//! Numbers: docs/performance.md, "Mission planning and deconfliction".

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use shoal_shore::Plan;
use shoal_shore::deconflict::{self, Settings, Track};

fn mission_file() -> (String, std::path::PathBuf) {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/missions/survey-fifty.toml");
    let text = std::fs::read_to_string(&path).expect("the benchmark's mission file");
    (text, path)
}

fn bench(c: &mut Criterion) {
    let (text, path) = mission_file();
    let plan = Plan::parse(&text, &path).expect("survey-fifty plans");
    assert!(plan.refusals.is_empty(), "{:?}", plan.refusals);
    let m = &plan.mission;
    let tracks: Vec<Track> = m.vehicles.iter().map(Track::from).collect();
    let settings = Settings::from(&m.deconfliction);
    let shifts = deconflict::deconflict(&tracks, &settings).expect("survey-fifty is clear");
    let ten = &tracks[..10];
    let zeros = vec![0.0; 10];
    assert_eq!(
        deconflict::conflicts(ten, &zeros, &settings),
        deconflict::conflicts_brute_force(ten, &zeros, &settings)
    );

    let mut g = c.benchmark_group("plan");
    g.sample_size(10);
    g.bench_function("parse_and_plan_50", |b| {
        b.iter(|| Plan::parse(black_box(&text), &path).map(|p| p.mission.vehicles.len()))
    });
    g.bench_function("deconflict_50", |b| {
        b.iter(|| deconflict::deconflict(black_box(&tracks), &settings))
    });
    g.bench_function("separations_50", |b| {
        b.iter(|| deconflict::separations(black_box(&tracks), &shifts, &settings).len())
    });
    g.bench_function("windowed_10", |b| {
        b.iter(|| deconflict::conflicts(black_box(ten), &zeros, &settings).len())
    });
    g.bench_function("brute_force_10", |b| {
        b.iter(|| deconflict::conflicts_brute_force(black_box(ten), &zeros, &settings).len())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

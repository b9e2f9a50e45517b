//! Deconfliction: no two hulls of a mission closer than a safety distance. A pure function of
//! the planned paths.
//!
//! Every vehicle's planned position at fleet time t (t = 0 at the common start epoch, shift
//! s_i ≥ 0 for vehicle i) is p_i(t) = x_d(clamp(t − s_i, 0, T_i)): before its start a vehicle
//! holds x_d(0), after its duration T_i it holds x_d(T_i) — what the agent does. A coordinate
//! the path does not drive is taken from the vehicle's station (`station_ne_m` for north and
//! east); one that is known for neither vehicle of a pair is assumed equal (the worst case), so
//! two vehicles that drive only depth and have no station are separated by depth alone.
//!
//! **What a pair must keep.** Each vehicle is a sphere of radius r_i around its position (its
//! hull, [`crate::mission::hull_radius`]); two must keep d_ij = `safety_distance_m` + r_i + r_j
//! between centres at every instant.
//!
//! **Why no conflict is missed between samples.** Paths are compared at the samples t_k = k·h
//! (h = `sample_s`) over the whole mission. Every instant lies within h/2 of a sample, and in
//! h/2 two vehicles approach by at most (v_i + v_j)·h/2 (v = the bound of the planned speed,
//! [`crate::plan::kinematics`]); so a pair passes only if every sampled distance is at least
//! d_ij + (v_i + v_j)·h/2: conservative, never optimistic.
//!
//! **How it scales.** Time is cut into windows of [`WINDOW_SAMPLES`] samples. In each window a
//! vehicle's positions lie in a box: its positions at [`COARSE_PER_WINDOW`] + 1 coarse instants,
//! widened on each axis by that axis's speed bound times half the coarse step (every instant of
//! the window is that close to a coarse one). A sweep along one axis over these boxes, widened
//! by each vehicle's half of the threshold, lists the pairs whose boxes can come within the
//! threshold; only those windows are compared sample by sample. A window whose boxes are
//! further apart than the threshold holds no sample that could fail, so the result is exactly
//! the sample-by-sample check's ([`conflicts_brute_force`], which tests and the bench compare).
//! Cost: O(N·T/H) box samples (H the coarse step) + O((T/W)·N log N) sweeps + O(K·W/h) for the
//! K candidate pair-windows, instead of O(N²·T/h); `docs/missions.md` has the numbers.
//!
//! Strategies: `reject` refuses a mission with any conflict; `time-shift` delays vehicles, in
//! mission order, by the smallest multiple of `shift_step_s` (up to `max_shift_s`) that clears
//! every vehicle before it, and refuses the mission if none does; `off` checks nothing (the
//! vehicles cannot meet: each lane of a scenario run has its own copy of the tank).

use serde::{Deserialize, Serialize};
use shoal_control::{Reference, ReferenceSet};
use shoal_msgs::VehicleId;

/// Fine samples per window.
pub const WINDOW_SAMPLES: usize = 32;
/// Coarse steps per window (its box is built from COARSE_PER_WINDOW + 1 instants).
pub const COARSE_PER_WINDOW: usize = 4;

/// What to do with paths that come too close.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// Refuse the mission.
    Reject,
    /// Delay later vehicles' starts.
    TimeShift,
    /// No check: the vehicles cannot meet (separate tanks, as the lanes of `shoal run`).
    Off,
}

/// The settings (the mission's `[deconfliction]` table, validated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Between hulls, m.
    pub safety_distance_m: f64,
    pub strategy: Strategy,
    pub max_shift_s: f64,
    pub shift_step_s: f64,
    pub sample_s: f64,
}

impl From<&crate::mission::DeconflictionSpec> for Settings {
    fn from(s: &crate::mission::DeconflictionSpec) -> Self {
        Self {
            safety_distance_m: s.safety_distance_m,
            strategy: s.strategy,
            max_shift_s: s.max_shift_s,
            shift_step_s: s.shift_step_s,
            sample_s: s.sample_s,
        }
    }
}

/// One vehicle's planned motion.
#[derive(Debug, Clone, Copy)]
pub struct Track<'a> {
    pub vehicle: &'a VehicleId,
    pub references: &'a ReferenceSet,
    pub duration_s: f64,
    pub station_ne_m: Option<[f64; 2]>,
    /// Upper bound of the planned speed |(ẋ_d, ẏ_d, ż_d)|, m/s.
    pub max_speed_m_s: f64,
    /// Upper bounds of |ẋ_d|, |ẏ_d|, |ż_d| (0 where the path does not drive the axis), m/s.
    pub axis_speed_m_s: [f64; 3],
    /// Radius of a sphere around the hull, m.
    pub hull_radius_m: f64,
    /// Upper bound of the planned acceleration |(ẍ_d, ÿ_d, z̈_d)|, m/s² (where the velocity is
    /// continuous: see `smooth`).
    pub max_accel_m_s2: f64,
    /// The planned velocity is continuous over the path (no piecewise-linear position axis):
    /// `max_accel_m_s2` then bounds how fast it changes.
    pub smooth: bool,
}

/// No position axis is piecewise linear (whose velocity jumps at its knots).
fn smooth(r: &ReferenceSet) -> bool {
    [&r.x, &r.y, &r.z]
        .iter()
        .all(|a| !matches!(a, Some(Reference::PiecewiseLinear { .. })))
}

impl<'a> From<&'a crate::mission::PlannedVehicle> for Track<'a> {
    fn from(v: &'a crate::mission::PlannedVehicle) -> Self {
        let rate = |a: shoal_msgs::Axis| v.kinematics.axis(a).map_or(0.0, |e| e.rate.value);
        Self {
            vehicle: &v.id,
            references: &v.references,
            duration_s: v.duration_s,
            station_ne_m: v.station_ne_m,
            max_speed_m_s: v.max_speed_m_s,
            axis_speed_m_s: [
                shoal_msgs::Axis::X,
                shoal_msgs::Axis::Y,
                shoal_msgs::Axis::Z,
            ]
            .map(rate),
            hull_radius_m: v.hull_radius_m,
            max_accel_m_s2: v.kinematics.accel.value,
            smooth: smooth(&v.references),
        }
    }
}

impl<'a> Track<'a> {
    /// A track whose speed bounds are the references' own (sup over all τ).
    pub fn new(
        vehicle: &'a VehicleId,
        references: &'a ReferenceSet,
        duration_s: f64,
        station_ne_m: Option<[f64; 2]>,
        hull_radius_m: f64,
    ) -> Self {
        let rate = |r: &Option<Reference>| {
            r.as_ref()
                .and_then(|r| r.validate().ok())
                .map_or(0.0, |b| b.max_abs_rate)
        };
        let accel = |r: &Option<Reference>| {
            r.as_ref()
                .and_then(|r| r.validate().ok())
                .map_or(0.0, |b| b.max_abs_accel)
        };
        let axis_speed_m_s = [
            rate(&references.x),
            rate(&references.y),
            rate(&references.z),
        ];
        let axis_accel = [
            accel(&references.x),
            accel(&references.y),
            accel(&references.z),
        ];
        Self {
            vehicle,
            references,
            duration_s,
            station_ne_m,
            max_speed_m_s: axis_speed_m_s.iter().map(|v| v * v).sum::<f64>().sqrt(),
            axis_speed_m_s,
            hull_radius_m,
            max_accel_m_s2: axis_accel.iter().map(|a| a * a).sum::<f64>().sqrt(),
            smooth: smooth(references),
        }
    }

    /// Planned position (as [`Track::position`]) and velocity (0 where the path does not drive
    /// the axis, and before and after the path).
    pub fn state(&self, t_s: f64, shift_s: f64) -> ([Option<f64>; 3], [f64; 3]) {
        let raw = t_s - shift_s;
        let tau = raw.clamp(0.0, self.duration_s);
        let moving = raw > 0.0 && raw < self.duration_s;
        let r = self.references;
        let at = |x: &Option<Reference>| x.as_ref().map(|r| r.sample(tau));
        let (x, y, z) = (at(&r.x), at(&r.y), at(&r.z));
        let rate = |s: &Option<shoal_control::RefSample>| match s {
            Some(s) if moving => s.rate,
            _ => 0.0,
        };
        (
            [
                x.map(|s| s.value).or(self.station_ne_m.map(|s| s[0])),
                y.map(|s| s.value).or(self.station_ne_m.map(|s| s[1])),
                z.map(|s| s.value),
            ],
            [rate(&x), rate(&y), rate(&z)],
        )
    }

    /// Planned (north, east, down) at mission time `t_s` with the start delayed by `shift_s`;
    /// `None` where neither the path nor the station says.
    pub fn position(&self, t_s: f64, shift_s: f64) -> [Option<f64>; 3] {
        let tau = (t_s - shift_s).clamp(0.0, self.duration_s);
        let r = self.references;
        let at = |x: &Option<Reference>| x.as_ref().map(|r| r.sample(tau).value);
        [
            at(&r.x).or(self.station_ne_m.map(|s| s[0])),
            at(&r.y).or(self.station_ne_m.map(|s| s[1])),
            at(&r.z),
        ]
    }
}

/// Distance over the coordinates both positions know; unknown ones count as equal.
pub fn distance(a: [Option<f64>; 3], b: [Option<f64>; 3]) -> f64 {
    a.iter()
        .zip(&b)
        .map(|(a, b)| match (a, b) {
            (Some(a), Some(b)) => (a - b) * (a - b),
            _ => 0.0,
        })
        .sum::<f64>()
        .sqrt()
}

/// Two vehicles too close.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Conflict {
    pub a: VehicleId,
    pub b: VehicleId,
    /// Mission time of the closest sampled approach, s after the common start epoch.
    pub t_s: f64,
    /// Distance between the centres there, m.
    pub distance_m: f64,
    /// What the pair had to keep at the samples: safety distance, both hull radii and the
    /// sampling margin, m.
    pub required_m: f64,
    /// The delay `b` had when it failed (the largest tried, under `time-shift`).
    pub shift_s: f64,
}

impl std::fmt::Display for Conflict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "`{}` and `{}` come within {:.2} m of each other at t = {:.1} s after the start (at least {:.2} m required",
            self.a, self.b, self.distance_m, self.t_s, self.required_m
        )?;
        if self.shift_s > 0.0 {
            write!(
                f,
                "; no delay of `{}` up to {} s clears it",
                self.b, self.shift_s
            )?;
        }
        f.write_str(")")
    }
}

/// The closest approach of one pair over the plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Separation {
    pub a: VehicleId,
    pub b: VehicleId,
    /// The smallest distance between the centres found (samples, refined near the closest
    /// one), m, and when, s after the common start epoch.
    pub min_distance_m: f64,
    pub t_s: f64,
    /// A guaranteed lower bound of the distance at every instant: the smallest sampled one
    /// less the sampling margin, m.
    pub lower_bound_m: f64,
    /// Safety distance plus both hull radii, m.
    pub required_m: f64,
}

/// The sample grid shared by every track.
#[derive(Debug, Clone, Copy)]
struct Grid {
    h: f64,
    /// The last instant compared, s.
    end: f64,
    windows: usize,
}

impl Grid {
    fn new(tracks: &[Track], s: &Settings, max_shift_s: f64) -> Self {
        let end = tracks.iter().map(|t| t.duration_s).fold(0.0, f64::max) + max_shift_s;
        let h = s.sample_s;
        let samples = (end / h).ceil() as usize;
        Self {
            h,
            end,
            windows: samples.div_ceil(WINDOW_SAMPLES).max(1),
        }
    }

    fn t(&self, k: usize) -> f64 {
        (k as f64 * self.h).min(self.end)
    }

    fn coarse_step(&self) -> f64 {
        self.h * (WINDOW_SAMPLES / COARSE_PER_WINDOW) as f64
    }
}

/// An axis-aligned box; an unknown coordinate spans everything.
#[derive(Debug, Clone, Copy)]
struct Aabb {
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Aabb {
    /// Lower bound of the distance between any two points of the boxes, over the axes both
    /// know.
    fn gap(&self, o: &Aabb) -> f64 {
        (0..3)
            .map(|i| {
                let g = (self.lo[i] - o.hi[i]).max(o.lo[i] - self.hi[i]).max(0.0);
                if g.is_finite() { g * g } else { 0.0 }
            })
            .sum::<f64>()
            .sqrt()
    }
}

/// A track at a shift, with its window boxes and its states at the coarse instants.
#[derive(Debug, Clone)]
struct Prepared {
    shift: f64,
    boxes: Vec<Aabb>,
    coarse: Vec<([Option<f64>; 3], [f64; 3])>,
}

impl Prepared {
    fn new(t: &Track, shift: f64, g: &Grid) -> Self {
        let hc = g.coarse_step();
        let widen = t.axis_speed_m_s.map(|v| v * hc / 2.0);
        let n_coarse = g.windows * COARSE_PER_WINDOW;
        let coarse: Vec<([Option<f64>; 3], [f64; 3])> = (0..=n_coarse)
            .map(|k| t.state((k as f64 * hc).min(g.end), shift))
            .collect();
        let boxes = (0..g.windows)
            .map(|w| {
                let mut b = Aabb {
                    lo: [f64::INFINITY; 3],
                    hi: [f64::NEG_INFINITY; 3],
                };
                for (p, _) in &coarse[w * COARSE_PER_WINDOW..=(w + 1) * COARSE_PER_WINDOW] {
                    for i in 0..3 {
                        match p[i] {
                            Some(v) => {
                                b.lo[i] = b.lo[i].min(v - widen[i]);
                                b.hi[i] = b.hi[i].max(v + widen[i]);
                            }
                            None => {
                                b.lo[i] = f64::NEG_INFINITY;
                                b.hi[i] = f64::INFINITY;
                            }
                        }
                    }
                }
                b
            })
            .collect();
        Self {
            shift,
            boxes,
            coarse,
        }
    }

    /// Does window `w` (of `g`) hold this track's start or end, where its velocity may jump?
    fn ends_in(&self, t: &Track, w: usize, g: &Grid) -> bool {
        let span = g.h * WINDOW_SAMPLES as f64;
        let (lo, hi) = (w as f64 * span, (w + 1) as f64 * span);
        let inside = |x: f64| x >= lo - span && x <= hi + span;
        inside(self.shift) || inside(self.shift + t.duration_s)
    }
}

/// What pair (a, b) must keep at the samples, and what it must keep at every instant.
fn thresholds(a: &Track, b: &Track, s: &Settings) -> (f64, f64) {
    let required = s.safety_distance_m + a.hull_radius_m + b.hull_radius_m;
    (
        required + (a.max_speed_m_s + b.max_speed_m_s) * s.sample_s / 2.0,
        required,
    )
}

/// The worst sample below `limit` of pair (a, b) over `windows`: (t, d).
fn worst_in(
    (a, pa): (&Track, &Prepared),
    (b, pb): (&Track, &Prepared),
    g: &Grid,
    windows: impl Iterator<Item = usize>,
    limit: f64,
) -> Option<(f64, f64)> {
    let mut worst: Option<(f64, f64)> = None;
    for w in windows {
        for k in w * WINDOW_SAMPLES..=(w + 1) * WINDOW_SAMPLES {
            let t = g.t(k);
            let d = distance(a.position(t, pa.shift), b.position(t, pb.shift));
            if d < limit && worst.is_none_or(|(_, x)| d < x) {
                worst = Some((t, d));
            }
        }
    }
    worst
}

/// Windows in which the boxes of (a, b) come within `limit`.
fn near_windows<'p>(
    pa: &'p Prepared,
    pb: &'p Prepared,
    limit: f64,
) -> impl Iterator<Item = usize> + 'p {
    (0..pa.boxes.len()).filter(move |&w| pa.boxes[w].gap(&pb.boxes[w]) < limit)
}

/// Every pair (i < j) and the windows in which its boxes come within its threshold: one sweep
/// per window along the axis on which the boxes spread most.
fn candidates(tracks: &[Track], preps: &[Prepared], s: &Settings) -> Vec<Vec<(usize, usize)>> {
    let n = tracks.len();
    // ρ_i: vehicle i's half of every threshold (d_ij + (v_i + v_j)h/2 = ρ_i + ρ_j).
    let rho: Vec<f64> = tracks
        .iter()
        .map(|t| s.safety_distance_m / 2.0 + t.hull_radius_m + t.max_speed_m_s * s.sample_s / 2.0)
        .collect();
    let windows = preps.first().map_or(0, |p| p.boxes.len());
    // For each j, the (i, window) pairs with i < j.
    let mut out: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
    let mut order: Vec<(f64, f64, usize)> = Vec::with_capacity(n);
    let mut active: Vec<(f64, usize)> = Vec::with_capacity(n);
    for w in 0..windows {
        let axis = (0..3)
            .max_by(|&x, &y| {
                let spread = |i: usize| {
                    let (lo, hi) = preps
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
                            let b = &p.boxes[w];
                            (a.0.min(b.lo[i]), a.1.max(b.hi[i]))
                        });
                    if (hi - lo).is_finite() { hi - lo } else { -1.0 }
                };
                spread(x).total_cmp(&spread(y))
            })
            .unwrap_or(0);
        order.clear();
        order.extend(preps.iter().enumerate().map(|(i, p)| {
            let b = &p.boxes[w];
            (b.lo[axis] - rho[i], b.hi[axis] + rho[i], i)
        }));
        order.sort_by(|x, y| x.0.total_cmp(&y.0));
        active.clear();
        for &(lo, hi, j) in &order {
            active.retain(|&(ahi, _)| ahi >= lo);
            for &(_, i) in &active {
                let (lim, _) = thresholds(&tracks[i], &tracks[j], s);
                if preps[i].boxes[w].gap(&preps[j].boxes[w]) < lim {
                    let (a, b) = if i < j { (i, j) } else { (j, i) };
                    out[b].push((a, w));
                }
            }
            active.push((hi, j));
        }
    }
    for list in &mut out {
        list.sort_unstable();
    }
    out
}

/// The outcome of planning: every vehicle's delay, and the conflict that refused the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Delays of the vehicles cleared (in order); vehicles after a refusal keep 0.
    pub shifts_s: Vec<f64>,
    pub refused: Option<Conflict>,
}

/// The start delay of every track (in order), or the conflict that refuses the mission.
pub fn deconflict(tracks: &[Track], s: &Settings) -> Result<Vec<f64>, Conflict> {
    let o = plan(tracks, s);
    match o.refused {
        Some(c) => Err(c),
        None => Ok(o.shifts_s),
    }
}

/// As [`deconflict`], keeping the delays found before a refusal.
pub fn plan(tracks: &[Track], s: &Settings) -> Outcome {
    let n = tracks.len();
    if s.strategy == Strategy::Off || n == 0 {
        return Outcome {
            shifts_s: vec![0.0; n],
            refused: None,
        };
    }
    let max_shift = if s.strategy == Strategy::TimeShift {
        s.max_shift_s
    } else {
        0.0
    };
    let g = Grid::new(tracks, s, max_shift);
    let mut preps: Vec<Prepared> = tracks.iter().map(|t| Prepared::new(t, 0.0, &g)).collect();
    let cands = candidates(tracks, &preps, s);
    let mut shifts: Vec<f64> = vec![0.0; n];
    // The first earlier vehicle (in order) that `j` at `pj` conflicts with, and how.
    let first_conflict = |j: usize, pj: &Prepared, preps: &[Prepared], shifts: &[f64]| {
        let mut by_i: Vec<usize> = Vec::new();
        for i in 0..j {
            let (lim, _) = thresholds(&tracks[i], &tracks[j], s);
            let worst = if pj.shift == 0.0 && shifts[i] == 0.0 {
                by_i.clear();
                let start = cands[j].partition_point(|&(a, _)| a < i);
                by_i.extend(
                    cands[j][start..]
                        .iter()
                        .take_while(|(a, _)| *a == i)
                        .map(|x| x.1),
                );
                worst_in(
                    (&tracks[i], &preps[i]),
                    (&tracks[j], pj),
                    &g,
                    by_i.iter().copied(),
                    lim,
                )
            } else {
                let near: Vec<usize> = near_windows(&preps[i], pj, lim).collect();
                worst_in(
                    (&tracks[i], &preps[i]),
                    (&tracks[j], pj),
                    &g,
                    near.into_iter(),
                    lim,
                )
            };
            if let Some((t_s, distance_m)) = worst {
                return Some(Conflict {
                    a: tracks[i].vehicle.clone(),
                    b: tracks[j].vehicle.clone(),
                    t_s,
                    distance_m,
                    required_m: lim,
                    shift_s: pj.shift,
                });
            }
        }
        None
    };
    for j in 0..n {
        let Some(conflict) = first_conflict(j, &preps[j], &preps, &shifts) else {
            continue;
        };
        if s.strategy == Strategy::Reject {
            return Outcome {
                shifts_s: shifts,
                refused: Some(conflict),
            };
        }
        let tries = (s.max_shift_s / s.shift_step_s + 1e-9).floor() as usize;
        let mut last = conflict;
        let mut found = None;
        for k in 1..=tries {
            let shift = k as f64 * s.shift_step_s;
            let pj = Prepared::new(&tracks[j], shift, &g);
            match first_conflict(j, &pj, &preps, &shifts) {
                None => {
                    found = Some(pj);
                    break;
                }
                Some(c) => last = c,
            }
        }
        match found {
            Some(pj) => {
                shifts[j] = pj.shift;
                preps[j] = pj;
            }
            None => {
                return Outcome {
                    shifts_s: shifts,
                    refused: Some(last),
                };
            }
        }
    }
    Outcome {
        shifts_s: shifts,
        refused: None,
    }
}

/// Every pair (i < j, in order) that comes too close with the given delays, with its worst
/// sample: the windowed check.
pub fn conflicts(tracks: &[Track], shifts_s: &[f64], s: &Settings) -> Vec<Conflict> {
    let g = Grid::new(tracks, s, shifts_s.iter().copied().fold(0.0, f64::max));
    let preps: Vec<Prepared> = tracks
        .iter()
        .zip(shifts_s)
        .map(|(t, &sh)| Prepared::new(t, sh, &g))
        .collect();
    let cands = candidates(tracks, &preps, s);
    let mut out = Vec::new();
    for j in 0..tracks.len() {
        for i in 0..j {
            let (lim, _) = thresholds(&tracks[i], &tracks[j], s);
            let start = cands[j].partition_point(|&(a, _)| a < i);
            let ws = cands[j][start..]
                .iter()
                .take_while(|(a, _)| *a == i)
                .map(|x| x.1);
            if let Some((t_s, distance_m)) = worst_in(
                (&tracks[i], &preps[i]),
                (&tracks[j], &preps[j]),
                &g,
                ws,
                lim,
            ) {
                out.push(Conflict {
                    a: tracks[i].vehicle.clone(),
                    b: tracks[j].vehicle.clone(),
                    t_s,
                    distance_m,
                    required_m: lim,
                    shift_s: shifts_s[j],
                });
            }
        }
    }
    out
}

/// The reference the windowed check must equal: every pair, every sample, O(N²·T/h). For
/// tests and the bench.
pub fn conflicts_brute_force(tracks: &[Track], shifts_s: &[f64], s: &Settings) -> Vec<Conflict> {
    let g = Grid::new(tracks, s, shifts_s.iter().copied().fold(0.0, f64::max));
    let samples = g.windows * WINDOW_SAMPLES;
    let mut out = Vec::new();
    for j in 0..tracks.len() {
        for i in 0..j {
            let (lim, _) = thresholds(&tracks[i], &tracks[j], s);
            let mut worst: Option<(f64, f64)> = None;
            for k in 0..=samples {
                let t = g.t(k);
                let d = distance(
                    tracks[i].position(t, shifts_s[i]),
                    tracks[j].position(t, shifts_s[j]),
                );
                if d < lim && worst.is_none_or(|(_, x)| d < x) {
                    worst = Some((t, d));
                }
            }
            if let Some((t_s, distance_m)) = worst {
                out.push(Conflict {
                    a: tracks[i].vehicle.clone(),
                    b: tracks[j].vehicle.clone(),
                    t_s,
                    distance_m,
                    required_m: lim,
                    shift_s: shifts_s[j],
                });
            }
        }
    }
    out
}

/// The closest approach of every pair (i < j, in order) with the given delays.
///
/// Per pair: the distance at every coarse instant (every 8 samples), and per window a lower
/// bound of the distance at every instant — the coarse distance less what the pair can close
/// in half a coarse step H: |Δv(c)|·H/2 + (a_i + a_j)·H²/8 where both velocities are
/// continuous (Δv the difference of the planned velocities at the coarse instant, a the
/// acceleration bounds), else (v_i + v_j)·H/2. Windows are then sampled finely (h) in order of
/// their bound while it is below the closest distance found less the sampling margin
/// (v_i + v_j)·h/2, and the closest sample refined at h/20. The reported minimum is within that
/// margin of the true one; `lower_bound_m` holds at every instant.
pub fn separations(tracks: &[Track], shifts_s: &[f64], s: &Settings) -> Vec<Separation> {
    let g = Grid::new(tracks, s, shifts_s.iter().copied().fold(0.0, f64::max));
    let preps: Vec<Prepared> = tracks
        .iter()
        .zip(shifts_s)
        .map(|(t, &sh)| Prepared::new(t, sh, &g))
        .collect();
    let hc = g.coarse_step();
    let mut out = Vec::with_capacity(tracks.len() * tracks.len().saturating_sub(1) / 2);
    let mut bounds: Vec<(f64, usize)> = Vec::with_capacity(g.windows);
    for j in 0..tracks.len() {
        for i in 0..j {
            let (a, b) = (&tracks[i], &tracks[j]);
            let (pa, pb) = (&preps[i], &preps[j]);
            let vsum = a.max_speed_m_s + b.max_speed_m_s;
            let asum = a.max_accel_m_s2 + b.max_accel_m_s2;
            let mut best = (f64::INFINITY, 0.0);
            bounds.clear();
            for w in 0..g.windows {
                let tight = a.smooth && b.smooth && !pa.ends_in(a, w, &g) && !pb.ends_in(b, w, &g);
                let mut lb = f64::INFINITY;
                for c in w * COARSE_PER_WINDOW..=(w + 1) * COARSE_PER_WINDOW {
                    let ((qa, va), (qb, vb)) = (pa.coarse[c], pb.coarse[c]);
                    let d = distance(qa, qb);
                    if d < best.0 {
                        best = (d, (c as f64 * hc).min(g.end));
                    }
                    let slack = if tight {
                        let du = (0..3)
                            .filter(|&k| qa[k].is_some() && qb[k].is_some())
                            .map(|k| (va[k] - vb[k]).powi(2))
                            .sum::<f64>()
                            .sqrt();
                        (du * hc / 2.0 + asum * hc * hc / 8.0).min(vsum * hc / 2.0)
                    } else {
                        vsum * hc / 2.0
                    };
                    lb = lb.min(d - slack);
                }
                bounds.push((lb, w));
            }
            bounds.sort_by(|x, y| x.0.total_cmp(&y.0));
            let margin = vsum * g.h / 2.0;
            let mut lower = f64::INFINITY;
            for &(lb, w) in &bounds {
                if lb >= best.0 - margin {
                    lower = lower.min(lb);
                    break;
                }
                if let Some((t, d)) =
                    worst_in((a, pa), (b, pb), &g, std::iter::once(w), f64::INFINITY)
                {
                    lower = lower.min(d - margin);
                    if d < best.0 {
                        best = (d, t);
                    }
                }
            }
            let (_, t0) = best;
            let mut refined = best;
            for k in -20..=20 {
                let t = (t0 + f64::from(k) * g.h / 20.0).clamp(0.0, g.end);
                let d = distance(a.position(t, pa.shift), b.position(t, pb.shift));
                if d < refined.0 {
                    refined = (d, t);
                }
            }
            let (_, required) = thresholds(a, b, s);
            out.push(Separation {
                a: a.vehicle.clone(),
                b: b.vehicle.clone(),
                min_distance_m: refined.0,
                t_s: refined.1,
                lower_bound_m: lower.min(refined.0).max(0.0),
                required_m: required,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::{prop, prop_assert, prop_assert_eq, proptest};

    fn id(s: &str) -> VehicleId {
        VehicleId::new(s).unwrap()
    }

    fn settings(strategy: Strategy) -> Settings {
        Settings {
            safety_distance_m: 1.0,
            strategy,
            max_shift_s: 30.0,
            shift_step_s: 1.0,
            sample_s: 0.1,
        }
    }

    fn ramp(v0: f64, slope: f64) -> Option<Reference> {
        Some(Reference::Ramp {
            value_at_zero: v0,
            slope_per_s: slope,
        })
    }

    fn konst(v: f64) -> Option<Reference> {
        Some(Reference::Constant { value: v })
    }

    /// Two vehicles crossing: one runs north along y = 0, the other east along x = 0, both pass
    /// the origin at t = 5 s.
    fn crossing() -> (ReferenceSet, ReferenceSet) {
        (
            ReferenceSet {
                x: ramp(-5.0, 1.0),
                y: konst(0.0),
                z: konst(2.0),
                ..Default::default()
            },
            ReferenceSet {
                x: konst(0.0),
                y: ramp(-5.0, 1.0),
                z: konst(2.0),
                ..Default::default()
            },
        )
    }

    fn track<'a>(v: &'a VehicleId, r: &'a ReferenceSet) -> Track<'a> {
        Track::new(v, r, 10.0, None, 0.0)
    }

    fn pair_check(a: &Track, sa: f64, b: &Track, sb: f64, s: &Settings) -> bool {
        !conflicts_brute_force(&[*a, *b], &[sa, sb], s).is_empty()
    }

    #[test]
    fn separated_paths_pass_unshifted() {
        let (a, b) = (id("a"), id("b"));
        let ra = ReferenceSet {
            z: konst(1.0),
            ..Default::default()
        };
        let rb = ReferenceSet {
            z: konst(3.0),
            ..Default::default()
        };
        let tracks = [track(&a, &ra), track(&b, &rb)];
        assert_eq!(
            deconflict(&tracks, &settings(Strategy::Reject)).unwrap(),
            [0.0, 0.0]
        );
    }

    #[test]
    fn crossing_paths_are_rejected_with_the_pair_named() {
        let (a, b) = (id("north"), id("east"));
        let (ra, rb) = crossing();
        let tracks = [track(&a, &ra), track(&b, &rb)];
        let c = deconflict(&tracks, &settings(Strategy::Reject)).unwrap_err();
        assert_eq!((c.a.as_str(), c.b.as_str()), ("north", "east"));
        assert!((c.t_s - 5.0).abs() < 1e-9 && c.distance_m < 1e-9, "{c:?}");
        let text = c.to_string();
        assert!(
            text.contains("`north` and `east`") && text.contains("t = 5.0 s"),
            "{text}"
        );
    }

    #[test]
    fn off_lets_crossing_paths_through_unshifted() {
        let (a, b) = (id("north"), id("east"));
        let (ra, rb) = crossing();
        let tracks = [track(&a, &ra), track(&b, &rb)];
        assert_eq!(
            deconflict(&tracks, &settings(Strategy::Off)).unwrap(),
            [0.0, 0.0]
        );
    }

    #[test]
    fn crossing_paths_are_time_shifted_just_enough() {
        let (a, b) = (id("north"), id("east"));
        let (ra, rb) = crossing();
        let tracks = [track(&a, &ra), track(&b, &rb)];
        let s = settings(Strategy::TimeShift);
        let shifts = deconflict(&tracks, &s).unwrap();
        assert_eq!(shifts[0], 0.0);
        // With a delay δ, the closest approach is δ/√2 (at t = 5 + δ/2): δ ≥ √2 · (1 + 0.1).
        assert_eq!(shifts[1], 2.0, "{shifts:?}");
        assert!(pair_check(&tracks[0], 0.0, &tracks[1], 1.0, &s));
        // And the shifted plan really is clear, on a fine grid.
        for k in 0..=20_000 {
            let t = k as f64 * 0.001;
            let d = distance(tracks[0].position(t, 0.0), tracks[1].position(t, 2.0));
            assert!(d >= s.safety_distance_m, "t = {t}: {d}");
        }
    }

    #[test]
    fn hull_radii_add_to_the_safety_distance() {
        let (a, b) = (id("a"), id("b"));
        let ra = ReferenceSet {
            z: konst(1.0),
            ..Default::default()
        };
        let rb = ReferenceSet {
            z: konst(3.0),
            ..Default::default()
        };
        // 2 m apart: clear with a 1 m safety distance, not with two 0.6 m hulls on top.
        let mut tracks = [track(&a, &ra), track(&b, &rb)];
        let s = settings(Strategy::Reject);
        assert!(deconflict(&tracks, &s).is_ok());
        tracks[0].hull_radius_m = 0.6;
        tracks[1].hull_radius_m = 0.6;
        let c = deconflict(&tracks, &s).unwrap_err();
        assert_eq!(c.required_m, 2.2);
        let sep = separations(&tracks, &[0.0, 0.0], &s);
        assert_eq!(sep.len(), 1);
        assert_eq!((sep[0].min_distance_m, sep[0].required_m), (2.0, 2.2));
    }

    #[test]
    fn time_shift_gives_up_past_the_largest_delay() {
        let (a, b) = (id("a"), id("b"));
        // Both hold the same point: no delay helps.
        let r = ReferenceSet {
            z: konst(2.0),
            ..Default::default()
        };
        let tracks = [track(&a, &r), track(&b, &r)];
        let c = deconflict(&tracks, &settings(Strategy::TimeShift)).unwrap_err();
        assert_eq!(c.shift_s, 30.0);
        assert!(c.to_string().contains("no delay of `b` up to 30 s"), "{c}");
    }

    #[test]
    fn stations_separate_depth_only_vehicles_and_unknowns_are_the_worst_case() {
        let (a, b) = (id("a"), id("b"));
        let r = ReferenceSet {
            z: konst(2.0),
            yaw: konst(1.0),
            ..Default::default()
        };
        let mut ta = track(&a, &r);
        let mut tb = track(&b, &r);
        let s = settings(Strategy::Reject);
        assert!(
            deconflict(&[ta, tb], &s).is_err(),
            "no stations: same x-y assumed"
        );
        ta.station_ne_m = Some([0.0, 0.0]);
        assert!(
            deconflict(&[ta, tb], &s).is_err(),
            "one station is not enough"
        );
        tb.station_ne_m = Some([0.0, 1.5]);
        assert_eq!(deconflict(&[ta, tb], &s).unwrap(), [0.0, 0.0]);
        assert_eq!(
            distance(
                [Some(0.0), None, Some(3.0)],
                [Some(4.0), Some(9.0), Some(0.0)]
            ),
            5.0
        );
    }

    #[test]
    fn later_vehicles_clear_every_earlier_one() {
        // Three vehicles through the origin at t = 5 s: north along y = 0, east along x = 0,
        // and north-east along the diagonal. Each later one must clear all before it.
        let ids = [id("a"), id("b"), id("c")];
        let (ra, rb) = crossing();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let rc = ReferenceSet {
            x: ramp(-5.0 * h, h),
            y: ramp(-5.0 * h, h),
            z: konst(2.0),
            ..Default::default()
        };
        let tracks = [
            track(&ids[0], &ra),
            track(&ids[1], &rb),
            track(&ids[2], &rc),
        ];
        let s = settings(Strategy::TimeShift);
        let shifts = deconflict(&tracks, &s).unwrap();
        assert_eq!(shifts[..2], [0.0, 2.0]);
        assert!(shifts[2] > 0.0, "{shifts:?}");
        assert!(conflicts_brute_force(&tracks, &shifts, &s).is_empty());
        assert!(conflicts(&tracks, &shifts, &s).is_empty());
    }

    #[test]
    fn separations_find_the_closest_approach() {
        let (a, b) = (id("north"), id("east"));
        let (ra, rb) = crossing();
        let tracks = [track(&a, &ra), track(&b, &rb)];
        let s = settings(Strategy::Reject);
        // b 2 s later: closest δ/√2 = √2 m at t = 6 s.
        let sep = &separations(&tracks, &[0.0, 2.0], &s)[0];
        assert!((sep.min_distance_m - 2f64.sqrt()).abs() < 1e-9, "{sep:?}");
        assert!((sep.t_s - 6.0).abs() < 1e-9);
        assert!(sep.lower_bound_m <= sep.min_distance_m);
    }

    /// Random tracks for the properties: straight lines and circles at random depths.
    fn random_sets(
        x0: &[f64],
        vx: &[f64],
        y0: &[f64],
        depth: &[f64],
        circle: &[bool],
    ) -> Vec<ReferenceSet> {
        (0..x0.len())
            .map(|i| {
                if circle[i] {
                    ReferenceSet {
                        x: Some(Reference::Sine {
                            offset: x0[i],
                            amplitude: 2.0,
                            period_s: 8.0 + vx[i] * 4.0,
                            phase_rad: 0.0,
                        }),
                        y: Some(Reference::Sine {
                            offset: y0[i],
                            amplitude: 2.0,
                            period_s: 8.0 + vx[i] * 4.0,
                            phase_rad: std::f64::consts::FRAC_PI_2,
                        }),
                        z: konst(depth[i]),
                        ..Default::default()
                    }
                } else {
                    ReferenceSet {
                        x: ramp(x0[i], vx[i]),
                        y: konst(y0[i]),
                        z: konst(depth[i]),
                        ..Default::default()
                    }
                }
            })
            .collect()
    }

    proptest! {
        /// The windowed check finds exactly what comparing every pair at every sample finds:
        /// the same pairs, the same worst samples (no conflict missed).
        #[test]
        fn the_windowed_check_equals_the_brute_force(
            x0 in prop::collection::vec(-6.0f64..6.0, 6),
            vx in prop::collection::vec(-0.8f64..0.8, 6),
            y0 in prop::collection::vec(-6.0f64..6.0, 6),
            depth in prop::collection::vec(0.5f64..3.0, 6),
            circle in prop::collection::vec(prop::bool::ANY, 6),
            shifts in prop::collection::vec(0.0f64..5.0, 6),
            hull in 0.0f64..0.8,
        ) {
            let ids: Vec<VehicleId> = (0..6).map(|i| id(&format!("v{i}"))).collect();
            let sets = random_sets(&x0, &vx, &y0, &depth, &circle);
            let tracks: Vec<Track> = (0..6)
                .map(|i| Track::new(&ids[i], &sets[i], 20.0, None, hull))
                .collect();
            let s = settings(Strategy::Reject);
            let fast = conflicts(&tracks, &shifts, &s);
            let slow = conflicts_brute_force(&tracks, &shifts, &s);
            prop_assert_eq!(fast, slow);
        }

        /// Every pair's reported closest approach lies within the sampling margin above the
        /// closest approach on a grid ten times finer, and its lower bound below it.
        #[test]
        fn separations_bound_the_closest_approach(
            x0 in prop::collection::vec(-6.0f64..6.0, 4),
            vx in prop::collection::vec(-0.8f64..0.8, 4),
            y0 in prop::collection::vec(-6.0f64..6.0, 4),
            depth in prop::collection::vec(0.5f64..3.0, 4),
            circle in prop::collection::vec(prop::bool::ANY, 4),
            shifts in prop::collection::vec(0.0f64..5.0, 4),
        ) {
            let ids: Vec<VehicleId> = (0..4).map(|i| id(&format!("v{i}"))).collect();
            let sets = random_sets(&x0, &vx, &y0, &depth, &circle);
            let tracks: Vec<Track> = (0..4)
                .map(|i| Track::new(&ids[i], &sets[i], 20.0, None, 0.3))
                .collect();
            let s = settings(Strategy::Reject);
            let seps = separations(&tracks, &shifts, &s);
            let mut k = 0;
            for j in 0..4 {
                for i in 0..j {
                    let sep = &seps[k];
                    k += 1;
                    let mut dense = f64::INFINITY;
                    for n in 0..=26_000 {
                        let t = n as f64 * 0.001;
                        dense = dense.min(distance(tracks[i].position(t, shifts[i]), tracks[j].position(t, shifts[j])));
                    }
                    let margin = (tracks[i].max_speed_m_s + tracks[j].max_speed_m_s) * s.sample_s / 2.0;
                    prop_assert!(sep.lower_bound_m <= dense + 1e-9, "{sep:?} vs {dense}");
                    prop_assert!(sep.min_distance_m <= dense + margin + 1e-9, "{sep:?} vs {dense}");
                }
            }
        }

        /// Whatever the paths, an accepted plan keeps every pair apart at every instant of a
        /// grid ten times finer than the planner's.
        #[test]
        fn accepted_plans_keep_the_distance(
            x0 in prop::collection::vec(-5.0f64..5.0, 4),
            vx in prop::collection::vec(-0.5f64..0.5, 4),
            y0 in prop::collection::vec(-5.0f64..5.0, 4),
            depth in prop::collection::vec(0.5f64..3.0, 4),
            circle in prop::collection::vec(prop::bool::ANY, 4),
            hull in 0.0f64..0.5,
        ) {
            let ids: Vec<VehicleId> = (0..4).map(|i| id(&format!("v{i}"))).collect();
            let sets = random_sets(&x0, &vx, &y0, &depth, &circle);
            let tracks: Vec<Track> = (0..4)
                .map(|i| Track::new(&ids[i], &sets[i], 10.0, None, hull))
                .collect();
            let s = settings(Strategy::TimeShift);
            if let Ok(shifts) = deconflict(&tracks, &s) {
                let end = shifts.iter().cloned().fold(0.0, f64::max) + 10.0;
                let n = (end / 0.01) as usize;
                for k in 0..=n {
                    let t = k as f64 * 0.01;
                    for i in 0..4 {
                        for j in 0..i {
                            let d = distance(tracks[i].position(t, shifts[i]), tracks[j].position(t, shifts[j]));
                            let need = s.safety_distance_m + 2.0 * hull;
                            prop_assert!(d >= need, "{i},{j} at t = {t}: {d} ({shifts:?})");
                        }
                    }
                }
            }
        }
    }
}

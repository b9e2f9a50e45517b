//! What a path asks of a vehicle over τ ∈ [0, T]: the range of every axis, the largest rate and
//! acceleration of every axis, and the largest speed |(ẋ_d, ẏ_d, ż_d)| and acceleration
//! |(ẍ_d, ÿ_d, z̈_d)| of the position, each with the time it is reached.
//!
//! **Exact where the path is polynomial.** Constants, ramps, piecewise-linear references and
//! cubic splines are piecewise polynomials of degree ≤ 3. Between two consecutive breakpoints of
//! all axes (their knots), every axis is one cubic, rebuilt from the reference's own samples at
//! interior points (so the right piece is read on either side of a knot, including the clamped
//! spline's hold past its last knot). On such an interval the value's extrema sit at the roots of
//! the (quadratic) rate, the rate's at the root of the (linear) acceleration, the acceleration's
//! at the ends; the speed² is a quartic whose extrema sit at the roots of a cubic, found by
//! bisection on its monotone pieces; |acceleration|² is a convex quadratic, largest at an end.
//! Slopes of a piecewise-linear reference are taken between its knots (where ẍ_d is a Dirac,
//! as [`shoal_agent::path::bounds`] does).
//!
//! **Bounded where it is not.** With a sine among the axes, the norms are the largest value on a
//! grid of step h plus L·h/2, L = the Lipschitz constant (|acceleration| for the speed,
//! |jerk| for the acceleration), which encloses the true supremum; the per-axis values of a sine
//! are exact (its crests).

use shoal_agent::path::bounds;
use shoal_control::{Reference, ReferenceSet};
use shoal_msgs::Axis;

/// An extreme value and the path time τ at which it is reached, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    pub value: f64,
    pub t_s: f64,
}

impl Peak {
    const NONE: Peak = Peak {
        value: f64::NEG_INFINITY,
        t_s: 0.0,
    };

    fn keep_max(&mut self, value: f64, t_s: f64) {
        if value > self.value {
            *self = Peak { value, t_s };
        }
    }
}

/// One axis over the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisExtent {
    /// The smallest value (m or rad) and when.
    pub min: Peak,
    /// The largest value and when.
    pub max: Peak,
    /// sup |ẋ_d|.
    pub rate: Peak,
    /// sup |ẍ_d| (between the knots of a piecewise-linear reference).
    pub accel: Peak,
}

/// What a path asks, over τ ∈ [0, T].
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    pub duration_s: f64,
    /// Indexed by [`Axis::index`]; `None` for an axis the path does not drive.
    pub axes: [Option<AxisExtent>; 6],
    /// sup |(ẋ_d, ẏ_d, ż_d)| over the driven position axes, m/s.
    pub speed: Peak,
    /// sup |(ẍ_d, ÿ_d, z̈_d)|, m/s².
    pub accel: Peak,
    /// ∫ |(ẋ_d, ẏ_d, ż_d)| dτ, m.
    pub length_m: f64,
    /// True when every number is exact (no sine among the axes); false: upper bounds.
    pub exact: bool,
}

impl Kinematics {
    pub fn axis(&self, axis: Axis) -> Option<&AxisExtent> {
        self.axes[axis.index()].as_ref()
    }
}

/// A cubic c0 + c1·s + c2·s² + c3·s³ in s = t − mid of one interval.
#[derive(Debug, Clone, Copy, Default)]
struct Cubic([f64; 4]);

impl Cubic {
    /// The piece of `r` on (a, b), from its samples inside the interval.
    fn of(r: &Reference, a: f64, b: f64) -> Self {
        let h = b - a;
        let mid = a + h / 2.0;
        let m = r.sample(mid);
        let q1 = r.sample(a + h / 4.0).accel;
        let q3 = r.sample(a + 3.0 * h / 4.0).accel;
        let jerk = (q3 - q1) / (h / 2.0);
        Cubic([m.value, m.rate, m.accel / 2.0, jerk / 6.0])
    }

    fn value(&self, s: f64) -> f64 {
        let c = self.0;
        c[0] + s * (c[1] + s * (c[2] + s * c[3]))
    }

    fn rate(&self, s: f64) -> f64 {
        let c = self.0;
        c[1] + s * (2.0 * c[2] + 3.0 * s * c[3])
    }

    fn accel(&self, s: f64) -> f64 {
        let c = self.0;
        2.0 * c[2] + 6.0 * s * c[3]
    }
}

/// Real roots of c0 + c1·s + c2·s² in [lo, hi].
fn quadratic_roots(c: [f64; 3], lo: f64, hi: f64, out: &mut Vec<f64>) {
    let [c0, c1, c2] = c;
    let scale = c0.abs().max(c1.abs()).max(c2.abs());
    if scale == 0.0 {
        return;
    }
    let inside = |s: f64, out: &mut Vec<f64>| {
        if s.is_finite() && (lo..=hi).contains(&s) {
            out.push(s);
        }
    };
    if c2.abs() <= 1e-14 * scale {
        if c1 != 0.0 {
            inside(-c0 / c1, out);
        }
        return;
    }
    let disc = c1 * c1 - 4.0 * c2 * c0;
    if disc < 0.0 {
        return;
    }
    // The stable form: no cancellation between −c1 and √disc.
    let q = -0.5 * (c1 + c1.signum() * disc.sqrt());
    if q != 0.0 {
        inside(q / c2, out);
        inside(c0 / q, out);
    } else {
        inside(0.0, out);
    }
}

/// Real roots of the cubic c in [lo, hi]: bisection on each monotone piece with a sign change.
fn cubic_roots(c: [f64; 4], lo: f64, hi: f64, out: &mut Vec<f64>) {
    let f = |s: f64| c[0] + s * (c[1] + s * (c[2] + s * c[3]));
    let mut cuts = vec![lo];
    quadratic_roots([c[1], 2.0 * c[2], 3.0 * c[3]], lo, hi, &mut cuts);
    cuts.push(hi);
    cuts.sort_by(f64::total_cmp);
    for w in cuts.windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        let (fa, fb) = (f(a), f(b));
        if fa == 0.0 {
            out.push(a);
            continue;
        }
        if fa.signum() == fb.signum() {
            continue;
        }
        for _ in 0..100 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if f(m).signum() == fa.signum() {
                a = m;
            } else {
                b = m;
            }
        }
        out.push(0.5 * (a + b));
    }
}

/// Knot times of `r` strictly inside (0, T).
fn breakpoints(r: &Reference, duration_s: f64, out: &mut Vec<f64>) {
    let inside = |t: f64| t > 0.0 && t < duration_s;
    match r {
        Reference::PiecewiseLinear { knots } => {
            out.extend(knots.iter().map(|k| k[0]).filter(|&t| inside(t)))
        }
        Reference::Spline(s) => out.extend(s.knots().map(|k| k.0).filter(|&t| inside(t))),
        Reference::Constant { .. } | Reference::Ramp { .. } | Reference::Sine { .. } => {}
    }
}

/// Largest |jerk| of `r` over all τ (for the Lipschitz margin of a grid).
fn jerk_bound(r: &Reference) -> f64 {
    match r {
        Reference::Sine {
            amplitude,
            period_s,
            ..
        } => amplitude.abs() * (std::f64::consts::TAU / period_s).powi(3),
        Reference::Spline(s) => {
            let knots: Vec<f64> = s.knots().map(|k| k.0).collect();
            knots
                .windows(2)
                .map(|w| (Cubic::of(r, w[0], w[1]).0[3] * 6.0).abs())
                .fold(0.0, f64::max)
        }
        Reference::Constant { .. } | Reference::Ramp { .. } | Reference::PiecewiseLinear { .. } => {
            0.0
        }
    }
}

const POSITION: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

/// The kinematics of `set` over τ ∈ [0, `duration_s`] (`duration_s` > 0, references valid).
pub fn kinematics(set: &ReferenceSet, duration_s: f64) -> Kinematics {
    let refs = set.axes();
    let mut axes = [None; 6];
    for axis in Axis::ALL {
        if let Some(r) = refs[axis.index()] {
            axes[axis.index()] = Some(axis_extent(r, duration_s));
        }
    }
    let position: Vec<&Reference> = POSITION.iter().filter_map(|a| refs[a.index()]).collect();
    let any_sine = refs
        .iter()
        .flatten()
        .any(|r| matches!(r, Reference::Sine { .. }));
    let (speed, accel, length_m) = if position.is_empty() {
        (
            Peak {
                value: 0.0,
                t_s: 0.0,
            },
            Peak {
                value: 0.0,
                t_s: 0.0,
            },
            0.0,
        )
    } else if position.iter().any(|r| matches!(r, Reference::Sine { .. })) {
        norms_on_grid(&position, duration_s)
    } else {
        norms_exact(&position, duration_s)
    };
    Kinematics {
        duration_s,
        axes,
        speed,
        accel,
        length_m,
        exact: !any_sine,
    }
}

/// The merged breakpoints of `refs` with 0 and T: the intervals on which each is one cubic.
fn intervals(refs: &[&Reference], duration_s: f64) -> Vec<f64> {
    let mut cuts = vec![0.0, duration_s];
    for r in refs {
        breakpoints(r, duration_s, &mut cuts);
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    cuts
}

fn axis_extent(r: &Reference, duration_s: f64) -> AxisExtent {
    let mut min = Peak::NONE;
    let mut max = Peak::NONE;
    let mut rate = Peak::NONE;
    let mut accel = Peak::NONE;
    if let Reference::Sine { period_s, .. } = r {
        // Exact values from the crests (shoal_agent::path::bounds); times from a grid.
        let b = bounds(r, duration_s).ok();
        let n = ((duration_s / (period_s / 400.0)).ceil() as usize).clamp(1, 200_000);
        let h = duration_s / n as f64;
        for k in 0..=n {
            let t = k as f64 * h;
            let s = r.sample(t);
            min.keep_max(-s.value, t);
            max.keep_max(s.value, t);
            rate.keep_max(s.rate.abs(), t);
            accel.keep_max(s.accel.abs(), t);
        }
        min.value = -min.value;
        if let Some(b) = b {
            min.value = b.min_value;
            max.value = b.max_value;
            rate.value = b.max_rate;
            accel.value = b.max_accel;
        }
        return AxisExtent {
            min,
            max,
            rate,
            accel,
        };
    }
    let cuts = intervals(&[r], duration_s);
    let mut roots = Vec::new();
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let half = (b - a) / 2.0;
        let c = Cubic::of(r, a, b);
        roots.clear();
        roots.extend([-half, half]);
        quadratic_roots(
            [c.0[1], 2.0 * c.0[2], 3.0 * c.0[3]],
            -half,
            half,
            &mut roots,
        );
        for &s in &roots {
            let v = c.value(s);
            min.keep_max(-v, a + half + s);
            max.keep_max(v, a + half + s);
        }
        roots.clear();
        roots.extend([-half, half]);
        if c.0[3] != 0.0 {
            let s = -c.0[2] / (3.0 * c.0[3]);
            if (-half..=half).contains(&s) {
                roots.push(s);
            }
        }
        for &s in &roots {
            rate.keep_max(c.rate(s).abs(), a + half + s);
        }
        for s in [-half, half] {
            accel.keep_max(c.accel(s).abs(), a + half + s);
        }
    }
    min.value = -min.value;
    AxisExtent {
        min,
        max,
        rate,
        accel,
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1], five points (exact for degree 9).
const GAUSS5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

fn norms_exact(refs: &[&Reference], duration_s: f64) -> (Peak, Peak, f64) {
    let mut speed = Peak::NONE;
    let mut accel = Peak::NONE;
    let mut length = 0.0;
    let cuts = intervals(refs, duration_s);
    let mut roots = Vec::new();
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let half = (b - a) / 2.0;
        let mid = a + half;
        let pieces: Vec<Cubic> = refs.iter().map(|r| Cubic::of(r, a, b)).collect();
        // Rate of each axis: v = c1 + 2c2·s + 3c3·s²; its derivative 2c2 + 6c3·s.
        // g = Σ v², g' = 2 Σ v·v' (a cubic).
        let mut dg = [0.0; 4];
        for p in &pieces {
            let v = [p.0[1], 2.0 * p.0[2], 3.0 * p.0[3]];
            let dv = [2.0 * p.0[2], 6.0 * p.0[3]];
            for (i, vi) in v.iter().enumerate() {
                for (j, dj) in dv.iter().enumerate() {
                    dg[i + j] += 2.0 * vi * dj;
                }
            }
        }
        roots.clear();
        roots.extend([-half, half]);
        cubic_roots(dg, -half, half, &mut roots);
        let speed_at = |s: f64| pieces.iter().map(|p| p.rate(s).powi(2)).sum::<f64>().sqrt();
        let accel_at = |s: f64| {
            pieces
                .iter()
                .map(|p| p.accel(s).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        for &s in &roots {
            speed.keep_max(speed_at(s), mid + s);
        }
        for s in [-half, half] {
            accel.keep_max(accel_at(s), mid + s);
        }
        length += GAUSS5
            .iter()
            .map(|&(x, w)| w * speed_at(x * half))
            .sum::<f64>()
            * half;
    }
    (speed, accel, length)
}

fn norms_on_grid(refs: &[&Reference], duration_s: f64) -> (Peak, Peak, f64) {
    let shortest_period = refs
        .iter()
        .filter_map(|r| match r {
            Reference::Sine { period_s, .. } => Some(*period_s),
            _ => None,
        })
        .fold(f64::INFINITY, f64::min);
    let n = ((duration_s / (shortest_period / 400.0)).ceil() as usize).clamp(1, 200_000);
    let h = duration_s / n as f64;
    let mut speed = Peak::NONE;
    let mut accel = Peak::NONE;
    let mut length = 0.0;
    let mut last = 0.0;
    let (mut accel_bound, mut jerk) = (0.0, 0.0);
    for r in refs {
        let b = bounds(r, duration_s).map_or(f64::INFINITY, |b| b.max_accel);
        accel_bound += b * b;
        let j = jerk_bound(r);
        jerk += j * j;
    }
    for k in 0..=n {
        let t = k as f64 * h;
        let (mut v2, mut a2) = (0.0, 0.0);
        for r in refs {
            let s = r.sample(t);
            v2 += s.rate * s.rate;
            a2 += s.accel * s.accel;
        }
        let v = v2.sqrt();
        speed.keep_max(v, t);
        accel.keep_max(a2.sqrt(), t);
        if k > 0 {
            length += 0.5 * (v + last) * h;
        }
        last = v;
    }
    // Between grid points the norms move by at most their Lipschitz constant times h/2; and
    // neither exceeds the norm of the per-axis suprema (exact for a single axis).
    let (mut rate_sups, mut accel_sups) = (0.0, 0.0);
    for r in refs {
        if let Ok(b) = bounds(r, duration_s) {
            rate_sups += b.max_rate * b.max_rate;
            accel_sups += b.max_accel * b.max_accel;
        } else {
            rate_sups = f64::INFINITY;
            accel_sups = f64::INFINITY;
        }
    }
    speed.value = (speed.value + accel_bound.sqrt() * h / 2.0).min(f64::sqrt(rate_sups));
    accel.value = (accel.value + f64::sqrt(jerk) * h / 2.0).min(f64::sqrt(accel_sups));
    (speed, accel, length)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use shoal_control::reference::{Spline, SplineBoundary};

    fn spline(knots: &[[f64; 2]]) -> Reference {
        Reference::Spline(Spline::new(knots, SplineBoundary::Clamped).unwrap())
    }

    /// The same quantities on a dense grid: never above the exact answer, and close to it.
    fn dense(set: &ReferenceSet, duration_s: f64, n: usize) -> (f64, f64) {
        let mut speed = 0.0f64;
        let mut accel = 0.0f64;
        for k in 0..=n {
            let t = duration_s * k as f64 / n as f64;
            let s = set.sample(t);
            let v: f64 = (0..3).map(|i| s.axes[i].rate.powi(2)).sum();
            let a: f64 = (0..3).map(|i| s.axes[i].accel.powi(2)).sum();
            speed = speed.max(v.sqrt());
            accel = accel.max(a.sqrt());
        }
        (speed, accel)
    }

    #[test]
    fn a_circle_of_splines_has_its_speed_not_the_sum_of_its_axes() {
        // A quarter circle of radius 2 m sampled every 0.1 rad, at 0.5 rad/s: speed ≈ 1 m/s,
        // where the per-axis bound √(sup ẋ² + sup ẏ²) would say ≈ 1.41.
        let knots = |f: fn(f64) -> f64| -> Vec<[f64; 2]> {
            (0..=40)
                .map(|k| {
                    let th = k as f64 * 0.1;
                    [th / 0.5, 2.0 * f(th)]
                })
                .collect()
        };
        let set = ReferenceSet {
            x: Some(spline(&knots(f64::cos))),
            y: Some(spline(&knots(f64::sin))),
            z: Some(Reference::Constant { value: 1.0 }),
            ..Default::default()
        };
        let k = kinematics(&set, 8.0);
        assert!(k.exact);
        let (speed, accel) = dense(&set, 8.0, 80_000);
        // A grid of step h misses at most sup|a|·h/2 of the speed.
        let h = 8.0 / 80_000.0;
        assert!(k.speed.value >= speed && k.speed.value - speed < k.accel.value * h / 2.0);
        assert!(k.accel.value >= accel - 1e-12 && k.accel.value - accel < 1e-6);
        // The interior of the arc runs at ≈ 1 m/s; the clamped ends start and stop it (and
        // overshoot doing so). The per-axis bound would say more than the exact speed.
        let mid = set.sample(4.0);
        let v = mid.axes[0].rate.hypot(mid.axes[1].rate);
        assert!((v - 1.0).abs() < 0.01, "{v}");
        let per_axis = k
            .axis(Axis::X)
            .unwrap()
            .rate
            .value
            .hypot(k.axis(Axis::Y).unwrap().rate.value);
        assert!(per_axis > k.speed.value * 1.2, "{per_axis} vs {k:?}");
        // Length: ≈ a quarter circle (π m) plus what the ends add.
        assert!((k.length_m - 8.0).abs() < 1.0, "{}", k.length_m);
    }

    #[test]
    fn piecewise_linear_rates_are_taken_between_knots() {
        let set = ReferenceSet {
            z: Some(shoal_control::reference::paper_depth_profile()),
            ..Default::default()
        };
        let k = kinematics(&set, 150.0);
        let z = k.axis(Axis::Z).unwrap();
        assert_eq!(z.max.value, 4.0);
        assert!((60.0..=70.0).contains(&z.max.t_s), "{z:?}");
        assert_eq!(z.min.value, 0.0);
        // Steepest piece: 4 m in 60 s (1/15 m/s) vs 1.5 m in 20 s (3/40 m/s).
        assert!((z.rate.value - 3.0 / 40.0).abs() < 1e-12, "{z:?}");
        assert!((k.speed.value - 3.0 / 40.0).abs() < 1e-12);
        assert_eq!(z.accel.value, 0.0);
        // Path length: 4 + 1.5 + 1.5 + 1 m.
        assert!((k.length_m - 8.0).abs() < 1e-9, "{}", k.length_m);
    }

    #[test]
    fn a_sine_is_bounded_from_above() {
        let [x, y, z] = shoal_control::reference::paper_spiral();
        let set = ReferenceSet {
            x: Some(x),
            y: Some(y),
            z: Some(z),
            ..Default::default()
        };
        let k = kinematics(&set, 10.0);
        assert!(!k.exact);
        // (sin 2t, cos 2t − 1, t): speed √(4 + 1) everywhere, accel 4.
        let true_speed = 5f64.sqrt();
        assert!(k.speed.value >= true_speed && k.speed.value < true_speed * 1.01);
        assert!(k.accel.value >= 4.0 && k.accel.value < 4.05, "{k:?}");
        assert!((k.length_m - 10.0 * true_speed).abs() < 1e-3);
        let x = k.axis(Axis::X).unwrap();
        assert_eq!((x.min.value, x.max.value), (-1.0, 1.0));
    }

    #[test]
    fn a_clamped_spline_holds_past_its_last_knot() {
        let set = ReferenceSet {
            x: Some(spline(&[[0.0, 0.0], [5.0, 2.0], [10.0, 1.0]])),
            ..Default::default()
        };
        // 10 s of knots, then a hold to 20 s: nothing moves after 10 s.
        let k = kinematics(&set, 20.0);
        assert!(k.speed.t_s < 10.0 && k.accel.t_s <= 10.0, "{k:?}");
        let (speed, accel) = dense(&set, 20.0, 200_000);
        assert!((k.speed.value - speed).abs() < 1e-6);
        assert!((k.accel.value - accel).abs() < 1e-9);
    }

    proptest! {
        /// Random splines on x, y, z: the exact speed and acceleration are never below a dense
        /// grid's and within what the grid can miss; the ranges enclose every grid value.
        #[test]
        fn exact_norms_enclose_a_dense_grid(
            vals in prop::collection::vec(prop::collection::vec(-5.0f64..5.0, 6), 3),
            steps in prop::collection::vec(0.5f64..3.0, 5),
            hold in 0.0f64..5.0,
        ) {
            let mut t = vec![0.0];
            for s in &steps { t.push(t.last().unwrap() + s); }
            let mk = |v: &Vec<f64>| spline(&t.iter().zip(v).map(|(&t, &v)| [t, v]).collect::<Vec<_>>());
            let set = ReferenceSet { x: Some(mk(&vals[0])), y: Some(mk(&vals[1])), z: Some(mk(&vals[2])), ..Default::default() };
            let dur = t.last().unwrap() + hold;
            let k = kinematics(&set, dur);
            let (speed, accel) = dense(&set, dur, 20_000);
            prop_assert!(k.speed.value >= speed - 1e-9, "{} < {}", k.speed.value, speed);
            prop_assert!(k.accel.value >= accel - 1e-9);
            // A grid of step h misses at most sup|a|·h/2 of the speed.
            prop_assert!(k.speed.value - speed <= k.accel.value * dur / 20_000.0 + 1e-9);
            for axis in POSITION {
                let e = k.axis(axis).unwrap();
                for j in 0..=2000 {
                    let tt = dur * j as f64 / 2000.0;
                    let v = set.sample(tt).axes[axis.index()].value;
                    prop_assert!(e.min.value <= v + 1e-9 && v <= e.max.value + 1e-9);
                }
            }
        }
    }
}

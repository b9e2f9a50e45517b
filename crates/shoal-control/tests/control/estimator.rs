//! Noise behaviour of the robust exact differentiator against a naive finite difference, on the
//! paper's depth sine z = 2 + 0.5 sin(2πt/20) with seeded Gaussian noise.

use shoal_control::{Discretization, RobustDifferentiator};

/// SplitMix64 + Box–Muller: a tiny deterministic Gaussian source.
struct Gauss(u64);

impl Gauss {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

struct Rms {
    red: f64,
    fd: f64,
}

/// RMS error of the derivative estimates over t ∈ [20, 120] s.
fn run(h: f64, noise_m: f64, lipschitz: f64, disc: Discretization, seed: u64) -> Rms {
    let w = std::f64::consts::TAU / 20.0;
    let mut g = Gauss(seed);
    let mut red = RobustDifferentiator::new(lipschitz).with_discretization(disc);
    let (mut prev, mut se_red, mut se_fd, mut n) = (None, 0.0, 0.0, 0usize);
    let steps = (120.0 / h) as usize;
    for k in 0..steps {
        let t = k as f64 * h;
        let f = 2.0 + 0.5 * (w * t).sin() + noise_m * g.normal();
        let truth = 0.5 * w * (w * t).cos();
        let d_red = red.update(h, f);
        let d_fd = prev.map_or(0.0, |p| (f - p) / h);
        prev = Some(f);
        if t >= 20.0 {
            se_red += (d_red - truth).powi(2);
            se_fd += (d_fd - truth).powi(2);
            n += 1;
        }
    }
    Rms {
        red: (se_red / n as f64).sqrt(),
        fd: (se_fd / n as f64).sqrt(),
    }
}

#[test]
fn differentiator_beats_finite_difference_on_a_noisy_sine() {
    // max |z̈| = 0.5 (2π/20)² = 0.049 m/s²; L = 0.1 m/s² by the tuning rule (≈ 2× the bound).
    // Measured RMS of the rate error (m/s), signal amplitude 0.157 m/s, seed 42:
    //   h = 0.18 s, σ = 5 mm:  RED implicit 0.0167, explicit 0.0198, finite difference 0.0396
    //   h = 0.01 s, σ = 5 mm:  RED implicit 0.0123, explicit 0.0119, finite difference 0.709
    //   h = 0.18 s, noise-free: RED implicit 0.0031 = FD 0.0031 — inside its band the implicit
    //   RED *is* the backward difference (deadbeat); outside it, ż1 is limited to λ0 L, which
    //   is what rejects the noise.
    let cases = [(0.18, 0.005, 0.025), (0.01, 0.005, 0.02)];
    for (h, noise, bound) in cases {
        for disc in [Discretization::Implicit, Discretization::ExplicitEuler] {
            let r = run(h, noise, 0.1, disc, 42);
            println!("h {h} σ {noise} {disc:?}: RED {:.4}, FD {:.4}", r.red, r.fd);
            assert!(r.red < bound, "RED rms {} ≥ {bound}", r.red);
            assert!(
                r.red * 1.8 < r.fd,
                "RED {} not clearly better than FD {}",
                r.red,
                r.fd
            );
        }
    }
    //   Explicit Euler noise-free: 0.0161 — its z1 steps by λ0 L h = 0.020 every sample
    //   (Levant's O(L h) accuracy, with chattering); the implicit form has none.
    let imp = run(0.18, 0.0, 0.1, Discretization::Implicit, 42);
    let exp = run(0.18, 0.0, 0.1, Discretization::ExplicitEuler, 42);
    println!(
        "h 0.18 noise-free: implicit {:.4}, explicit {:.4}, FD {:.4}",
        imp.red, exp.red, imp.fd
    );
    assert!(imp.red < 0.006 && imp.red <= imp.fd * 1.01);
    assert!(exp.red < 2.0 * 1.1 * 0.1 * 0.18 && exp.red > 2.0 * imp.red);
    // The seed does not matter.
    for seed in [1, 7, 1234] {
        let r = run(0.18, 0.005, 0.1, Discretization::Implicit, seed);
        assert!(
            r.red < 0.025 && r.red * 1.5 < r.fd,
            "seed {seed}: {} vs {}",
            r.red,
            r.fd
        );
    }
}

#[test]
fn too_small_a_lipschitz_constant_loses_exactness() {
    // L below the signal's |f̈| (0.049): the estimate can no longer follow. Measured: L = 0.01
    // gives 0.132 m/s noise-free RMS against 0.0031 with L = 0.1.
    let small = run(0.18, 0.0, 0.01, Discretization::Implicit, 3);
    let ok = run(0.18, 0.0, 0.1, Discretization::Implicit, 3);
    println!("L = 0.01: {:.4}; L = 0.1: {:.4}", small.red, ok.red);
    assert!(small.red > 5.0 * ok.red);
}

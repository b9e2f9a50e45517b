//! Velocity estimation for axes without a rate sensor (LIRMIA III's ż from the pressure depth;
//! ψ̇ when no gyro): Levant's first-order robust exact differentiator (RED, Levant 1998)
//!
//! ż0 = −λ1 L^½ |z0 − f|^½ sgn(z0 − f) + z1,   ż1 = −λ0 L sgn(z0 − f),
//!
//! which, for any signal whose second derivative is bounded by L, gives z0 = f and z1 = ḟ after a
//! finite time. With λ0 = 1.1, λ1 = 1.5 (Levant's values) it converges for every L-bounded f.
//!
//! The error s = z0 − f obeys a super-twisting system, so the same two discretizations as the
//! GSTA apply ([`Discretization`]): explicit Euler (Levant's own sampled form; accuracy
//! |z1 − ḟ| = O(L h) for any h, but z1 jumps by λ0 L h every sample) and the implicit Euler form,
//! solved in closed form with [`implicit_solve`] — chattering-free and exact for a ramp.
//!
//! **Tuning rule.** L is an upper bound of |f̈| over the motions the vehicle really makes (not
//! only the reference): too small and the estimate lags and loses exactness; too large and noise
//! of amplitude ε is amplified as |z1 − ḟ| ≈ c √(ε L) (c ≈ 2–5). For LIRMIA III's depth
//! (|z̈| ≲ 0.3 m/s² with 50 N of heave thrust on ≈ 86 kg) L = 0.5 m/s² is the default; for
//! yaw 2 rad/s². At low noise a plain finite difference is then no better: the differentiator's
//! advantage is that its noise error grows as √ε rather than ε/h.

use serde::{Deserialize, Serialize};

use crate::gsta::{Discretization, implicit_solve, sgn};
use crate::reference::wrap_angle;

/// Levant's first-order robust exact differentiator for one sampled signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustDifferentiator {
    /// Bound L on |f̈| (units of f per s²).
    pub lipschitz: f64,
    pub lambda0: f64,
    pub lambda1: f64,
    pub discretization: Discretization,
    /// The signal is an angle: the innovation wraps, z0 is kept in (−π, π].
    pub angular: bool,
    z0: f64,
    z1: f64,
    started: bool,
}

impl RobustDifferentiator {
    pub fn new(lipschitz: f64) -> Self {
        Self {
            lipschitz,
            lambda0: 1.1,
            lambda1: 1.5,
            discretization: Discretization::Implicit,
            angular: false,
            z0: 0.0,
            z1: 0.0,
            started: false,
        }
    }

    pub fn angular(mut self, yes: bool) -> Self {
        self.angular = yes;
        self
    }

    pub fn with_discretization(mut self, d: Discretization) -> Self {
        self.discretization = d;
        self
    }

    /// Starts (or restarts) from a known value and rate.
    pub fn reset(&mut self, value: f64, rate: f64) {
        self.z0 = value;
        self.z1 = rate;
        self.started = true;
    }

    /// The filtered value z0.
    pub fn value(&self) -> f64 {
        self.z0
    }

    /// The derivative estimate z1.
    pub fn rate(&self) -> f64 {
        self.z1
    }

    fn diff(&self, a: f64, b: f64) -> f64 {
        if self.angular {
            wrap_angle(a - b)
        } else {
            a - b
        }
    }

    /// Feeds the sample `f` taken `dt_s` after the previous one; returns the rate estimate.
    /// The first sample initialises z0 = f, z1 = 0. Allocation-free.
    pub fn update(&mut self, dt_s: f64, f: f64) -> f64 {
        if !self.started {
            self.reset(f, 0.0);
            return self.z1;
        }
        let h = dt_s;
        let k1 = self.lambda1 * self.lipschitz.sqrt();
        let k2 = self.lambda0 * self.lipschitz;
        match self.discretization {
            Discretization::ExplicitEuler => {
                // Levant's sampled form: correct with the newest sample, then integrate.
                let s = self.diff(self.z0, f);
                let v = -k1 * s.abs().sqrt() * sgn(s) + self.z1;
                self.z1 -= h * k2 * sgn(s);
                self.z0 += h * v;
            }
            // The semi-implicit GSTA variant has no counterpart here: both mean implicit.
            Discretization::Implicit | Discretization::SemiImplicit => {
                // s_k = z0_k − f_k with z0_k = z0 + h(−k1|s_k|^½ sgn s_k + z1_k),
                // z1_k = z1 − h k2 Sgn(s_k):  s_k + h k1 |s_k|^½ sgn s_k + h² k2 Sgn(s_k) ∋ q.
                let q = self.diff(self.z0 + h * self.z1, f);
                let (s, xi) = implicit_solve(q, h * k1, 0.0, h * h * k2);
                self.z1 -= h * k2 * xi;
                self.z0 = f + s;
            }
        }
        if self.angular {
            self.z0 = wrap_angle(self.z0);
        }
        self.z1
    }
}

/// Which differentiator settings the autopilot uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    /// L for positions (m/s²).
    #[serde(default = "default_l_lin")]
    pub position_lipschitz_m_s2: f64,
    /// L for angles (rad/s²).
    #[serde(default = "default_l_ang")]
    pub angle_lipschitz_rad_s2: f64,
    #[serde(default = "default_disc")]
    pub discretization: Discretization,
}

fn default_disc() -> Discretization {
    Discretization::Implicit
}

fn default_l_lin() -> f64 {
    0.5
}

fn default_l_ang() -> f64 {
    2.0
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            position_lipschitz_m_s2: default_l_lin(),
            angle_lipschitz_rad_s2: default_l_ang(),
            discretization: default_disc(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn implicit_differentiator_is_exact_on_a_ramp() {
        let mut d = RobustDifferentiator::new(1.0);
        for k in 0..200 {
            d.update(0.18, 0.3 * k as f64 * 0.18 + 1.0);
        }
        assert_relative_eq!(d.rate(), 0.3, epsilon = 1e-9);
    }

    #[test]
    fn angular_differentiator_crosses_pi() {
        let mut d = RobustDifferentiator::new(2.0).angular(true);
        let mut max_err = 0.0f64;
        for k in 0..400 {
            let t = k as f64 * 0.05;
            d.update(0.05, wrap_angle(3.0 + 0.5 * t));
            if t > 5.0 {
                max_err = max_err.max((d.rate() - 0.5).abs());
            }
        }
        assert!(max_err < 1e-6, "{max_err}");
    }
}

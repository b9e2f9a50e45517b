//! Block backstepping (paper §3.2, Corollary 1, eqs. 34–46).
//!
//! e1 = x_d − x, e2 = ẋ − ẋ_d − Γ e1 (eqs. 35, 38, 40),
//! u = G⁻¹ [ẍ_d + e1 − F − Γ(e2 + Γ e1) − Υ e2] (eq. 34),
//! closed loop ė1 = −Γ e1 − e2, ė2 = e1 − Υ e2 + ω (eq. 45): exponentially stable without ω,
//! ultimately bounded with it (‖e‖ ≤ μ = 2‖PB‖δ/λ_min(Q), eq. 54) — it does not reject a
//! disturbance the model does not carry, which is why F uses the full nominal model here
//! (damping and buoyancy compensated), unlike the GSTA.
//!
//! The law is static (no integrator), so it cannot wind up; it is only clamped.

use nalgebra::Vector6;
use serde::{Deserialize, Serialize};
use shoal_dynamics::{GimbalLock, Vehicle};

use crate::gsta::{AxisCommand, Command6};
use crate::plant::{AxisModel, Limit, ModelTerms, earth_errors};
use crate::reference::{RefSample, Targets, angle_error};

/// Gains of one BBSC axis: γ and υ (1/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BbscAxisGains {
    pub gamma: f64,
    pub upsilon: f64,
}

/// Diagonal 6-DOF gains Γ and Υ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BbscGains {
    pub gamma: [f64; 6],
    pub upsilon: [f64; 6],
}

impl BbscGains {
    pub fn axis(&self, i: usize) -> BbscAxisGains {
        BbscAxisGains {
            gamma: self.gamma[i],
            upsilon: self.upsilon[i],
        }
    }
}

/// The acceleration demand of eq. (34) for one axis: ẍ_d + e1 − F − γ(e2 + γ e1) − υ e2.
#[inline]
pub fn bbsc_acceleration(g: &BbscAxisGains, accel_d: f64, e1: f64, e2: f64, drift: f64) -> f64 {
    accel_d + e1 - drift - g.gamma * (e2 + g.gamma * e1) - g.upsilon * e2
}

/// The reduced single-axis BBSC law (yaw eq. 55, depth eq. 57) with F from the nominal model:
/// u = I [ẍ_d + e1 − γ(e2 + γ e1) − υ e2] + (d_lin + d_quad|ẋ|) ẋ + g.
/// Printed (55) agrees when N_r is the (negative) SNAME derivative; printed (57) agrees only if
/// W_B is read as W − B (the text says B − mg) with Z_w a positive magnitude.
#[derive(Debug, Clone, PartialEq)]
pub struct BbscAxis {
    pub gains: BbscAxisGains,
    pub model: AxisModel,
    /// Default: all (damping and restoring compensated).
    pub terms: ModelTerms,
    pub limit: Limit,
    pub angular: bool,
}

impl BbscAxis {
    pub fn new(gains: BbscAxisGains, model: AxisModel, angular: bool) -> Self {
        Self {
            gains,
            model,
            terms: ModelTerms::ALL,
            limit: Limit::NONE,
            angular,
        }
    }

    pub fn with_limit(mut self, l: Limit) -> Self {
        self.limit = l;
        self
    }

    pub fn with_terms(mut self, t: ModelTerms) -> Self {
        self.terms = t;
        self
    }

    /// One sample. Allocation-free; `dt_s` is unused (the law is static) but kept for symmetry.
    pub fn step(&mut self, _dt_s: f64, r: &RefSample, x: f64, x_dot: f64) -> AxisCommand {
        let e1 = if self.angular {
            angle_error(r.value, x)
        } else {
            r.value - x
        };
        let e2 = x_dot - r.rate - self.gains.gamma * e1;
        let f = self.model.drift(x_dot, self.terms);
        let u_cmd = self.model.inertia * bbsc_acceleration(&self.gains, r.accel, e1, e2, f);
        let (u, saturated) = self.limit.clamp(u_cmd);
        AxisCommand {
            u,
            saturated,
            error: e1,
            surface: e2,
            integration_frozen: false,
        }
    }
}

/// The full 6-DOF BBSC law (34) through the earth-frame model, F = drift(ALL) by default.
#[derive(Debug, Clone, PartialEq)]
pub struct Bbsc6 {
    pub gains: BbscGains,
    pub terms: ModelTerms,
    pub limits: [Limit; 6],
}

impl Bbsc6 {
    pub fn new(gains: BbscGains) -> Self {
        Self {
            gains,
            terms: ModelTerms::ALL,
            limits: [Limit::NONE; 6],
        }
    }

    pub fn with_terms(mut self, t: ModelTerms) -> Self {
        self.terms = t;
        self
    }

    pub fn with_limits(mut self, l: [Limit; 6]) -> Self {
        self.limits = l;
        self
    }

    /// One sample from pose η and body velocity ν. Allocation-free.
    pub fn step(
        &mut self,
        _dt_s: f64,
        vehicle: &Vehicle,
        targets: &Targets,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
    ) -> Result<Command6, GimbalLock> {
        let ef = vehicle.earth_frame(eta, nu)?;
        let (e1, e_dot) = earth_errors(targets, eta, &ef.eta_dot);
        let gamma = Vector6::from(self.gains.gamma);
        // e2 = η̇ − ẋ_d − Γ e1 = −ė − Γ e1.
        let e2 = -e_dot - gamma.component_mul(&e1);
        let f = ef.drift(self.terms.into());
        let a = Vector6::from_fn(|i, _| {
            bbsc_acceleration(
                &self.gains.axis(i),
                targets.axes[i].accel,
                e1[i],
                e2[i],
                f[i],
            )
        });
        let tau_cmd = ef.wrench_for_acceleration(&a);
        let mut tau = tau_cmd;
        let mut saturated = [false; 6];
        for j in 0..6 {
            (tau[j], saturated[j]) = self.limits[j].clamp(tau_cmd[j]);
        }
        Ok(Command6 {
            wrench_body: tau,
            saturated,
            error: e1,
            surface: e2,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn reduced_law_gives_the_closed_loop_of_eq_45() {
        // On the exact axis model, ė1 = −γe1 − e2 and ė2 = e1 − υe2 must hold for the
        // acceleration the law produces.
        let model = AxisModel {
            inertia: 86.3,
            linear_damping: 64.0,
            quadratic_damping: 368.0,
            restoring_n: 3.9,
        };
        let g = BbscAxisGains {
            gamma: 5.0,
            upsilon: 4.0,
        };
        let mut c = BbscAxis::new(g, model, false);
        let r = RefSample {
            value: 2.3,
            rate: 0.1,
            accel: -0.05,
        };
        let (x, x_dot) = (1.9, -0.2);
        let out = c.step(0.18, &r, x, x_dot);
        let x_ddot = model.drift(x_dot, ModelTerms::ALL) + out.u / model.inertia;
        let e1 = r.value - x;
        let e2 = x_dot - r.rate - g.gamma * e1;
        let e1_dot = r.rate - x_dot;
        let e2_dot = x_ddot - r.accel - g.gamma * e1_dot;
        assert_relative_eq!(e1_dot, -g.gamma * e1 - e2, epsilon = 1e-12);
        assert_relative_eq!(e2_dot, e1 - g.upsilon * e2, epsilon = 1e-12);
        // Positive buoyancy and upward motion are compensated by pushing down (+z in NED).
        let hold = c.step(0.18, &RefSample::hold(x), x, 0.0);
        assert_relative_eq!(hold.u, 3.9, epsilon = 1e-12);
    }
}

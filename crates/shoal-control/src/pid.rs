//! PID baseline — what an ArduSub depth-hold / heading-hold user compares against.
//!
//! u = Kp e + I + Kd D + u_ff with e = x_d − x, I = ∫ Ki e dt (the integral stores Ki·∫e, so a
//! gain change does not bump the output), and
//! * D = ẋ_d − ẋ ("on error", default): the reference rate is analytic and ẋ comes from the gyro
//!   or the estimator, so nothing is differentiated numerically and there is no derivative kick
//!   except a bounded one where a piecewise-linear reference changes slope; it tracks a moving
//!   reference without lag;
//! * D = −ẋ ("on measurement"): classic set-point regulation, never kicks, lags a moving
//!   reference.
//!
//! Feed-forward (optional): the restoring force g (buoyancy; for heave B − W when level) and the
//! reference acceleration times the inertia.
//!
//! Output clamp with anti-windup: conditional integration (clamping; the integral is not updated
//! when the output is limited and e would push it further), or back-calculation
//! I += dt (Ki e + (u_applied − u_unclamped)/T_t).

use serde::{Deserialize, Serialize};

use crate::gsta::AxisCommand;
use crate::plant::{AppliedFeedback, AxisModel, Limit};
use crate::reference::{RefSample, angle_error};

/// Gains of one axis (SI: N/m, N/(m·s), N·s/m, or N·m/rad … for angles).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidAxisGains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
}

impl PidAxisGains {
    /// Pole placement on inertia·ẍ + d ẋ = u: all three closed-loop poles at −ω_n, i.e.
    /// I s³ + (d + Kd) s² + Kp s + Ki = I (s + ω_n)³. Keep ω_n h ≲ 0.15 at sample period h.
    pub fn triple_pole(model: &AxisModel, omega_n: f64) -> Self {
        let i = model.inertia;
        Self {
            kp: 3.0 * i * omega_n * omega_n,
            ki: i * omega_n * omega_n * omega_n,
            kd: (3.0 * i * omega_n - model.linear_damping).max(0.0),
        }
    }
}

/// Per-axis PID gains for all six DOF.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    pub kp: [f64; 6],
    pub ki: [f64; 6],
    pub kd: [f64; 6],
}

impl PidGains {
    pub fn axis(&self, i: usize) -> PidAxisGains {
        PidAxisGains {
            kp: self.kp[i],
            ki: self.ki[i],
            kd: self.kd[i],
        }
    }

    pub fn set_axis(&mut self, i: usize, g: PidAxisGains) {
        self.kp[i] = g.kp;
        self.ki[i] = g.ki;
        self.kd[i] = g.kd;
    }
}

/// What the D term differentiates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DerivativeOn {
    #[default]
    Error,
    Measurement,
}

/// How the integral is kept from winding up.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum PidAntiWindup {
    /// Conditional integration.
    #[default]
    Clamping,
    /// I += dt (Ki e + (u_applied − u)/T_t).
    BackCalculation { tracking_time_s: f64 },
}

/// Feed-forward terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidFeedforward {
    /// Add the model's restoring force g (buoyancy).
    #[serde(default)]
    pub restoring: bool,
    /// Add inertia · ẍ_d.
    #[serde(default)]
    pub acceleration: bool,
}

/// Options shared by all PID axes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidOptions {
    #[serde(default)]
    pub derivative_on: DerivativeOn,
    #[serde(default)]
    pub anti_windup: PidAntiWindup,
    #[serde(default)]
    pub feedforward: PidFeedforward,
}

/// One PID axis.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisPid {
    pub gains: PidAxisGains,
    pub options: PidOptions,
    pub model: AxisModel,
    pub limit: Limit,
    pub angular: bool,
    integral: f64,
    feedback: Option<AppliedFeedback>,
}

impl AxisPid {
    pub fn new(gains: PidAxisGains, model: AxisModel, angular: bool) -> Self {
        Self {
            gains,
            options: PidOptions::default(),
            model,
            limit: Limit::NONE,
            angular,
            integral: 0.0,
            feedback: None,
        }
    }

    pub fn with_options(mut self, o: PidOptions) -> Self {
        self.options = o;
        self
    }

    pub fn with_limit(mut self, l: Limit) -> Self {
        self.limit = l;
        self
    }

    pub fn integral(&self) -> f64 {
        self.integral
    }

    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.feedback = None;
    }

    pub fn report_applied(&mut self, commanded: f64, applied: f64) {
        self.feedback = (commanded.is_finite() && applied.is_finite()).then_some(AppliedFeedback {
            cmd: commanded,
            applied,
        });
    }

    /// One sample. Allocation-free.
    pub fn step(&mut self, dt_s: f64, r: &RefSample, x: f64, x_dot: f64) -> AxisCommand {
        let g = self.gains;
        let e = if self.angular {
            angle_error(r.value, x)
        } else {
            r.value - x
        };
        let d = match self.options.derivative_on {
            DerivativeOn::Error => r.rate - x_dot,
            DerivativeOn::Measurement => -x_dot,
        };
        let mut ff = 0.0;
        if self.options.feedforward.restoring {
            ff += self.model.restoring_n;
        }
        if self.options.feedforward.acceleration {
            ff += self.model.inertia * r.accel;
        }
        let u_raw = g.kp * e + self.integral + g.kd * d + ff;
        let (u, saturated) = self.limit.clamp(u_raw);
        let u_eff = AppliedFeedback::effective(self.feedback.take(), u);
        let mut frozen = false;
        match self.options.anti_windup {
            PidAntiWindup::Clamping => {
                let di = dt_s * g.ki * e;
                // Freeze when the actuator is limiting and the update pushes further.
                if di * (u_raw - u_eff) > 0.0 {
                    frozen = true;
                } else {
                    self.integral += di;
                }
            }
            PidAntiWindup::BackCalculation { tracking_time_s } => {
                self.integral += dt_s * (g.ki * e + (u_eff - u_raw) / tracking_time_s);
            }
        }
        AxisCommand {
            u,
            saturated,
            error: e,
            surface: 0.0,
            integration_frozen: frozen,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn unit_pid(aw: PidAntiWindup) -> AxisPid {
        AxisPid::new(
            PidAxisGains {
                kp: 2.0,
                ki: 1.0,
                kd: 1.0,
            },
            AxisModel::UNIT,
            false,
        )
        .with_options(PidOptions {
            anti_windup: aw,
            ..PidOptions::default()
        })
        .with_limit(Limit::symmetric(1.0))
    }

    #[test]
    fn clamping_stops_the_integral_while_saturated() {
        let mut p = unit_pid(PidAntiWindup::Clamping);
        for _ in 0..50 {
            let c = p.step(0.1, &RefSample::hold(5.0), 0.0, 0.0);
            assert_eq!(c.u, 1.0);
        }
        assert_eq!(p.integral(), 0.0);
    }

    #[test]
    fn back_calculation_bounds_the_integral() {
        let mut p = unit_pid(PidAntiWindup::BackCalculation {
            tracking_time_s: 0.5,
        });
        for _ in 0..500 {
            p.step(0.01, &RefSample::hold(5.0), 0.0, 0.0);
        }
        // Fixed point: Ki e + (1 − (Kp e + I))/T_t = 0 → I = 1 − Kp e + T_t Ki e = 1 − 10 + 2.5.
        assert_relative_eq!(p.integral(), -6.5, epsilon = 1e-2);
    }

    #[test]
    fn triple_pole_design_places_the_poles() {
        let m = AxisModel {
            inertia: 2.0,
            linear_damping: 1.0,
            quadratic_damping: 0.0,
            restoring_n: 0.0,
        };
        let g = PidAxisGains::triple_pole(&m, 1.5);
        // I s³ + (d + Kd) s² + Kp s + Ki at s = −ω_n is zero (triple root).
        let s = -1.5f64;
        let p = 2.0 * s.powi(3) + (1.0 + g.kd) * s * s + g.kp * s + g.ki;
        assert_relative_eq!(p, 0.0, epsilon = 1e-12);
    }
}

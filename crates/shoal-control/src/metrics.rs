//! Per-axis tracking metrics: RMSE, IAE, max |e|, control effort ∫u² dt, chattering as the total
//! variation Σ|u_{k+1} − u_k|, and the time spent in saturation. Errors of angular axes are
//! accumulated in radians; [`AxisSummary::in_degrees`] converts for reports (effort and
//! chattering stay in N or N·m).

use serde::Serialize;

/// Accumulates one axis over a run. Allocation-free.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisMetrics {
    pub angular: bool,
    samples: u64,
    duration_s: f64,
    sum_e2_dt: f64,
    iae: f64,
    max_abs_e: f64,
    effort: f64,
    total_variation: f64,
    saturated_s: f64,
    last_u: Option<f64>,
}

/// What an [`AxisMetrics`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisSummary {
    /// Radians for angular axes unless converted.
    pub unit: &'static str,
    pub samples: u64,
    pub duration_s: f64,
    pub rmse: f64,
    /// ∫|e| dt (unit·s).
    pub iae: f64,
    pub max_abs_error: f64,
    /// ∫u² dt (N²·s or (N·m)²·s).
    pub effort: f64,
    /// Σ|u_{k+1} − u_k| (N or N·m).
    pub chattering: f64,
    pub saturated_s: f64,
}

impl AxisMetrics {
    pub fn new(angular: bool) -> Self {
        Self {
            angular,
            ..Self::default()
        }
    }

    /// Records one sample held for `dt_s`: error e (rad for angles), command u, saturation flag.
    /// Non-finite samples are ignored.
    pub fn record(&mut self, dt_s: f64, error: f64, u: f64, saturated: bool) {
        if !(dt_s.is_finite() && dt_s >= 0.0 && error.is_finite() && u.is_finite()) {
            return;
        }
        self.samples += 1;
        self.duration_s += dt_s;
        self.sum_e2_dt += error * error * dt_s;
        self.iae += error.abs() * dt_s;
        self.max_abs_e = self.max_abs_e.max(error.abs());
        self.effort += u * u * dt_s;
        if let Some(p) = self.last_u {
            self.total_variation += (u - p).abs();
        }
        self.last_u = Some(u);
        if saturated {
            self.saturated_s += dt_s;
        }
    }

    /// Time-weighted RMSE (equal to the plain RMSE at a fixed sample period).
    pub fn rmse(&self) -> f64 {
        if self.duration_s > 0.0 {
            (self.sum_e2_dt / self.duration_s).sqrt()
        } else {
            0.0
        }
    }

    pub fn summary(&self) -> AxisSummary {
        AxisSummary {
            unit: if self.angular { "rad" } else { "m" },
            samples: self.samples,
            duration_s: self.duration_s,
            rmse: self.rmse(),
            iae: self.iae,
            max_abs_error: self.max_abs_e,
            effort: self.effort,
            chattering: self.total_variation,
            saturated_s: self.saturated_s,
        }
    }
}

impl AxisSummary {
    /// Error metrics in degrees for an angular axis; unchanged otherwise.
    pub fn in_degrees(&self) -> Self {
        if self.unit != "rad" {
            return *self;
        }
        let k = 180.0 / std::f64::consts::PI;
        Self {
            unit: "deg",
            rmse: self.rmse * k,
            iae: self.iae * k,
            max_abs_error: self.max_abs_error * k,
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn metrics_of_a_known_sequence() {
        let mut m = AxisMetrics::new(true);
        for (e, u, s) in [(0.1, 1.0, false), (-0.1, 3.0, true), (0.2, 2.0, false)] {
            m.record(0.5, e, u, s);
        }
        let s = m.summary();
        assert_relative_eq!(
            s.rmse,
            ((0.01 + 0.01 + 0.04) / 3.0f64).sqrt(),
            epsilon = 1e-12
        );
        assert_relative_eq!(s.iae, 0.2, epsilon = 1e-12);
        assert_relative_eq!(s.max_abs_error, 0.2);
        assert_relative_eq!(s.effort, 7.0, epsilon = 1e-12);
        assert_relative_eq!(s.chattering, 3.0);
        assert_relative_eq!(s.saturated_s, 0.5);
        let d = s.in_degrees();
        assert_eq!(d.unit, "deg");
        assert_relative_eq!(d.max_abs_error, 0.2f64.to_degrees(), epsilon = 1e-12);
        assert_eq!(d.effort, s.effort);
        m.record(0.5, f64::NAN, 1.0, false);
        assert_eq!(m.summary().samples, 3);
    }
}

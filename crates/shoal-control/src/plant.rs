//! Model terms the controllers use: the single-axis model of the reduced depth/yaw laws
//! (paper §3.2, "C ≈ 0, M and D diagonal") and the choice of drift terms F(x) of eq. (7).

use serde::{Deserialize, Serialize};
use shoal_dynamics::{DriftTerms, Vehicle};

/// Which model terms enter the drift F(x) = −M⁻¹[C η̇ + D η̇ + g] (eq. 7) of a control law.
/// The paper's GSTA leaves damping and restoring forces to the sliding-mode term (§3.2, last
/// paragraph); its BBSC compensates them with the nominal model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelTerms {
    pub coriolis: bool,
    pub damping: bool,
    pub restoring: bool,
}

impl ModelTerms {
    pub const ALL: Self = Self {
        coriolis: true,
        damping: true,
        restoring: true,
    };
    pub const NONE: Self = Self {
        coriolis: false,
        damping: false,
        restoring: false,
    };
    /// The paper's GSTA: damping and buoyancy are disturbances. Coriolis (with the kinematic
    /// −M J⁻¹ J̇ part of C_η) is kept in the 6-DOF law (10); the reduced laws have none.
    pub const GSTA_PAPER: Self = Self {
        coriolis: true,
        damping: false,
        restoring: false,
    };
}

impl From<ModelTerms> for DriftTerms {
    fn from(t: ModelTerms) -> Self {
        DriftTerms {
            coriolis: t.coriolis,
            damping: t.damping,
            restoring: t.restoring,
        }
    }
}

/// Which inertia a reduced (single-axis) law multiplies by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InertiaModel {
    /// m (heave) and I_z (yaw) alone, as printed in laws (55)–(58). The default: the paper's
    /// Table 2 gains were tuned with it at 180 ms (with the added mass, BBSC's loop gain grows
    /// 2.4× in heave and chatters into saturation at that period; see docs/control.md).
    #[default]
    RigidBody,
    /// m + Z_ẇ and I_z + N_ṙ: what the vehicle really has to accelerate.
    WithAddedMass,
}

/// One axis of a decoupled model: inertia · ẍ = u − (d_lin + d_quad |ẋ|) ẋ − g + ω.
/// Damping coefficients are positive magnitudes (SNAME derivatives are their negatives);
/// `restoring_n` is the axis component of g(η) (for heave in NED: B − W when level, so positive
/// buoyancy pushes towards the surface).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisModel {
    /// kg or kg·m².
    pub inertia: f64,
    pub linear_damping: f64,
    pub quadratic_damping: f64,
    /// N or N·m, the g(η) component on this axis.
    pub restoring_n: f64,
}

impl AxisModel {
    /// A pure double integrator of unit inertia.
    pub const UNIT: Self = Self {
        inertia: 1.0,
        linear_damping: 0.0,
        quadratic_damping: 0.0,
        restoring_n: 0.0,
    };

    /// Axis `dof` of a vehicle (level attitude for the restoring term).
    pub fn from_vehicle(v: &Vehicle, dof: usize, inertia: InertiaModel) -> Self {
        let rb = v.m_rb[(dof, dof)];
        let inertia = match inertia {
            InertiaModel::RigidBody => rb,
            InertiaModel::WithAddedMass => rb + v.m_a[(dof, dof)],
        };
        let g = v.restoring(&nalgebra::Vector6::zeros(), v.buoyancy_n);
        Self {
            inertia,
            linear_damping: v.linear_damping[dof],
            quadratic_damping: v.quadratic_damping[dof],
            restoring_n: g[dof],
        }
    }

    /// F(ẋ) of eq. (7) for this axis, in units of acceleration.
    pub fn drift(&self, rate: f64, terms: ModelTerms) -> f64 {
        let mut f = 0.0;
        if terms.damping {
            f += (self.linear_damping + self.quadratic_damping * rate.abs()) * rate;
        }
        if terms.restoring {
            f += self.restoring_n;
        }
        -f / self.inertia
    }
}

/// Lower and upper limits of one actuated quantity (N or N·m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limit {
    pub lower: f64,
    pub upper: f64,
}

impl Limit {
    pub const NONE: Self = Self {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
    };

    pub fn symmetric(max: f64) -> Self {
        Self {
            lower: -max,
            upper: max,
        }
    }

    /// Clamps `u`; returns the clamped value and whether it was cut.
    pub fn clamp(&self, u: f64) -> (f64, bool) {
        let c = u.clamp(self.lower, self.upper);
        (c, c != u)
    }

    pub fn is_valid(&self) -> bool {
        !self.lower.is_nan() && !self.upper.is_nan() && self.lower <= 0.0 && self.upper >= 0.0
    }
}

/// Earth-frame tracking errors e = x_d − η and ė = ẋ_d − η̇ (eq. 9); the attitude errors wrap
/// to (−π, π].
pub fn earth_errors(
    targets: &crate::reference::Targets,
    eta: &nalgebra::Vector6<f64>,
    eta_dot: &nalgebra::Vector6<f64>,
) -> (nalgebra::Vector6<f64>, nalgebra::Vector6<f64>) {
    let mut e = nalgebra::Vector6::zeros();
    let mut e_dot = nalgebra::Vector6::zeros();
    for i in 0..6 {
        let r = &targets.axes[i];
        e[i] = if crate::reference::axis::is_angle(i) {
            crate::reference::angle_error(r.value, eta[i])
        } else {
            r.value - eta[i]
        };
        e_dot[i] = r.rate - eta_dot[i];
    }
    (e, e_dot)
}

/// Conditional-integration bookkeeping shared by the integrating laws (GSTA, PID).
///
/// The actuator limit seen by an integrator is the tighter of (a) the configured limit, applied
/// to the output here, and (b) what the actuators really delivered at the previous step (reported
/// by the caller, e.g. `Allocation::achieved` after thruster saturation): if the last command was
/// cut to `applied` in one direction and the new command goes beyond `applied` in that same
/// direction, the integrator is treated as saturated.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct AppliedFeedback {
    pub cmd: f64,
    pub applied: f64,
}

impl AppliedFeedback {
    /// The value an integrator should consider applied for output `u_out`.
    pub fn effective(fb: Option<Self>, u_out: f64) -> f64 {
        let Some(fb) = fb else { return u_out };
        let d = fb.cmd - fb.applied;
        let tol = 1e-9 * (1.0 + fb.cmd.abs());
        if (d > tol && u_out > fb.applied) || (d < -tol && u_out < fb.applied) {
            fb.applied
        } else {
            u_out
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lirmia_heave_model_carries_its_positive_buoyancy() {
        let v = Vehicle::builtin("lirmia3").unwrap();
        let m = AxisModel::from_vehicle(&v, 2, InertiaModel::WithAddedMass);
        assert!((m.inertia - (35.8 + 50.49)).abs() < 1e-9);
        // ≈ +3.9 N of net buoyancy (B − W) acts upwards: g_z = B − W > 0, F = −g_z/m < 0.
        assert!((m.restoring_n - 3.9).abs() < 0.2, "{}", m.restoring_n);
        assert!(m.drift(0.0, ModelTerms::ALL) < 0.0);
        assert_eq!(m.drift(0.3, ModelTerms::NONE), 0.0);
        let rb = AxisModel::from_vehicle(&v, 5, InertiaModel::RigidBody);
        assert!((rb.inertia - 2.536).abs() < 1e-9);
    }
}

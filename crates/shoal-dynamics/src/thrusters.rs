//! Thrusters: geometry → allocation matrix, wrench allocation with saturation, thrust curves,
//! and a first-order motor lag.

use nalgebra::{DMatrix, DVector, Vector3, Vector6};

use crate::params::{STANDARD_GRAVITY_M_S2, ThrustCurveParams, ThrusterParams};

/// How a vehicle is driven: the same for the tank that simulates it and the agent that
/// steers it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Actuator {
    /// The vehicle's own thrusters (`params.thrusters`): commands in N per thruster, saturated
    /// to each thruster's limits and passed through its first-order motor lag every substep.
    /// A thruster above the surface gives no thrust.
    #[default]
    Thrusters,
    /// An ideal, unsaturated, lag-free body wrench τ (the paper's 6-DOF simulations). It is
    /// scaled by the submerged fraction of the hull, so that it cannot lift a vehicle out of
    /// the water.
    IdealWrench,
}

/// One thruster, in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Thruster {
    pub name: String,
    pub position_m: Vector3<f64>,
    /// Unit direction of positive thrust, body frame.
    pub direction: Vector3<f64>,
    pub max_forward_n: f64,
    pub max_reverse_n: f64,
    pub time_constant_s: f64,
    pub curve: Option<ThrustCurve>,
}

impl Thruster {
    pub fn from_params(p: &ThrusterParams) -> Self {
        let d = Vector3::from(p.direction);
        Self {
            name: p.name.clone(),
            position_m: Vector3::from(p.position_m),
            direction: d / d.norm(),
            max_forward_n: p.max_forward_n,
            max_reverse_n: p.max_reverse_n,
            time_constant_s: p.time_constant_s,
            curve: p.curve.as_ref().map(ThrustCurve::from_params),
        }
    }

    /// The wrench per newton of thrust: (d, r × d).
    pub fn wrench_column(&self) -> Vector6<f64> {
        let m = self.position_m.cross(&self.direction);
        Vector6::new(
            self.direction.x,
            self.direction.y,
            self.direction.z,
            m.x,
            m.y,
            m.z,
        )
    }

    /// The motor lag's step factor 1 − e^{−dt/T} (1 without lag).
    pub fn lag_factor(&self, dt_s: f64) -> f64 {
        if self.time_constant_s > 0.0 {
            1.0 - (-dt_s / self.time_constant_s).exp()
        } else {
            1.0
        }
    }

    /// Clamps a thrust to [−max_reverse, max_forward]; non-finite input gives 0.
    pub fn saturate(&self, thrust_n: f64) -> f64 {
        if !thrust_n.is_finite() {
            return 0.0;
        }
        thrust_n.clamp(-self.max_reverse_n, self.max_forward_n)
    }
}

/// A measured command → thrust table, linearly interpolated and clamped at its ends.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrustCurve {
    pub pwm_us: Vec<f64>,
    pub thrust_n: Vec<f64>,
}

impl ThrustCurve {
    pub fn from_params(p: &ThrustCurveParams) -> Self {
        Self {
            pwm_us: p.pwm_us.clone(),
            thrust_n: p
                .thrust_kgf
                .iter()
                .map(|k| k * STANDARD_GRAVITY_M_S2)
                .collect(),
        }
    }

    /// Thrust for a PWM pulse width.
    pub fn thrust_n(&self, pwm_us: f64) -> f64 {
        interpolate(&self.pwm_us, &self.thrust_n, pwm_us)
    }

    /// The PWM pulse width that gives `thrust_n` (the deadband maps 0 N to its centre).
    pub fn pwm_us(&self, thrust_n: f64) -> f64 {
        if thrust_n == 0.0 {
            let lo = self.thrust_n.iter().position(|&t| t >= 0.0).unwrap_or(0);
            let hi = self
                .thrust_n
                .iter()
                .rposition(|&t| t <= 0.0)
                .unwrap_or(self.thrust_n.len() - 1);
            return 0.5 * (self.pwm_us[lo] + self.pwm_us[hi]);
        }
        // Thrust is monotone non-decreasing in PWM: invert piecewise, skipping flat pieces.
        let (xs, ys) = (&self.thrust_n, &self.pwm_us);
        if thrust_n <= xs[0] {
            return ys[0];
        }
        let last = xs.len() - 1;
        if thrust_n >= xs[last] {
            return ys[last];
        }
        for i in 0..last {
            let (a, b) = (xs[i], xs[i + 1]);
            if b > a && thrust_n >= a && thrust_n <= b {
                return ys[i] + (ys[i + 1] - ys[i]) * (thrust_n - a) / (b - a);
            }
        }
        ys[last]
    }
}

fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if x <= xs[0] {
        return ys[0];
    }
    let last = xs.len() - 1;
    if x >= xs[last] {
        return ys[last];
    }
    let i = xs.partition_point(|&v| v <= x) - 1;
    ys[i] + (ys[i + 1] - ys[i]) * (x - xs[i]) / (xs[i + 1] - xs[i])
}

/// What an allocation delivered.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    /// Thrust per thruster, within limits.
    pub thrust_n: DVector<f64>,
    /// The wrench those thrusts give, B f.
    pub achieved: Vector6<f64>,
    /// Thrusters held at a limit.
    pub saturated: Vec<bool>,
}

impl Allocation {
    pub fn any_saturated(&self) -> bool {
        self.saturated.iter().any(|&s| s)
    }
}

/// A vehicle's thrusters and its allocation matrix B (6 × n), τ = B f.
#[derive(Debug, Clone)]
pub struct ThrusterSet {
    pub thrusters: Vec<Thruster>,
    pub allocation_matrix: DMatrix<f64>,
    /// Wrench components that the thrusters can produce at all (rank of B over each axis).
    pub actuated: [bool; 6],
    /// B⁺, for the first pass of [`ThrusterSet::allocate`] (no thruster fixed yet): one SVD per
    /// vehicle instead of one per control step.
    pinv: DMatrix<f64>,
}

impl ThrusterSet {
    pub fn new(thrusters: Vec<Thruster>) -> Self {
        let n = thrusters.len();
        let mut b = DMatrix::zeros(6, n);
        for (j, t) in thrusters.iter().enumerate() {
            b.set_column(j, &t.wrench_column());
        }
        let mut actuated = [false; 6];
        let pinv = pseudo_inverse(&b);
        if n > 0 {
            // An axis is actuated when some thrust vector produces a pure wrench along it.
            for (i, a) in actuated.iter_mut().enumerate() {
                let mut e = DVector::zeros(6);
                e[i] = 1.0;
                let back = &b * (&pinv * &e);
                *a = (back - e).norm() < 1e-6;
            }
        }
        Self {
            thrusters,
            allocation_matrix: b,
            actuated,
            pinv,
        }
    }

    pub fn from_params(params: &[ThrusterParams]) -> Self {
        Self::new(params.iter().map(Thruster::from_params).collect())
    }

    pub fn len(&self) -> usize {
        self.thrusters.len()
    }

    pub fn is_empty(&self) -> bool {
        self.thrusters.is_empty()
    }

    /// τ = B f.
    pub fn wrench(&self, thrust_n: &DVector<f64>) -> Vector6<f64> {
        let w = &self.allocation_matrix * thrust_n;
        Vector6::from_iterator(w.iter().copied())
    }

    /// Allocates a wanted wrench by the *redistributed pseudo-inverse*: f = B⁺ τ; thrusters past
    /// a limit are fixed at it and what remains, τ − B_sat f_sat, is re-allocated over the free
    /// thrusters, until none saturates or all are fixed. Without saturation this is the
    /// minimum-norm exact allocation. Under saturation, what is lost is the least-squares residual
    /// over the still-free thrusters: an axis served by its own thrusters (LIRMIA III's heave and
    /// yaw pairs) keeps its full wrench while another axis saturates. Components along
    /// unactuated axes are dropped (least squares). Non-finite requests give zero thrust.
    pub fn allocate(&self, wanted: &Vector6<f64>) -> Allocation {
        let n = self.len();
        let mut thrust = DVector::zeros(n);
        let mut fixed = vec![false; n];
        if n == 0 || !wanted.iter().all(|x| x.is_finite()) {
            return Allocation {
                achieved: self.wrench(&thrust),
                thrust_n: thrust,
                saturated: fixed,
            };
        }
        let wanted = DVector::from_iterator(6, wanted.iter().copied());
        for _ in 0..n {
            let free: Vec<usize> = (0..n).filter(|&j| !fixed[j]).collect();
            if free.is_empty() {
                break;
            }
            let mut residual = wanted.clone();
            for j in (0..n).filter(|&j| fixed[j]) {
                residual -= self.allocation_matrix.column(j) * thrust[j];
            }
            let f_free = if free.len() == n {
                &self.pinv * residual
            } else {
                pseudo_inverse(&self.allocation_matrix.select_columns(free.iter())) * residual
            };
            let mut newly_fixed = false;
            for (k, &j) in free.iter().enumerate() {
                let limited = self.thrusters[j].saturate(f_free[k]);
                thrust[j] = limited;
                if (limited - f_free[k]).abs() > 1e-12 {
                    fixed[j] = true;
                    newly_fixed = true;
                }
            }
            if !newly_fixed {
                break;
            }
        }
        Allocation {
            achieved: self.wrench(&thrust),
            thrust_n: thrust,
            saturated: fixed,
        }
    }

    /// First-order motor lag, exact for a held command: f ← f + (1 − e^{−dt/T}) (f_cmd − f).
    pub fn lag(&self, actual: &mut DVector<f64>, commanded: &DVector<f64>, dt_s: f64) {
        for (j, t) in self.thrusters.iter().enumerate() {
            self.lag_one(j, actual, commanded, t.lag_factor(dt_s));
        }
    }

    /// [`ThrusterSet::lag`] with each thruster's [`Thruster::lag_factor`] for `dt_s` computed
    /// once (a fixed-step simulator saves one `exp` per thruster and step); the same result,
    /// bit for bit.
    pub fn lag_with_factors(
        &self,
        actual: &mut DVector<f64>,
        commanded: &DVector<f64>,
        factors: &[f64],
    ) {
        for (j, &a) in factors.iter().enumerate().take(self.thrusters.len()) {
            self.lag_one(j, actual, commanded, a);
        }
    }

    /// Every thruster's [`Thruster::lag_factor`] for a step of `dt_s`.
    pub fn lag_factors(&self, dt_s: f64) -> Vec<f64> {
        self.thrusters.iter().map(|t| t.lag_factor(dt_s)).collect()
    }

    #[inline]
    fn lag_one(&self, j: usize, actual: &mut DVector<f64>, commanded: &DVector<f64>, a: f64) {
        let cmd = self.thrusters[j].saturate(commanded[j]);
        actual[j] += a * (cmd - actual[j]);
    }
}

/// Moore–Penrose pseudo-inverse by SVD.
fn pseudo_inverse(b: &DMatrix<f64>) -> DMatrix<f64> {
    b.clone()
        .pseudo_inverse(1e-10)
        .unwrap_or_else(|_| DMatrix::zeros(b.ncols(), b.nrows()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::VehicleParams;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn set(id: &str) -> ThrusterSet {
        ThrusterSet::from_params(&VehicleParams::builtin(id).unwrap().thrusters)
    }

    #[test]
    fn actuated_axes() {
        assert_eq!(set("bluerov2-heavy").actuated, [true; 6]);
        // LIRMIA III: surge, heave, pitch and yaw; sway and roll are not actuated.
        assert_eq!(
            set("lirmia3").actuated,
            [true, false, true, false, true, true]
        );
    }

    proptest! {
        #[test]
        fn allocation_then_forward_map_returns_the_wrench(
            f in proptest::array::uniform3(-20.0f64..20.0),
            m in proptest::array::uniform3(-2.0f64..2.0),
        ) {
            let s = set("bluerov2-heavy");
            let w = Vector6::new(f[0], f[1], f[2], m[0], m[1], m[2]);
            let a = s.allocate(&w);
            prop_assert!(!a.any_saturated());
            prop_assert!((a.achieved - w).norm() < 1e-9);
        }

        #[test]
        fn allocation_never_exceeds_limits(w in proptest::array::uniform6(-1e4f64..1e4)) {
            for id in ["bluerov2-heavy", "lirmia3"] {
                let s = set(id);
                let a = s.allocate(&Vector6::from(w));
                for (t, f) in s.thrusters.iter().zip(a.thrust_n.iter()) {
                    prop_assert!(f.is_finite() && *f <= t.max_forward_n + 1e-9 && *f >= -t.max_reverse_n - 1e-9);
                }
            }
        }
    }

    #[test]
    fn saturated_heave_does_not_cost_lirmia_its_yaw() {
        let s = set("lirmia3");
        let a = s.allocate(&Vector6::new(0.0, 0.0, 500.0, 0.0, 0.0, 3.0));
        assert!(a.any_saturated());
        assert_relative_eq!(a.achieved[2], 50.0, epsilon = 1e-9);
        assert_relative_eq!(a.achieved[5], 3.0, epsilon = 1e-9);
    }

    #[test]
    fn unactuated_roll_is_dropped_not_faked() {
        let s = set("lirmia3");
        let a = s.allocate(&Vector6::new(0.0, 0.0, 10.0, 5.0, 0.0, 0.0));
        assert_relative_eq!(a.achieved[2], 10.0, epsilon = 1e-9);
        assert_relative_eq!(a.achieved[3], 0.0, epsilon = 1e-12);
    }

    #[test]
    fn t200_curve_round_trips_and_has_a_deadband() {
        let s = set("bluerov2-heavy");
        let c = s.thrusters[0].curve.as_ref().unwrap();
        assert_relative_eq!(c.thrust_n(1500.0), 0.0);
        assert_relative_eq!(c.thrust_n(1900.0), 5.25 * STANDARD_GRAVITY_M_S2);
        assert_relative_eq!(c.pwm_us(0.0), 1500.0);
        for f in [-30.0, -5.0, 3.0, 20.0, 45.0] {
            assert_relative_eq!(c.thrust_n(c.pwm_us(f)), f, epsilon = 1e-9);
        }
    }

    #[test]
    fn motor_lag_reaches_63_percent_after_one_time_constant() {
        let s = set("lirmia3");
        let mut f = DVector::zeros(4);
        let cmd = DVector::from_element(4, 10.0);
        for _ in 0..10 {
            s.lag(&mut f, &cmd, 0.01);
        }
        assert_relative_eq!(f[0], 10.0 * (1.0 - (-1.0f64).exp()), epsilon = 1e-9);
    }
}

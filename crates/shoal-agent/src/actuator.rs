//! Actuator faults, sans-I/O. Two rules, over a sliding window of `actuator_window_s`:
//!
//! **The model rule** (a vehicle with thrusters and a body-velocity measurement, DVL and
//! gyros): the wrench the vehicle's own model cannot explain, and whether one thruster's loss
//! explains it. The model (the vehicle file: M, C, D, g and the thrusters' columns B) says
//! M ν̇ = B u − C(ν)ν − D(ν)ν − g(η) + τ_ext. Integrated over the window, with u the thrust
//! commanded (held until the next step) and ν, η the measurements:
//!
//! ```text
//!   r = [ M (ν(t₁) − ν(t₀)) − ∫ (B u − C(ν)ν − D(ν)ν − g(η)) dt ] / (t₁ − t₀)
//! ```
//!
//! is the window's mean unexplained wrench. A thruster j that gives nothing leaves
//! r = −B_j ū_j (ū_j its mean command); a current, a tether or a collision leaves a wrench in
//! another direction. So: the thrust thruster j did not give is the least-squares
//! ℓ_j = −⟨r, B_j⟩ / ⟨B_j, B_j⟩, with ⟨a, b⟩ = Σ aᵢbᵢwᵢ (w = 1 for forces, 1/L² for moments, L
//! the farthest thruster from the origin: a newton at the lever arm weighs a newton), and its
//! fit ⟨r, B_j⟩² / (⟨B_j, B_j⟩ ⟨r, r⟩) is the share of r it explains. The thruster is flagged
//! when |ℓ_j| ≥ `actuator_min_lost_thrust_n` (2 N), ℓ_j / ū_j is between
//! `actuator_min_loss_fraction` (0.5) and 1.5 (a thruster cannot lose more than its whole
//! command; the half is room for model error), and the fit is at least `actuator_min_fit`
//! (0.8). Means over the window, not samples: sensor noise averages out, and a GSTA law
//! chattering at its thrust limit is explained by the model whatever it commands. The motors'
//! lag is modelled (each thruster's `time_constant_s`, 0.1 s on a T200): a lagged motor gives
//! y with τ ẏ = u − y, so ∫ y = ∫ u − τ (y(t₁) − y(t₀)); without that term, GSTA's chatter of
//! tens of newtons left 1–2.5 N of unexplained wrench on a healthy BlueROV2 (with it, 0.21 N
//! at most over a 60 s run of `scenarios/fleet/dead-thruster/tank.toml` in lockstep, both
//! vehicles). Over a real-time link the healthy GSTA BlueROV2 of `scenarios/fleet/dead-thruster`
//! showed up to 1.2 N (mean 0.3 N): the commands' arrival jitter and the phase between the
//! agent's timer and the velocity samples smear a little of the chatter into the means. Hence
//! the 2 N minimum. On the BlueROV2 Heavy, a horizontal thruster's column has a yaw moment of
//! 0.19 N·m per newton besides its 45° force, so a steady sideways push (a current across the
//! track) fits any one thruster by a quarter at most.
//!
//! What it cannot see: a thruster that carries less than the minimum. The BlueROV2 Heavy is
//! 0.98 N heavier than the water it displaces, so hovering, each of its four vertical
//! thrusters carries about 0.25 N and the horizontal ones nothing: one of them dead leaves a
//! residual below the minimum until the vehicle moves. In the 0.25 m/s survey transit a
//! horizontal one carries about 4.3 N (surge drag 13.7·0.25 + 141·0.25² = 12.2 N over four
//! thrusters at 45°), and the vertical ones 1.9–2.4 N: the horizontal thrusters sit 0.085 m
//! above the origin, and the vertical ones (0.12 m fore and aft) trim their 1.0 N·m of pitch.
//! So in that transit a dead horizontal or front vertical thruster is found, a rear vertical
//! one (1.9 N, pushing down) only once the others' compensation makes it ask for more.
//!
//! **The saturation rule** (every vehicle): per tracked axis, the axis was saturated in at
//! least `actuator_saturated_fraction` of the window's control steps, and its |e| grew over
//! the window by at least the axis's minimum (`actuator_min_error_m` / `_rad`): the mean |e|
//! of the window's last quarter exceeds that of its first quarter by that much. A vehicle that
//! chatters at saturation around a steady error is not losing; one whose thrusters cannot hold
//! it is. Saturation alone is normal (LIRMIA III saturates heave at the crests of the paper's
//! depth sine, up to a third of the run: `shoal run scenarios/paper/depth-sine.toml`, column
//! `sat (s)`). The defaults (5 s, 90 %, 0.1 m, 0.1 rad) are ten times the paper's 0.5 s hand
//! push, and a growth of twice the paper's RMSE. Where the model rule runs, the saturation
//! rule also needs the model's unexplained wrench on that axis to be at least the model
//! rule's minimum (in N, or N·m over L) and at least half the mean |B u| on that axis: a load
//! the saturated thrusters lose against is at least what they push, while a saturated axis
//! the model explains is the law's own limit cycle, not the actuators'. The BlueROV2 on the
//! spiral scenario's GSTA gains chatters in yaw at its limit (tens of N·m each step) with a
//! mean |e| growing from 0.000–0.035 to 0.10–0.16 rad, which the saturation rule alone flagged
//! in 5 of 16 healthy vehicle-runs (docs/missions.md, "Fleet scenarios"); a real-time link's
//! timing smears a few per cent of that chatter into the residual (0.66 N·m of yaw measured
//! on a healthy vehicle, when the real-time tank still applied only a period's newest command).
//! Without a velocity measurement (LIRMIA III) the saturation rule runs alone.
//!
//! The default response is `carry_on` (flagged in telemetry, raised by the shore): the
//! saturation rule also trips on a vehicle that cannot follow its path for reasons other than
//! its thrusters — `shoal sweep` found BBSC with one period of computation delay and a nominal
//! model erring towards less damping saturating without converging — and the model rule on a
//! real vehicle rests on a model that is only as good as its file, so stopping a mission on it
//! is the operator's choice (`on_actuator_fault = "hold"`, `"surface"` or `"stop"`).
//!
//! The fault is latched until the operator's `resume`.

use std::collections::VecDeque;

use nalgebra::Vector6;
use shoal_dynamics::{ThrusterSet, Vehicle};
use shoal_msgs::{ActuatorFault, Axis};

use crate::failsafe::FailsafeConfig;

/// The largest share of its mean command a thruster can be found to have lost (see the
/// module docs).
const MAX_LOSS_FRACTION: f64 = 1.5;

/// What the model rule knows of the vehicle: its model and its thrusters' wrench columns.
#[derive(Debug, Clone)]
pub struct VehicleModel {
    vehicle: Vehicle,
    columns: Vec<Vector6<f64>>,
    names: Vec<String>,
    /// Each thruster's motor time constant, s.
    time_constants_s: Vec<f64>,
    /// L: the farthest thruster from the body origin, m (the moments' weight is 1/L²).
    lever_m: f64,
}

impl VehicleModel {
    /// `None` for a vehicle without thrusters (an ideal wrench actuator has none to lose).
    pub fn new(vehicle: Vehicle, thrusters: &ThrusterSet) -> Option<Self> {
        if thrusters.is_empty() {
            return None;
        }
        let lever_m = (thrusters.thrusters.iter())
            .map(|t| t.position_m.norm())
            .fold(0.0, f64::max);
        Some(Self {
            vehicle,
            columns: thrusters
                .thrusters
                .iter()
                .map(|t| t.wrench_column())
                .collect(),
            names: thrusters.thrusters.iter().map(|t| t.name.clone()).collect(),
            time_constants_s: (thrusters.thrusters.iter())
                .map(|t| t.time_constant_s.max(0.0))
                .collect(),
            lever_m: if lever_m > 1e-6 { lever_m } else { 1.0 },
        })
    }

    /// M ν̇ as the model has it: B u − C(ν)ν − D(ν)ν − g(η).
    fn expected(&self, thrust_n: &[f64], pose: &Vector6<f64>, nu: &Vector6<f64>) -> Vector6<f64> {
        let v = &self.vehicle;
        let mut w = -v.coriolis_vector(nu, nu)
            - v.damping_vector(nu, &Vector6::repeat(1.0))
            - v.restoring(pose, v.buoyancy_n);
        for (c, &u) in self.columns.iter().zip(thrust_n) {
            w += c * u;
        }
        w
    }

    fn weight(&self, i: usize) -> f64 {
        if i < 3 {
            1.0
        } else {
            1.0 / (self.lever_m * self.lever_m)
        }
    }

    fn dot(&self, a: &Vector6<f64>, b: &Vector6<f64>) -> f64 {
        (0..6).map(|i| a[i] * b[i] * self.weight(i)).sum()
    }
}

/// What one control step gives the monitor.
#[derive(Debug, Clone, Copy)]
pub struct Input<'a> {
    pub t_s: f64,
    /// Per axis (η order): tracked by the current directive.
    pub tracked: [bool; 6],
    /// Per axis: cut by a saturated thruster or the law's limits.
    pub saturated: [bool; 6],
    /// Per axis: the tracking error (m, rad).
    pub error: [f64; 6],
    /// The thrust commanded, N, per thruster.
    pub thrust_n: &'a [f64],
    /// The pose η measured (roll and pitch for g(η)).
    pub pose: Option<Vector6<f64>>,
    /// The body velocity ν measured (DVL and gyros), if the vehicle has it.
    pub velocity_body: Option<Vector6<f64>>,
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    t_s: f64,
    saturated: [bool; 6],
    abs_error: [f64; 6],
}

#[derive(Debug, Clone)]
struct ModelSample {
    t_s: f64,
    nu: Vector6<f64>,
    /// B u − C(ν)ν − D(ν)ν − g(η) at this step.
    expected: Vector6<f64>,
    thrust_n: Vec<f64>,
    /// The thrust the motors give at this step by their lag model, N.
    lagged_n: Vec<f64>,
}

/// The model rule's result over one whole window.
#[derive(Debug, Clone, PartialEq)]
pub struct Residual {
    /// The mean wrench the model does not explain, body frame, N and N·m.
    pub wrench_body: Vector6<f64>,
    /// Each thruster's mean command over the window, N.
    pub mean_thrust_n: Vec<f64>,
    /// The mean |B u| per component: how hard the thrusters pushed on each axis, N and N·m.
    pub mean_abs_wrench_body: Vector6<f64>,
}

/// See the module docs.
#[derive(Debug, Clone, Default)]
pub struct ActuatorMonitor {
    model: Option<VehicleModel>,
    window: VecDeque<Sample>,
    model_window: VecDeque<ModelSample>,
    /// The last command and when, and the motors' lagged thrust then (kept across gaps in
    /// the measurements: the motors do not stop for them).
    motors: Option<(f64, Vec<f64>, Vec<f64>)>,
    fault: Option<ActuatorFault>,
}

/// Drops what is older than `start`, keeping one sample at or before it (where the window
/// begins); whether the window is whole.
fn prune<T>(w: &mut VecDeque<T>, start: f64, t_of: impl Fn(&T) -> f64) -> bool {
    while w.len() > 1 && t_of(&w[1]) <= start {
        w.pop_front();
    }
    w.front().is_some_and(|f| t_of(f) <= start)
}

impl ActuatorMonitor {
    /// A monitor with the model rule (`None`: the saturation rule alone).
    pub fn new(model: Option<VehicleModel>) -> Self {
        Self {
            model,
            ..Self::default()
        }
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<&ActuatorFault> {
        self.fault.as_ref()
    }

    /// Forgets the windows and the fault (the operator's `resume`).
    pub fn clear(&mut self) {
        self.window.clear();
        self.model_window.clear();
        self.motors = None;
        self.fault = None;
    }

    /// The model rule's unexplained wrench over the samples it holds (at most a window and
    /// one; `None` without a model, a velocity measurement or two samples).
    pub fn residual(&self) -> Option<Residual> {
        let model = self.model.as_ref()?;
        let (first, last) = (self.model_window.front()?, self.model_window.back()?);
        let span_s = last.t_s - first.t_s;
        if span_s <= 0.0 {
            return None;
        }
        let n = first.thrust_n.len();
        let mut integral = Vector6::zeros();
        let mut abs_wrench = Vector6::zeros();
        let mut thrust = vec![0.0; n];
        for (a, b) in self
            .model_window
            .iter()
            .zip(self.model_window.iter().skip(1))
        {
            let dt = b.t_s - a.t_s;
            integral += a.expected * dt;
            let mut w = Vector6::zeros();
            for ((m, u), c) in thrust.iter_mut().zip(&a.thrust_n).zip(&model.columns) {
                *m += u * dt;
                w += c * *u;
            }
            abs_wrench += w.abs() * dt;
        }
        // A motor with lag τ gives y with τ ẏ = u − y, so ∫ y = ∫ u − τ (y(t₁) − y(t₀)): a GSTA
        // law chattering by tens of newtons leaves a lagged motor far from its mean at either
        // end of the window, newtons of error on the mean over 5 s without this.
        for (j, (c, tau)) in model
            .columns
            .iter()
            .zip(&model.time_constants_s)
            .enumerate()
        {
            let lag = tau * (last.lagged_n[j] - first.lagged_n[j]);
            thrust[j] -= lag;
            integral -= c * lag;
        }
        let momentum = model.vehicle.m * (last.nu - first.nu);
        Some(Residual {
            wrench_body: (momentum - integral) / span_s,
            mean_thrust_n: thrust.into_iter().map(|m| m / span_s).collect(),
            mean_abs_wrench_body: abs_wrench / span_s,
        })
    }

    /// One control step. Returns the fault when this step detects it (once; latched after).
    pub fn step(&mut self, input: &Input<'_>, config: &FailsafeConfig) -> Option<ActuatorFault> {
        let t_s = input.t_s;
        if self.fault.is_some() || !t_s.is_finite() {
            return None;
        }
        let start = t_s - config.actuator_window_s;
        self.observe_model(input, start);
        let whole = self.model_window.front().is_some_and(|f| f.t_s <= start);
        let residual = if whole { self.residual() } else { None };
        let fault = self
            .thruster_rule(residual.as_ref(), t_s, config)
            .or_else(|| self.saturation_rule(input, residual.as_ref(), start, config));
        self.fault.clone_from(&fault);
        fault
    }

    fn observe_model(&mut self, input: &Input<'_>, start: f64) {
        let Some(model) = &self.model else { return };
        let n = model.columns.len();
        let commanded = input.thrust_n.len() == n && input.thrust_n.iter().all(|u| u.is_finite());
        // The motors' lag model, advanced from the last command to now.
        let lagged_n = match self.motors.take() {
            Some((t0, u, mut y)) if input.t_s > t0 => {
                for ((y, u), tau) in y.iter_mut().zip(&u).zip(&model.time_constants_s) {
                    let k = if *tau > 0.0 {
                        1.0 - (-(input.t_s - t0) / tau).exp()
                    } else {
                        1.0
                    };
                    *y += (u - *y) * k;
                }
                y
            }
            Some(m) => {
                self.motors = Some(m);
                return; // time must advance
            }
            None => vec![0.0; n],
        };
        let u = if commanded {
            input.thrust_n.to_vec()
        } else {
            vec![0.0; n]
        };
        self.motors = Some((input.t_s, u, lagged_n.clone()));
        let sample = match (input.pose, input.velocity_body) {
            (Some(pose), Some(nu))
                if commanded && pose.iter().chain(nu.iter()).all(|x| x.is_finite()) =>
            {
                ModelSample {
                    t_s: input.t_s,
                    nu,
                    expected: model.expected(input.thrust_n, &pose, &nu),
                    thrust_n: input.thrust_n.to_vec(),
                    lagged_n,
                }
            }
            // No measurement to integrate over: the window starts again.
            _ => {
                self.model_window.clear();
                return;
            }
        };
        self.model_window.push_back(sample);
        prune(&mut self.model_window, start, |s| s.t_s);
    }

    fn thruster_rule(
        &self,
        residual: Option<&Residual>,
        t_s: f64,
        config: &FailsafeConfig,
    ) -> Option<ActuatorFault> {
        let model = self.model.as_ref()?;
        let r = residual?;
        let rr = model.dot(&r.wrench_body, &r.wrench_body);
        if rr <= 0.0 {
            return None;
        }
        let mut best: Option<(usize, f64, f64, f64)> = None; // (j, lost, loss, fit)
        for (j, (c, &mean)) in model.columns.iter().zip(&r.mean_thrust_n).enumerate() {
            let cc = model.dot(c, c);
            if cc <= 1e-12 || mean.abs() <= 1e-9 {
                continue;
            }
            let rc = model.dot(&r.wrench_body, c);
            let lost = -rc / cc;
            let loss = lost / mean;
            let fit = rc * rc / (cc * rr);
            if lost.abs() >= config.actuator_min_lost_thrust_n
                && (config.actuator_min_loss_fraction..=MAX_LOSS_FRACTION).contains(&loss)
                && fit >= config.actuator_min_fit
                && best.is_none_or(|b| fit > b.3)
            {
                best = Some((j, lost, loss, fit));
            }
        }
        let (j, lost, loss, fit) = best?;
        let c = &model.columns[j];
        let axis = Axis::ALL
            .into_iter()
            .max_by(|a, b| {
                let w = |x: &Axis| c[x.index()].abs() * model.weight(x.index()).sqrt();
                w(a).total_cmp(&w(b))
            })
            .unwrap_or(Axis::Z);
        let unexplained = rr.sqrt();
        Some(ActuatorFault {
            axis,
            thruster: Some(j),
            since_s: t_s,
            detail: format!(
                "thruster {j} ({}): over the last {} s it gave {lost:.2} N less than its mean command of {:.2} N ({:.0} % lost), which explains {:.0} % of the {unexplained:.2} N the model leaves unexplained",
                model.names[j],
                config.actuator_window_s,
                r.mean_thrust_n[j],
                100.0 * loss,
                100.0 * fit,
            ),
        })
    }

    fn saturation_rule(
        &mut self,
        input: &Input<'_>,
        residual: Option<&Residual>,
        start: f64,
        config: &FailsafeConfig,
    ) -> Option<ActuatorFault> {
        let t_s = input.t_s;
        let abs_error = std::array::from_fn(|i| {
            if input.tracked[i] && input.error[i].is_finite() {
                input.error[i].abs()
            } else {
                0.0
            }
        });
        self.window.push_back(Sample {
            t_s,
            saturated: input.saturated,
            abs_error,
        });
        if !prune(&mut self.window, start, |s| s.t_s) {
            return None; // not a whole window yet
        }
        // Where the model rule runs, the saturated axis must also be one the model cannot
        // explain; before its window is whole, nothing is judged.
        let model_running = self.model.is_some() && !self.model_window.is_empty();
        if model_running && residual.is_none() {
            return None;
        }
        let n = self.window.len() - 1; // the steps within (start, t_s]
        let quarter = config.actuator_window_s / 4.0;
        let mean = |i: usize, from: f64, to: f64| {
            let (sum, k) = (self.window.iter().skip(1))
                .filter(|s| s.t_s > from && s.t_s <= to)
                .fold((0.0, 0usize), |(sum, k), s| (sum + s.abs_error[i], k + 1));
            (k > 0).then(|| sum / k as f64)
        };
        for axis in Axis::ALL {
            let i = axis.index();
            if !input.tracked[i] {
                continue;
            }
            let sat = (self.window.iter().skip(1))
                .filter(|s| s.saturated[i])
                .count();
            let min_error = if axis.is_angle() {
                config.actuator_min_error_rad
            } else {
                config.actuator_min_error_m
            };
            let fraction = sat as f64 / n as f64;
            let (Some(early), Some(late)) =
                (mean(i, start, start + quarter), mean(i, t_s - quarter, t_s))
            else {
                continue;
            };
            if fraction < config.actuator_saturated_fraction || late - early < min_error {
                continue;
            }
            let mut unexplained = String::new();
            if let (Some(r), Some(model)) = (residual, &self.model) {
                let weighted = r.wrench_body[i].abs() * model.weight(i).sqrt();
                if weighted < config.actuator_min_lost_thrust_n
                    || r.wrench_body[i].abs() < 0.5 * r.mean_abs_wrench_body[i]
                {
                    continue; // the model explains it: the law's limit, not the actuators'
                }
                let unit = if i < 3 { "N" } else { "N·m" };
                unexplained = format!(
                    "; the model leaves {:.2} {unit} of it unexplained",
                    r.wrench_body[i]
                );
            }
            let unit = axis.unit();
            return Some(ActuatorFault {
                axis,
                thruster: None,
                since_s: t_s,
                detail: format!(
                    "{axis}: saturated in {:.0} % of the last {} s while its mean |e| grew from {early:.3} to {late:.3} {unit} (first and last quarter; by {min_error} {unit} or more){unexplained}",
                    100.0 * fraction,
                    config.actuator_window_s,
                ),
            });
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const Z: usize = 2;

    fn run(
        m: &mut ActuatorMonitor,
        from_s: f64,
        to_s: f64,
        sat: impl Fn(f64) -> bool,
        err: impl Fn(f64) -> f64,
    ) -> Option<ActuatorFault> {
        let c = FailsafeConfig::default();
        let mut tracked = [false; 6];
        tracked[Z] = true;
        let mut t = from_s;
        while t <= to_s {
            let mut s = [false; 6];
            s[Z] = sat(t);
            let mut e = [0.0; 6];
            e[Z] = err(t);
            let input = Input {
                t_s: t,
                tracked,
                saturated: s,
                error: e,
                thrust_n: &[],
                pose: None,
                velocity_body: None,
            };
            if let Some(f) = m.step(&input, &c) {
                return Some(f);
            }
            t += 0.18;
        }
        None
    }

    #[test]
    fn saturation_that_does_not_win_is_a_fault() {
        let mut m = ActuatorMonitor::default();
        let f = run(&mut m, 0.0, 20.0, |_| true, |t| 0.05 + 0.03 * t).expect("a fault");
        assert_eq!(f.axis, Axis::Z);
        // The first whole window ends at 5 s: the error grew by 0.15 m over it.
        assert!((5.0..5.5).contains(&f.since_s), "{}", f.since_s);
        assert!(f.detail.contains("saturated in 100 %"), "{}", f.detail);
        assert_eq!(m.fault(), Some(&f), "latched");
        assert!(
            run(&mut m, 20.0, 30.0, |_| true, |_| 1.0).is_none(),
            "reported once"
        );
        m.clear();
        assert!(m.fault().is_none());
    }

    #[test]
    fn saturation_that_wins_or_does_not_last_is_not() {
        // Saturated throughout but the error shrinks: a big step being closed.
        let mut m = ActuatorMonitor::default();
        assert!(run(&mut m, 0.0, 30.0, |_| true, |t| 1.0 / (1.0 + t)).is_none());
        // A large, growing error but saturated only at the crests of a 4 s sine (2 s of 4).
        let mut m = ActuatorMonitor::default();
        let crest = |t: f64| (t * std::f64::consts::PI / 2.0).sin() > 0.0;
        assert!(run(&mut m, 0.0, 30.0, crest, |t| 0.1 * t).is_none());
        // Saturated around a steady error (chatter at the limit), however large.
        let mut m = ActuatorMonitor::default();
        assert!(run(&mut m, 0.0, 30.0, |_| true, |_| 0.5).is_none());
        // Chatter at the limit from the exact start: |e| rises from 0 to a 0.12 rad limit cycle
        // in 1.5 s and oscillates there (the GSTA BlueROV2 in yaw at rest).
        let mut m = ActuatorMonitor::default();
        let cycle = |t: f64| (t / 1.5).min(1.0) * 0.06 * (1.0 + (7.0 * t).sin());
        assert!(run(&mut m, 0.0, 30.0, |_| true, cycle).is_none());
        // Saturated and growing, but by less than the minimum per window.
        let mut m = ActuatorMonitor::default();
        assert!(run(&mut m, 0.0, 30.0, |_| true, |t| 0.05 + 0.01 * t).is_none());
        // An untracked axis is never judged.
        let mut m = ActuatorMonitor::default();
        let c = FailsafeConfig::default();
        let mut t = 0.0;
        while t < 30.0 {
            let input = Input {
                t_s: t,
                tracked: [false; 6],
                saturated: [true; 6],
                error: [1.0; 6],
                thrust_n: &[],
                pose: None,
                velocity_body: None,
            };
            assert!(m.step(&input, &c).is_none());
            t += 0.18;
        }
    }

    // The model rule, on the BlueROV2 Heavy of the vehicle file integrated by the tank's own
    // RK4 (shoal-dynamics) at 20 Hz: a transit north at about 0.25 m/s, the thrust of a
    // surge wrench allocated to the eight thrusters, GSTA-like chatter on yaw (±1.5 N·m every
    // step), measurements with 5 mm/s of velocity noise.
    use shoal_dynamics::{Environment, State, rk4_step};

    struct Plant {
        vehicle: Vehicle,
        thrusters: ThrusterSet,
        state: State,
        env: Environment,
        /// Per thruster: the share of its command it gives.
        health: Vec<f64>,
        /// The surge speed held, m/s.
        speed_m_s: f64,
        t_s: f64,
        noise: u64,
    }

    impl Plant {
        fn bluerov2() -> Self {
            let vehicle = Vehicle::builtin("bluerov2-heavy").unwrap();
            let thrusters = ThrusterSet::from_params(&vehicle.params.thrusters);
            let n = thrusters.len();
            Self {
                vehicle,
                thrusters,
                state: State::at_rest(Vector6::new(0.0, 0.0, 1.5, 0.0, 0.0, 0.0)),
                env: Environment::default(),
                health: vec![1.0; n],
                speed_m_s: 0.25,
                t_s: 0.0,
                noise: 1,
            }
        }

        fn monitor(&self) -> ActuatorMonitor {
            ActuatorMonitor::new(VehicleModel::new(self.vehicle.clone(), &self.thrusters))
        }

        /// ±0.005 m/s, deterministic.
        fn noise(&mut self) -> f64 {
            self.noise = self.noise.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((self.noise >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.01
        }

        /// Runs for `duration_s`; the first fault the monitor finds.
        fn run(&mut self, m: &mut ActuatorMonitor, duration_s: f64) -> Option<ActuatorFault> {
            let c = FailsafeConfig::default();
            let dt = 0.05;
            let v = self.speed_m_s;
            for k in 0..(duration_s / dt) as usize {
                self.t_s += dt;
                let t = self.t_s;
                let s = self.state;
                // Surge drag at the speed held and a proportional hold of it, heave to carry
                // the net weight, yaw chatter, and a proportional hold of sway, roll, pitch
                // and yaw from the true state.
                let chatter = if k % 2 == 0 { 1.5 } else { -1.5 };
                let wanted = Vector6::new(
                    13.7 * v + 141.0 * v * v + 40.0 * (v - s.nu[0]),
                    -40.0 * s.nu[1],
                    -0.98 + 30.0 * (1.5 - s.eta[2]),
                    -5.0 * s.eta[3] - 1.0 * s.nu[3],
                    -5.0 * s.eta[4] - 1.0 * s.nu[4],
                    chatter - 5.0 * s.eta[5] - 2.0 * s.nu[5],
                );
                let u: Vec<f64> = self
                    .thrusters
                    .allocate(&wanted)
                    .thrust_n
                    .iter()
                    .copied()
                    .collect();
                let mut nu = s.nu;
                for i in 0..3 {
                    nu[i] += self.noise();
                }
                let input = Input {
                    t_s: t,
                    tracked: [false; 6],
                    saturated: [false; 6],
                    error: [0.0; 6],
                    thrust_n: &u,
                    pose: Some(s.eta),
                    velocity_body: Some(nu),
                };
                if let Some(f) = m.step(&input, &c) {
                    return Some(f);
                }
                let given: Vec<f64> = u.iter().zip(&self.health).map(|(u, h)| u * h).collect();
                let tau = self.thrusters.wrench(&nalgebra::DVector::from_vec(given));
                // Four RK4 substeps per control period, the input held (the tank's scheme).
                for _ in 0..4 {
                    self.state =
                        rk4_step(&self.vehicle, &self.state, &tau, &self.env, dt / 4.0).unwrap();
                }
            }
            None
        }
    }

    #[test]
    fn a_healthy_vehicle_chattering_in_yaw_is_explained_by_its_model() {
        let mut p = Plant::bluerov2();
        let mut m = p.monitor();
        assert_eq!(p.run(&mut m, 60.0), None);
        let r = m.residual().expect("a whole window");
        let force = r.wrench_body.fixed_rows::<3>(0).norm();
        assert!(force < 0.2, "unexplained {:?}", r.wrench_body);
    }

    #[test]
    fn a_dead_horizontal_thruster_is_found_by_name() {
        let mut p = Plant::bluerov2();
        let mut m = p.monitor();
        assert_eq!(p.run(&mut m, 20.0), None, "healthy first");
        p.health[0] = 0.0; // front-right
        let f = p.run(&mut m, 20.0).expect("a fault");
        assert_eq!(f.thruster, Some(0), "{}", f.detail);
        assert!(f.detail.contains("front-right"), "{}", f.detail);
        assert_eq!(m.fault(), Some(&f), "latched");
    }

    #[test]
    fn a_weak_thruster_is_found_and_a_current_or_a_vertical_one_carrying_little_is_not() {
        // Three quarters of its thrust gone: found.
        let mut p = Plant::bluerov2();
        p.health[2] = 0.25;
        let mut m = p.monitor();
        assert_eq!(p.run(&mut m, 30.0).and_then(|f| f.thruster), Some(2));
        // A quarter gone: less than the minimum share.
        let mut p = Plant::bluerov2();
        p.health[2] = 0.75;
        let mut m = p.monitor();
        assert_eq!(p.run(&mut m, 30.0), None);
        // A 0.2 m/s current across the track: unexplained, but no one thruster's loss.
        let mut p = Plant::bluerov2();
        p.env.current_ned_m_s = nalgebra::Vector3::new(0.0, 0.2, 0.0);
        let mut m = p.monitor();
        assert_eq!(p.run(&mut m, 30.0), None);
        let r = m.residual().unwrap();
        assert!(
            r.wrench_body[1].abs() > 1.0,
            "the current is seen: {:?}",
            r.wrench_body
        );
        // In the transit a vertical thruster trims the horizontal ones' pitch moment (about
        // 2 N each): found. Hovering it carries a quarter of the net weight, 0.25 N: below the
        // minimum (the module docs).
        let mut p = Plant::bluerov2();
        p.health[4] = 0.0;
        let mut m = p.monitor();
        assert_eq!(p.run(&mut m, 30.0).and_then(|f| f.thruster), Some(4));
        let mut p = Plant::bluerov2();
        p.speed_m_s = 0.0;
        p.health[4] = 0.0;
        let mut m = p.monitor();
        assert_eq!(p.run(&mut m, 30.0), None);
    }

    #[test]
    fn saturation_the_model_explains_is_not_a_fault_and_one_it_cannot_is() {
        // The saturation rule's growing yaw error on a vehicle whose model explains its motion.
        let c = FailsafeConfig::default();
        let p = Plant::bluerov2();
        let u = vec![0.0; p.thrusters.len()];
        let mut tracked = [false; 6];
        tracked[5] = true;
        let at_rest = |m: &mut ActuatorMonitor, nu: Vector6<f64>| {
            let mut t = 0.0;
            while t < 30.0 {
                let mut e = [0.0; 6];
                e[5] = 0.05 + 0.03 * t;
                let input = Input {
                    t_s: t,
                    tracked,
                    saturated: [true; 6],
                    error: e,
                    thrust_n: &u,
                    pose: Some(Vector6::new(0.0, 0.0, 1.5, 0.0, 0.0, 0.0)),
                    velocity_body: Some(nu),
                };
                if let Some(f) = m.step(&input, &c) {
                    return Some(f);
                }
                t += 0.05;
            }
            None
        };
        // At rest with no thrust: weight and buoyancy (g) are all the model expects, and only
        // the 0.98 N of heave is unexplained (not yaw).
        let mut m = p.monitor();
        assert_eq!(at_rest(&mut m, Vector6::zeros()), None);
        // Turning at a steady 1 rad/s with no thrust: the model expects 1.5 N·m of yaw drag to
        // slow it; it does not slow, so that much is unexplained — a fault on yaw.
        let mut m = p.monitor();
        let f = at_rest(&mut m, Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0)).expect("a fault");
        assert_eq!((f.axis, f.thruster), (Axis::Yaw, None), "{}", f.detail);
        assert!(f.detail.contains("unexplained"), "{}", f.detail);
    }
}

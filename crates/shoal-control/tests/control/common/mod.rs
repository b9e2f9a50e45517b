//! Closed-loop simulation harness for the integration tests: the autopilot against the pure RK4
//! Fossen model of `shoal_dynamics`.
#![allow(dead_code)]

use nalgebra::{DVector, Vector6};
use shoal_control::metrics::{AxisMetrics, AxisSummary};
use shoal_control::reference::{ReferenceSet, axis};
use shoal_control::{Autopilot, AutopilotConfig, Measurement};
use shoal_dynamics::{Environment, State, ThrusterSet, Vehicle, rk4_step};

/// Prints a result line (run with `--nocapture` to see the measured numbers).
pub fn report(name: &str, r: &RunResult, axes: &[usize]) {
    let mut line = format!("{name}: ");
    for &i in axes {
        let (a, b, w) = (
            r.axes[i].all.in_degrees(),
            r.axes[i].settled.in_degrees(),
            r.axes[i].window.in_degrees(),
        );
        line += &format!(
            "[{} rmse {:.4} settled {:.4} (max {:.4}) window max {:.4} {}; chat {:.1}, sat {:.1} s] ",
            axis::NAMES[i],
            a.rmse,
            b.rmse,
            b.max_abs_error,
            w.max_abs_error,
            a.unit,
            a.chattering,
            a.saturated_s
        );
    }
    println!("{line}");
}

/// Metrics over the whole run and over t ≥ `settle_s`.
#[derive(Debug, Clone, Copy)]
pub struct AxisResult {
    pub all: AxisSummary,
    pub settled: AxisSummary,
    /// Over `Sim::window_s`.
    pub window: AxisSummary,
}

#[derive(Debug, Clone)]
pub struct RunResult {
    pub axes: [AxisResult; 6],
    pub final_state: State,
    pub faults: usize,
    /// The run stopped at the Euler-angle singularity (θ → ±90°).
    pub diverged_at_s: Option<f64>,
}

pub enum Actuator {
    /// τ applied exactly (the paper's simulations).
    IdealWrench,
    /// Allocation over the vehicle's thrusters, saturation, first-order motor lag.
    Thrusters(ThrusterSet),
}

pub struct Sim {
    pub vehicle: Vehicle,
    pub config: AutopilotConfig,
    pub path: ReferenceSet,
    pub duration_s: f64,
    pub substeps: usize,
    pub initial: State,
    pub settle_s: f64,
    pub actuator: Actuator,
    /// Full state to the autopilot (6-DOF) or LIRMIA III's sensors (depth/yaw).
    pub full_state: bool,
    /// A body-frame disturbance pulse: (t_start, t_end, wrench), the paper's τ_pert.
    pub pulse: Option<(f64, f64, Vector6<f64>)>,
    /// A window for extra metrics (e.g. around the pulse).
    pub window_s: (f64, f64),
    pub env: Environment,
}

impl Sim {
    pub fn run(&self) -> RunResult {
        let mut ap = Autopilot::new(self.config.clone(), &self.vehicle).expect("valid config");
        let h = self.config.period_s;
        let steps = (self.duration_s / h).round() as usize;
        let mut s = self.initial;
        let mut all: [AxisMetrics; 6] =
            std::array::from_fn(|i| AxisMetrics::new(axis::is_angle(i)));
        let mut settled = all;
        let mut window = all;
        let mut faults = 0;
        let mut thrust = match &self.actuator {
            Actuator::IdealWrench => DVector::zeros(0),
            Actuator::Thrusters(set) => DVector::zeros(set.len()),
        };
        let mut diverged_at_s = None;
        'outer: for k in 0..steps {
            let t = k as f64 * h;
            let m = if self.full_state {
                Measurement::from_state(&s)
            } else {
                Measurement::lirmia_sensors(&s)
            };
            let targets = self.path.sample(t);
            let cmd = ap.step(t, &m, &targets);
            if cmd.fault.is_some() {
                faults += 1;
            }
            let (thrust_cmd, sat) = match &self.actuator {
                Actuator::IdealWrench => (DVector::zeros(0), cmd.saturated),
                Actuator::Thrusters(set) => {
                    let a = set.allocate(&cmd.wrench_body);
                    ap.report_applied(&a.achieved);
                    let mut sat = cmd.saturated;
                    // Any thruster at its limit counts as saturation on the axes it serves.
                    for (i, x) in sat.iter_mut().enumerate() {
                        *x |= (a.achieved[i] - cmd.wrench_body[i]).abs() > 1e-9;
                    }
                    (a.thrust_n, sat)
                }
            };
            // Errors are taken from the true state, not the controller's view.
            for i in 0..6 {
                let r = targets.axes[i].value;
                let e = if axis::is_angle(i) {
                    shoal_control::reference::angle_error(r, s.eta[i])
                } else {
                    r - s.eta[i]
                };
                all[i].record(h, e, cmd.wrench_body[i], sat[i]);
                if t >= self.settle_s {
                    settled[i].record(h, e, cmd.wrench_body[i], sat[i]);
                }
                if t >= self.window_s.0 && t < self.window_s.1 {
                    window[i].record(h, e, cmd.wrench_body[i], sat[i]);
                }
            }
            let dt = h / self.substeps as f64;
            for j in 0..self.substeps {
                let tj = t + j as f64 * dt;
                let mut env = self.env;
                if let Some((t0, t1, w)) = self.pulse
                    && tj >= t0
                    && tj < t1
                {
                    env.disturbance_body += w;
                }
                let tau = match &self.actuator {
                    Actuator::IdealWrench => cmd.wrench_body,
                    Actuator::Thrusters(set) => {
                        set.lag(&mut thrust, &thrust_cmd, dt);
                        set.wrench(&thrust)
                    }
                };
                match rk4_step(&self.vehicle, &s, &tau, &env, dt) {
                    Ok(next) => s = next,
                    Err(_) => {
                        diverged_at_s = Some(tj);
                        break 'outer;
                    }
                }
            }
        }
        RunResult {
            axes: std::array::from_fn(|i| AxisResult {
                all: all[i].summary(),
                settled: settled[i].summary(),
                window: window[i].summary(),
            }),
            final_state: s,
            faults,
            diverged_at_s,
        }
    }
}

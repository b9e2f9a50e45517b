//! Actuator faults, sans-I/O: an axis whose wrench stays cut by saturated thrusters while its
//! tracking error grows. A dead or weak thruster, a fouled propeller or a load the
//! vehicle cannot carry all look like this; what the vehicle does then is the failsafe's
//! `on_actuator_fault` (carry on degraded, hold, surface, stop).
//!
//! The rule, per tracked axis, over a sliding window of `actuator_window_s`: the axis was
//! saturated in at least `actuator_saturated_fraction` of the control steps, and its |e| grew
//! over the window by at least the axis's minimum (`actuator_min_error_m` / `_rad`): the mean
//! |e| of the window's last quarter exceeds that of its first quarter by that much. A vehicle
//! that chatters at saturation around a steady error is not losing; one whose thrusters cannot
//! hold it is. Means, not two samples: the BlueROV2 on the spiral scenario's GSTA gains chatters
//! in yaw at the limit from the exact start pose, its |e| going from 0 to 0.10–0.12 rad in its
//! first seconds and staying there (docs/missions.md, "Fleet scenarios"); compared sample to
//! sample that was a growth of 0.1 rad, and every such vehicle was flagged at its start. Saturation alone is normal (LIRMIA III saturates heave at the crests of the
//! paper's depth sine, up to a third of the run: `shoal run scenarios/paper/depth-sine.toml`,
//! column `sat (s)`); saturation that lasts and does not win is not. The defaults (5 s, 90 %,
//! 0.1 m, 0.1 rad) are ten times the paper's 0.5 s hand push, and a growth of twice the paper's
//! RMSE; none of the paper scenarios trips them, a vehicle that cannot follow its path does.
//!
//! The default response is `carry_on` (flagged in telemetry, raised by the shore): the same
//! rule also trips on a vehicle that cannot follow its path for reasons other than its
//! thrusters — `shoal sweep` found BBSC with one period of computation delay and a nominal
//! model erring towards less damping saturating without converging — so stopping a mission
//! on it is the operator's choice (`on_actuator_fault = "hold"`, `"surface"` or `"stop"`).
//!
//! What it cannot see: a failure the remaining thrusters make up for without saturating (LIRMIA
//! III on one heave thruster holds its depth sine under GSTA). That vehicle is degraded, not yet
//! failing, and is not flagged.
//!
//! The fault is latched until the operator's `resume`.

use std::collections::VecDeque;

use shoal_msgs::{ActuatorFault, Axis};

use crate::failsafe::FailsafeConfig;

#[derive(Debug, Clone, Copy)]
struct Sample {
    t_s: f64,
    saturated: [bool; 6],
    abs_error: [f64; 6],
}

/// See the module docs.
#[derive(Debug, Clone, Default)]
pub struct ActuatorMonitor {
    window: VecDeque<Sample>,
    fault: Option<ActuatorFault>,
}

impl ActuatorMonitor {
    /// The latched fault, if any.
    pub fn fault(&self) -> Option<&ActuatorFault> {
        self.fault.as_ref()
    }

    /// Forgets the window and the fault (the operator's `resume`).
    pub fn clear(&mut self) {
        self.window.clear();
        self.fault = None;
    }

    /// One control step at `t_s`: per axis (η order) whether it is tracked, saturated, and its
    /// tracking error. Returns the fault when this step detects it (once; latched after).
    pub fn step(
        &mut self,
        t_s: f64,
        tracked: [bool; 6],
        saturated: [bool; 6],
        error: [f64; 6],
        config: &FailsafeConfig,
    ) -> Option<ActuatorFault> {
        if self.fault.is_some() || !t_s.is_finite() {
            return None;
        }
        let abs_error = std::array::from_fn(|i| {
            if tracked[i] && error[i].is_finite() {
                error[i].abs()
            } else {
                0.0
            }
        });
        self.window.push_back(Sample {
            t_s,
            saturated,
            abs_error,
        });
        let start = t_s - config.actuator_window_s;
        // Keep one sample at or before the window's start: the error the window began with.
        while self.window.len() > 1 && self.window[1].t_s <= start {
            self.window.pop_front();
        }
        let first = self.window.front().copied()?;
        if first.t_s > start {
            return None; // not a whole window yet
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
            if !tracked[i] {
                continue;
            }
            let sat = self
                .window
                .iter()
                .skip(1)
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
            if fraction >= config.actuator_saturated_fraction && late - early >= min_error {
                let unit = axis.unit();
                let fault = ActuatorFault {
                    axis,
                    since_s: t_s,
                    detail: format!(
                        "{axis}: saturated in {:.0} % of the last {} s while its mean |e| grew from {early:.3} to {late:.3} {unit} (first and last quarter; by {min_error} {unit} or more)",
                        100.0 * fraction,
                        config.actuator_window_s,
                    ),
                };
                self.fault = Some(fault.clone());
                return Some(fault);
            }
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
            if let Some(f) = m.step(t, tracked, s, e, &c) {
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
            assert!(m.step(t, [false; 6], [true; 6], [1.0; 6], &c).is_none());
            t += 0.18;
        }
    }
}

//! ArduSub's side of MANUAL_CONTROL, as plain numbers: the joystick scaling (pilot gain), the
//! vectored-6DOF mixer of a BlueROV2 Heavy, and from both the per-axis wrench a full stick
//! gives. The agent's backend uses them to turn a body wrench into MANUAL_CONTROL; the tank's
//! MAVLink vehicle uses them to turn MANUAL_CONTROL into thrust, as ArduSub would.
//!
//! The pipeline (ArduSub 4.x, `ArduSub/joystick.cpp`, `mode_manual.cpp`,
//! `libraries/AP_Motors/AP_Motors6DOF.cpp`; `docs/hardware.md` walks through it):
//!
//! 1. MANUAL_CONTROL x (forward), y (lateral), r (yaw) in −1000…1000 and z (throttle) in
//!    0…1000, 500 neutral, become RC channel pulses around 1500 µs scaled by the pilot gain
//!    (`JS_GAIN_DEFAULT`, 0.5 at boot) and, for throttle, `JS_THR_GAIN`; then normalised
//!    inputs in −1…1 (throttle up = ascend).
//! 2. The mixer: each motor's output is its ±1 factors times the inputs, vertical motors
//!    (roll, pitch, throttle) and horizontal motors (yaw, forward, lateral) each normalised
//!    when one would pass ±1, clamped to ±1, then 1500 ± 400 µs.
//! 3. The pulse is thrust through the thruster's measured curve (T200: a deadband around
//!    1500 µs, more thrust forward than reverse).

use nalgebra::{DVector, Vector6};
use shoal_dynamics::ThrusterSet;

/// ArduSub's MANUAL flight mode (HEARTBEAT custom_mode).
pub const MODE_MANUAL: u32 = 19;
/// ArduSub's STABILIZE mode.
pub const MODE_STABILIZE: u32 = 0;
/// ArduSub's ALT_HOLD (depth hold) mode.
pub const MODE_ALT_HOLD: u32 = 2;

/// Centre of every RC and motor pulse, µs.
pub const PWM_CENTRE_US: f64 = 1500.0;
/// Half the pulse range (1100…1900 µs), µs.
pub const PWM_HALF_RANGE_US: f64 = 400.0;

/// MANUAL_CONTROL's four axes, in its units.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ManualControl {
    /// Forward, −1000…1000.
    pub x: i16,
    /// Lateral (starboard), −1000…1000.
    pub y: i16,
    /// Throttle, 0…1000, 500 neutral, above 500 ascends.
    pub z: i16,
    /// Yaw (clockwise from above), −1000…1000.
    pub r: i16,
}

impl ManualControl {
    /// Sticks centred: no thrust.
    pub const NEUTRAL: Self = Self {
        x: 0,
        y: 0,
        z: 500,
        r: 0,
    };

    /// Whether every axis is in its range.
    pub fn in_range(&self) -> bool {
        let rpy = -1000..=1000;
        rpy.contains(&self.x)
            && rpy.contains(&self.y)
            && rpy.contains(&self.r)
            && (0..=1000).contains(&self.z)
    }
}

/// The pilot inputs ArduSub's motors see, each −1…1 (throttle > 0 ascends).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inputs {
    pub forward: f64,
    pub lateral: f64,
    pub throttle: f64,
    pub yaw: f64,
    pub roll: f64,
    pub pitch: f64,
}

/// The joystick gains: `JS_GAIN_DEFAULT` (the gain at boot; buttons change it) and
/// `JS_THR_GAIN`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PilotGain {
    pub gain: f64,
    pub throttle_gain: f64,
}

impl Default for PilotGain {
    /// ArduSub's defaults: 0.5 and 1.0.
    fn default() -> Self {
        Self {
            gain: 0.5,
            throttle_gain: 1.0,
        }
    }
}

fn norm_input(pwm_us: f64) -> f64 {
    ((pwm_us.clamp(1100.0, 1900.0) - PWM_CENTRE_US) / PWM_HALF_RANGE_US).clamp(-1.0, 1.0)
}

impl PilotGain {
    /// RPY channels: µs of pulse per MANUAL_CONTROL unit at gain 1 (±1000 → ±400 µs).
    const RPY_US_PER_UNIT: f64 = 0.4;
    /// Throttle channel: µs per unit of z at gain 1 (0…1000 → 1100…1900 µs).
    const THROTTLE_US_PER_UNIT: f64 = 0.8;

    /// What ArduSub makes of a MANUAL_CONTROL in MANUAL mode (`transform_manual_control_to_rc_override`,
    /// then each channel's normalised input). Roll and pitch stay neutral.
    pub fn inputs(&self, mc: &ManualControl) -> Inputs {
        let rpy = Self::RPY_US_PER_UNIT * self.gain;
        let thr = Self::THROTTLE_US_PER_UNIT * self.gain * self.throttle_gain;
        let throttle_base = PWM_CENTRE_US - 500.0 * thr;
        Inputs {
            forward: norm_input(f64::from(mc.x) * rpy + PWM_CENTRE_US),
            lateral: norm_input(f64::from(mc.y) * rpy + PWM_CENTRE_US),
            throttle: norm_input(f64::from(mc.z) * thr + throttle_base),
            yaw: norm_input(f64::from(mc.r) * rpy + PWM_CENTRE_US),
            roll: 0.0,
            pitch: 0.0,
        }
    }

    /// The MANUAL_CONTROL that gives `inputs` (forward, lateral, throttle, yaw; each −1…1),
    /// rounded to the nearest unit and clamped to the ranges: the inverse of
    /// [`PilotGain::inputs`] where it is not saturated.
    pub fn manual_control(&self, inputs: &Inputs) -> ManualControl {
        let units = |v: f64, per_unit: f64| -> f64 {
            let v = if v.is_finite() { v } else { 0.0 };
            v * PWM_HALF_RANGE_US / per_unit
        };
        let rpy = Self::RPY_US_PER_UNIT * self.gain;
        let thr = Self::THROTTLE_US_PER_UNIT * self.gain * self.throttle_gain;
        let axis = |v: f64| units(v, rpy).round().clamp(-1000.0, 1000.0) as i16;
        ManualControl {
            x: axis(inputs.forward),
            y: axis(inputs.lateral),
            z: (500.0 + units(inputs.throttle, thr))
                .round()
                .clamp(0.0, 1000.0) as i16,
            r: axis(inputs.yaw),
        }
    }
}

/// One motor's ±1 factors, in ArduSub's order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorFactors {
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
    pub throttle: f64,
    pub forward: f64,
    pub lateral: f64,
}

/// ArduSub's vectored-6DOF mixer (frame 2, the BlueROV2 Heavy).
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    pub motors: Vec<MotorFactors>,
}

fn sign(v: f64) -> f64 {
    if v.abs() < 1e-9 { 0.0 } else { v.signum() }
}

impl Mixer {
    /// The factors of ArduSub's `SUB_FRAME_VECTORED_6DOF` table, each sign read from our
    /// thruster geometry (so it is the table a correctly set up `MOT_n_DIRECTION` gives):
    /// vertical thrusters carry roll, pitch and throttle, horizontal ones yaw, forward and
    /// lateral, each ±1 or 0. Throttle up is −z in the body frame.
    pub fn vectored_6dof(thrusters: &ThrusterSet) -> Self {
        let motors = thrusters
            .thrusters
            .iter()
            .map(|t| {
                let b = t.wrench_column();
                let vertical = b[2].abs() > (b[0].powi(2) + b[1].powi(2)).sqrt();
                if vertical {
                    MotorFactors {
                        roll: sign(b[3]),
                        pitch: sign(b[4]),
                        throttle: sign(-b[2]),
                        ..MotorFactors::default()
                    }
                } else {
                    MotorFactors {
                        yaw: sign(b[5]),
                        forward: sign(b[0]),
                        lateral: sign(b[1]),
                        ..MotorFactors::default()
                    }
                }
            })
            .collect();
        Self { motors }
    }

    /// Each motor's output in −1…1 (`output_armed_stabilizing_vectored_6dof`): roll, pitch
    /// and throttle mixed and normalised together, yaw, forward and lateral likewise, summed
    /// and clamped.
    pub fn outputs(&self, i: &Inputs) -> Vec<f64> {
        let rpt: Vec<f64> = self
            .motors
            .iter()
            .map(|m| i.roll * m.roll + i.pitch * m.pitch + i.throttle * m.throttle)
            .collect();
        let yfl: Vec<f64> = self
            .motors
            .iter()
            .map(|m| i.yaw * m.yaw + i.forward * m.forward + i.lateral * m.lateral)
            .collect();
        let max = |v: &[f64]| v.iter().fold(1.0_f64, |a, x| a.max(x.abs()));
        let (rpt_max, yfl_max) = (max(&rpt), max(&yfl));
        rpt.iter()
            .zip(&yfl)
            .map(|(a, b)| (a / rpt_max + b / yfl_max).clamp(-1.0, 1.0))
            .collect()
    }

    /// The thrust of each motor for `inputs`, N: 1500 ± 400 µs through the thruster's curve
    /// (linear to its limits without one).
    pub fn thrust_n(&self, thrusters: &ThrusterSet, inputs: &Inputs) -> Vec<f64> {
        self.outputs(inputs)
            .iter()
            .zip(&thrusters.thrusters)
            .map(|(&out, t)| match &t.curve {
                Some(c) => c.thrust_n(PWM_CENTRE_US + PWM_HALF_RANGE_US * out),
                None if out >= 0.0 => out * t.max_forward_n,
                None => out * t.max_reverse_n,
            })
            .collect()
    }
}

/// One axis's wrench as a function of its input alone (the others neutral), sampled: what
/// ArduSub's mixer and the thrusters' curves give, deadband and asymmetry included.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisMap {
    /// Inputs from −1 to 1.
    pub input: Vec<f64>,
    /// The wrench component each gives (N or N·m), non-decreasing.
    pub wrench: Vec<f64>,
}

impl AxisMap {
    const SAMPLES: usize = 801;

    fn of(f: impl Fn(f64) -> f64) -> Self {
        let input: Vec<f64> = (0..Self::SAMPLES)
            .map(|k| -1.0 + 2.0 * k as f64 / (Self::SAMPLES - 1) as f64)
            .collect();
        let mut wrench: Vec<f64> = input.iter().map(|&n| f(n)).collect();
        // Monotone by construction; keep it so against rounding.
        for k in 1..wrench.len() {
            wrench[k] = wrench[k].max(wrench[k - 1]);
        }
        Self { input, wrench }
    }

    /// The wrench of a full positive input.
    pub fn max(&self) -> f64 {
        self.wrench.last().copied().unwrap_or(0.0)
    }

    /// The wrench of a full negative input (≤ 0).
    pub fn min(&self) -> f64 {
        self.wrench.first().copied().unwrap_or(0.0)
    }

    /// The input that gives wrench `w`: inverse interpolation, past the thrusters' deadband
    /// (any `w` ≠ 0 starts where thrust starts), clamped to ±1.
    pub fn input_for(&self, w: f64) -> f64 {
        if !w.is_finite() || w == 0.0 {
            return 0.0;
        }
        if w >= self.max() {
            return 1.0;
        }
        if w <= self.min() {
            return -1.0;
        }
        let (xs, ys) = (&self.input, &self.wrench);
        let interp = |a: usize, b: usize| {
            let (ya, yb) = (ys[a], ys[b]);
            if yb == ya {
                xs[b]
            } else {
                xs[a] + (w - ya) / (yb - ya) * (xs[b] - xs[a])
            }
        };
        if w > 0.0 {
            // The first sample at or past w, and the one before it.
            let k = ys.partition_point(|&y| y < w).max(1);
            interp(k - 1, k)
        } else {
            // The last sample at or below w, and the one after it.
            let k = ys.partition_point(|&y| y <= w).min(ys.len() - 1).max(1);
            interp(k - 1, k)
        }
    }
}

/// Per axis (forward X, lateral Y, throttle, yaw N), the wrench its input gives at gain 1:
/// what the agent inverts to turn a body wrench into inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct WrenchLimits {
    pub forward: AxisMap,
    pub lateral: AxisMap,
    /// Throttle up is −Z: this map gives −Z (N, up positive).
    pub throttle: AxisMap,
    pub yaw: AxisMap,
}

impl WrenchLimits {
    /// From the mixer and the thrusters' curves.
    pub fn of(mixer: &Mixer, thrusters: &ThrusterSet) -> Self {
        let wrench = |i: Inputs| -> Vector6<f64> {
            thrusters.wrench(&DVector::from_vec(mixer.thrust_n(thrusters, &i)))
        };
        Self {
            forward: AxisMap::of(|v| {
                wrench(Inputs {
                    forward: v,
                    ..Inputs::default()
                })[0]
            }),
            lateral: AxisMap::of(|v| {
                wrench(Inputs {
                    lateral: v,
                    ..Inputs::default()
                })[1]
            }),
            throttle: AxisMap::of(|v| {
                -wrench(Inputs {
                    throttle: v,
                    ..Inputs::default()
                })[2]
            }),
            yaw: AxisMap::of(|v| {
                wrench(Inputs {
                    yaw: v,
                    ..Inputs::default()
                })[5]
            }),
        }
    }

    /// The inputs (−1…1) that ask for the body wrench `w`, axis by axis (X, Y, Z, N; roll and
    /// pitch moments are not MANUAL_CONTROL's to give and are dropped). Exact for one axis at
    /// a time and for heave with yaw (different thrusters); a combination of surge, sway and
    /// yaw shares the horizontal thrusters and is only approximately linear in them.
    pub fn inputs(&self, w: &Vector6<f64>) -> Inputs {
        Inputs {
            forward: self.forward.input_for(w[0]),
            lateral: self.lateral.input_for(w[1]),
            throttle: self.throttle.input_for(-w[2]),
            yaw: self.yaw.input_for(w[5]),
            roll: 0.0,
            pitch: 0.0,
        }
    }
}

/// Body wrench → MANUAL_CONTROL: the inputs that give it ([`WrenchLimits::inputs`]), through
/// the inverse of ArduSub's scaling (a stick of input ÷ pilot gain; past the gain it
/// saturates), as integers in range.
pub fn manual_control_for(
    w: &Vector6<f64>,
    limits: &WrenchLimits,
    gain: &PilotGain,
) -> ManualControl {
    gain.manual_control(&limits.inputs(w))
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_dynamics::VehicleParams;

    fn heavy() -> ThrusterSet {
        ThrusterSet::from_params(&VehicleParams::builtin("bluerov2-heavy").unwrap().thrusters)
    }

    #[test]
    fn the_heavy_mixer_has_arudsubs_pattern() {
        let m = Mixer::vectored_6dof(&heavy());
        assert_eq!(m.motors.len(), 8);
        for (j, f) in m.motors.iter().enumerate() {
            let horizontal = j < 4;
            let h = [f.yaw, f.forward, f.lateral];
            let v = [f.roll, f.pitch, f.throttle];
            let (on, off) = if horizontal { (h, v) } else { (v, h) };
            assert!(on.iter().all(|x| x.abs() == 1.0), "motor {j}: {f:?}");
            assert!(off.iter().all(|&x| x == 0.0), "motor {j}: {f:?}");
            if !horizontal {
                assert_eq!(f.throttle, -1.0, "vertical thrusters push down (+z)");
            }
        }
    }

    #[test]
    fn neutral_is_no_thrust_and_full_sticks_push_the_right_way() {
        let set = heavy();
        let m = Mixer::vectored_6dof(&set);
        let g = PilotGain {
            gain: 1.0,
            throttle_gain: 1.0,
        };
        let wrench =
            |mc: ManualControl| set.wrench(&DVector::from_vec(m.thrust_n(&set, &g.inputs(&mc))));
        assert_eq!(wrench(ManualControl::NEUTRAL), Vector6::zeros());
        let n = ManualControl::NEUTRAL;
        let fwd = wrench(ManualControl { x: 1000, ..n });
        assert!(
            fwd[0] > 100.0 && fwd[1].abs() < 1e-9 && fwd[5].abs() < 1e-9,
            "{fwd}"
        );
        let up = wrench(ManualControl { z: 1000, ..n });
        assert!(up[2] < -100.0 && up[0].abs() < 1e-9, "{up}");
        let right = wrench(ManualControl { r: 1000, ..n });
        // Half the horizontal thrusters run in reverse, weaker than forward on a T200: ArduSub's
        // ±1 factors leave a surge force beside the yaw moment.
        assert!(right[5] > 5.0 && right[1].abs() < 1e-9, "{right}");
        assert!(right[0] > 0.0 && right[0] < 0.5 * fwd[0], "{right}");
        let stbd = wrench(ManualControl { y: 1000, ..n });
        assert!(stbd[1] > 100.0, "{stbd}");
    }

    #[test]
    fn the_pilot_gain_halves_full_stick_at_its_default() {
        let half = PilotGain::default();
        let i = half.inputs(&ManualControl {
            x: 1000,
            z: 1000,
            ..ManualControl::NEUTRAL
        });
        assert!(
            (i.forward - 0.5).abs() < 1e-12 && (i.throttle - 0.5).abs() < 1e-12,
            "{i:?}"
        );
        let back = half.manual_control(&Inputs {
            forward: 0.25,
            throttle: -0.5,
            ..Inputs::default()
        });
        assert_eq!(
            back,
            ManualControl {
                x: 500,
                y: 0,
                z: 0,
                r: 0
            }
        );
    }

    #[test]
    fn heave_and_yaw_come_out_as_asked_deadband_included() {
        let set = heavy();
        let m = Mixer::vectored_6dof(&set);
        let limits = WrenchLimits::of(&m, &set);
        let g = PilotGain::default();
        // From a fraction of a newton (inside the T200 deadband if scaled linearly) to
        // what half gain allows, both signs.
        for (z, n) in [(0.3, -0.05), (-2.0, 0.4), (15.0, -3.0), (-40.0, 6.0)] {
            let w = Vector6::new(0.0, 0.0, z, 0.0, 0.0, n);
            let mc = manual_control_for(&w, &limits, &g);
            assert!(mc.in_range(), "{mc:?}");
            let got = set.wrench(&DVector::from_vec(m.thrust_n(&set, &g.inputs(&mc))));
            // One MANUAL_CONTROL unit is the resolution.
            let unit_z = limits.throttle.max() / 500.0 / g.gain;
            let unit_n = limits.yaw.max() / 1000.0 / g.gain;
            assert!((got[2] - z).abs() <= 2.0 * unit_z, "{w} -> {mc:?} -> {got}");
            assert!((got[5] - n).abs() <= 2.0 * unit_n, "{w} -> {mc:?} -> {got}");
        }
    }

    #[test]
    fn past_half_gain_the_sticks_saturate_in_range() {
        let set = heavy();
        let m = Mixer::vectored_6dof(&set);
        let limits = WrenchLimits::of(&m, &set);
        let w = Vector6::new(1e4, -1e4, 1e4, 0.0, 0.0, f64::NAN);
        let mc = manual_control_for(&w, &limits, &PilotGain::default());
        assert_eq!(
            mc,
            ManualControl {
                x: 1000,
                y: -1000,
                z: 0,
                r: 0
            }
        );
    }
}

//! Gains of a vehicle: a preset of `shoal_control::Gains` (the paper's Tables 1 and 2) with the
//! scenario's per-axis overrides.

use shoal_control::Gains;
use shoal_control::{BbscGains, GstaGains, PidGains};

use crate::load::Problem;
use crate::spec::{Axis, ControllerKind, GainPreset, GainsSpec};

/// All-zero gains: every tracked axis must then be given explicitly.
fn zero() -> Gains {
    Gains {
        gsta: GstaGains {
            lambda: [0.0; 6],
            k1: [0.0; 6],
            k2: [0.0; 6],
        },
        bbsc: BbscGains {
            gamma: [0.0; 6],
            upsilon: [0.0; 6],
        },
        pid: PidGains {
            kp: [0.0; 6],
            ki: [0.0; 6],
            kd: [0.0; 6],
        },
    }
}

pub fn preset(p: Option<GainPreset>) -> Gains {
    match p {
        None => zero(),
        Some(GainPreset::PaperTable1) => Gains::paper_table1(),
        Some(GainPreset::PaperTable1Spiral) => Gains::paper_table1_spiral(),
        Some(GainPreset::PaperTable2) => Gains::paper_table2(),
    }
}

/// The preset with every override applied.
pub fn resolve(spec: &GainsSpec) -> Gains {
    let mut g = preset(spec.preset);
    for axis in Axis::ALL {
        let i = axis.index();
        if let Some(a) = spec.gsta.axis(axis) {
            g.gsta.lambda[i] = a.lambda;
            g.gsta.k1[i] = a.k1;
            g.gsta.k2[i] = a.k2;
        }
        if let Some(a) = spec.bbsc.axis(axis) {
            g.bbsc.gamma[i] = a.gamma;
            g.bbsc.upsilon[i] = a.upsilon;
        }
        if let Some(a) = spec.pid.axis(axis) {
            g.pid.kp[i] = a.kp;
            g.pid.ki[i] = a.ki;
            g.pid.kd[i] = a.kd;
        }
    }
    g
}

/// Checks the gains `controller` uses on the tracked `axes`: GSTA and BBSC gains > 0, PID gains
/// ≥ 0 and not all zero. Fields are relative to the vehicle (`gains.gsta.yaw.k1`).
pub fn check(spec: &GainsSpec, controller: ControllerKind, axes: &[Axis]) -> Result<(), Problem> {
    let g = resolve(spec);
    let origin = |given: bool| {
        if given {
            String::new()
        } else {
            match spec.preset {
                Some(p) => format!(" (from preset `{}`)", p.as_str()),
                None => " (not given, and no gains.preset)".to_string(),
            }
        }
    };
    for &axis in axes {
        let i = axis.index();
        let (name, values, given): (&str, Vec<(&str, f64)>, bool) = match controller {
            ControllerKind::Gsta => (
                "gsta",
                vec![
                    ("lambda", g.gsta.lambda[i]),
                    ("k1", g.gsta.k1[i]),
                    ("k2", g.gsta.k2[i]),
                ],
                spec.gsta.axis(axis).is_some(),
            ),
            ControllerKind::Bbsc => (
                "bbsc",
                vec![("gamma", g.bbsc.gamma[i]), ("upsilon", g.bbsc.upsilon[i])],
                spec.bbsc.axis(axis).is_some(),
            ),
            ControllerKind::Pid => (
                "pid",
                vec![
                    ("kp", g.pid.kp[i]),
                    ("ki", g.pid.ki[i]),
                    ("kd", g.pid.kd[i]),
                ],
                spec.pid.axis(axis).is_some(),
            ),
            ControllerKind::OpenLoop => return Ok(()),
        };
        let strict = controller != ControllerKind::Pid;
        for (k, v) in &values {
            let ok = v.is_finite() && if strict { *v > 0.0 } else { *v >= 0.0 };
            if !ok {
                return Err(Problem::new(
                    format!("gains.{name}.{axis}.{k}"),
                    format!(
                        "must be {} 0 for a tracked axis, got {v}{}",
                        if strict { ">" } else { "≥" },
                        origin(given)
                    ),
                ));
            }
        }
        if !strict && values.iter().all(|(_, v)| *v == 0.0) {
            return Err(Problem::new(
                format!("gains.{name}.{axis}"),
                format!(
                    "kp, ki and kd are all zero: {axis} would not be controlled{}",
                    origin(given)
                ),
            ));
        }
    }
    Ok(())
}

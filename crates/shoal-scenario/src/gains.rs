//! The check of a vehicle's gains (a preset of `shoal_control::Gains` with per-axis overrides,
//! [`shoal_agent::setup::GainsSpec`]), with errors that name the field.

use crate::load::Problem;
use crate::spec::{Axis, Controller, GainsSpec};

/// Checks the gains `controller` uses on the tracked `axes`: GSTA and BBSC gains > 0, PID gains
/// ≥ 0 and not all zero. Fields are relative to the vehicle (`gains.gsta.yaw.k1`).
pub fn check(spec: &GainsSpec, controller: Controller, axes: &[Axis]) -> Result<(), Problem> {
    let g = spec.resolve();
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
            Controller::Gsta => (
                "gsta",
                vec![
                    ("lambda", g.gsta.lambda[i]),
                    ("k1", g.gsta.k1[i]),
                    ("k2", g.gsta.k2[i]),
                ],
                spec.gsta.axis(axis).is_some(),
            ),
            Controller::Bbsc => (
                "bbsc",
                vec![("gamma", g.bbsc.gamma[i]), ("upsilon", g.bbsc.upsilon[i])],
                spec.bbsc.axis(axis).is_some(),
            ),
            Controller::Pid => (
                "pid",
                vec![
                    ("kp", g.pid.kp[i]),
                    ("ki", g.pid.ki[i]),
                    ("kd", g.pid.kd[i]),
                ],
                spec.pid.axis(axis).is_some(),
            ),
            Controller::OpenLoop => return Ok(()),
        };
        let strict = controller != Controller::Pid;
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

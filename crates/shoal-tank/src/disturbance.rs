//! Time-windowed disturbances of one vehicle, as scenario files write them.
//!
//! Each disturbance acts over the half-open window `[start_s, end_s)` of simulated time
//! (`end_s` defaults to forever) and is evaluated at the start of every physics substep, held
//! over that substep. Several may overlap: wrenches, extra buoyancy and currents add up, damping
//! scales multiply.
//!
//! A sensor that goes silent for a while is not a disturbance of the water but of the sensor:
//! its channel's `outage` window ([`crate::sensors`]).
//!
//! ```toml
//! [[disturbances]]
//! kind = "wrench"            # the paper's τ_pert, or a push "by hand"
//! start_s = 1.0
//! end_s = 2.0
//! wrench_body = [0.0, 0.0, 0.0, 20.0, 20.0, 20.0]
//!
//! [[disturbances]]
//! kind = "damping_scale"     # the +125 % yaw-damping plate
//! start_s = 0.0
//! dof = "yaw"
//! scale = 2.25
//! ```

use nalgebra::{Vector3, Vector6};
use serde::{Deserialize, Serialize};
use shoal_dynamics::Environment;

/// A degree of freedom, in Fossen's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dof {
    Surge,
    Sway,
    Heave,
    Roll,
    Pitch,
    Yaw,
}

impl Dof {
    /// Index into a 6-vector (surge 0 … yaw 5).
    pub fn index(self) -> usize {
        match self {
            Dof::Surge => 0,
            Dof::Sway => 1,
            Dof::Heave => 2,
            Dof::Roll => 3,
            Dof::Pitch => 4,
            Dof::Yaw => 5,
        }
    }
}

/// What a disturbance does while it is active.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Effect {
    /// External force/torque in the body frame, (X, Y, Z, K, M, N) in N and N·m: a push by hand
    /// or the paper's τ_pert = (0, 0, 0, 20, 20, 20) over t ∈ [1, 2) s.
    Wrench { wrench_body: [f64; 6] },
    /// Multiplies one DOF's linear and quadratic damping: a plate adding 125 % yaw damping is
    /// `dof = "yaw"`, `scale = 2.25`.
    DampingScale { dof: Dof, scale: f64 },
    /// Extra buoyancy at the centre of buoyancy, N (> 0 lifts): the paper's three 8 cm floats
    /// are ≈ 7.9 N.
    ExtraBuoyancy { buoyancy_n: f64 },
    /// A constant water current in NED, m/s.
    Current { velocity_ned_m_s: [f64; 3] },
    /// A slowly varying current, v_c(t) = mean + amplitude · sin(2π t / period + phase), with t
    /// the tank's time.
    SinusoidalCurrent {
        mean_ned_m_s: [f64; 3],
        amplitude_ned_m_s: [f64; 3],
        period_s: f64,
        #[serde(default)]
        phase_rad: f64,
    },
    /// A failed thruster (index into the vehicle's thruster list): its thrust is 0.
    DeadThruster { index: usize },
}

fn forever() -> f64 {
    f64::INFINITY
}

/// One disturbance: an [`Effect`] over `[start_s, end_s)`.
///
/// (`deny_unknown_fields` is on [`Effect`]: serde cannot combine it with `flatten` on this
/// struct, but every key this struct does not know is handed to `Effect`, which rejects it.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Disturbance {
    pub start_s: f64,
    #[serde(default = "forever")]
    pub end_s: f64,
    #[serde(flatten)]
    pub effect: Effect,
}

/// Tolerance on window edges, s: the substep start times k·h carry rounding error.
const EDGE_EPS_S: f64 = 1e-9;

impl Disturbance {
    pub fn new(start_s: f64, end_s: f64, effect: Effect) -> Self {
        Self {
            start_s,
            end_s,
            effect,
        }
    }

    /// Active at time `t_s` (window `[start_s, end_s)`).
    pub fn is_active(&self, t_s: f64) -> bool {
        t_s >= self.start_s - EDGE_EPS_S && t_s < self.end_s - EDGE_EPS_S
    }

    /// Checks the numbers; `thrusters` is the vehicle's thruster count.
    pub fn validate(&self, thrusters: usize) -> Result<(), String> {
        let finite = |name: &str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(format!("`{name}` must be finite, got {v:?}"))
            }
        };
        finite("start_s", &[self.start_s])?;
        if self.end_s.is_nan() || self.end_s <= self.start_s {
            return Err(format!(
                "`end_s` ({}) must be after `start_s` ({})",
                self.end_s, self.start_s
            ));
        }
        match &self.effect {
            Effect::Wrench { wrench_body } => finite("wrench_body", wrench_body),
            Effect::DampingScale { scale, .. } => {
                if scale.is_finite() && *scale >= 0.0 {
                    Ok(())
                } else {
                    Err(format!("`scale` must be finite and ≥ 0, got {scale}"))
                }
            }
            Effect::ExtraBuoyancy { buoyancy_n } => finite("buoyancy_n", &[*buoyancy_n]),
            Effect::Current { velocity_ned_m_s } => finite("velocity_ned_m_s", velocity_ned_m_s),
            Effect::SinusoidalCurrent {
                mean_ned_m_s,
                amplitude_ned_m_s,
                period_s,
                phase_rad,
            } => {
                finite("mean_ned_m_s", mean_ned_m_s)?;
                finite("amplitude_ned_m_s", amplitude_ned_m_s)?;
                finite("phase_rad", &[*phase_rad])?;
                if period_s.is_finite() && *period_s > 0.0 {
                    Ok(())
                } else {
                    Err(format!("`period_s` must be finite and > 0, got {period_s}"))
                }
            }
            Effect::DeadThruster { index } => {
                if *index < thrusters {
                    Ok(())
                } else {
                    Err(format!(
                        "`index` {index} is out of range: the vehicle has {thrusters} thruster(s)"
                    ))
                }
            }
        }
    }

    /// Adds this disturbance's effect at `t_s` (if active) to `env` and `dead`.
    pub fn apply(&self, t_s: f64, env: &mut Environment, dead: &mut [bool]) {
        if !self.is_active(t_s) {
            return;
        }
        match &self.effect {
            Effect::Wrench { wrench_body } => env.disturbance_body += Vector6::from(*wrench_body),
            Effect::DampingScale { dof, scale } => env.damping_scale[dof.index()] *= scale,
            Effect::ExtraBuoyancy { buoyancy_n } => env.extra_buoyancy_n += buoyancy_n,
            Effect::Current { velocity_ned_m_s } => {
                env.current_ned_m_s += Vector3::from(*velocity_ned_m_s)
            }
            Effect::SinusoidalCurrent {
                mean_ned_m_s,
                amplitude_ned_m_s,
                period_s,
                phase_rad,
            } => {
                let s = (std::f64::consts::TAU * t_s / period_s + phase_rad).sin();
                env.current_ned_m_s +=
                    Vector3::from(*mean_ned_m_s) + Vector3::from(*amplitude_ned_m_s) * s;
            }
            Effect::DeadThruster { index } => {
                if let Some(d) = dead.get_mut(*index) {
                    *d = true;
                }
            }
        }
    }
}

/// The environment at `t_s` from a list of disturbances (buoyancy fraction left at 1).
pub fn environment_at(disturbances: &[Disturbance], t_s: f64, dead: &mut [bool]) -> Environment {
    let mut env = Environment::default();
    // Clearing only what is set: a handful of flags, usually all clear (a `fill` is a
    // `memset` call every substep).
    if dead.contains(&true) {
        dead.fill(false);
    }
    for d in disturbances {
        d.apply(t_s, &mut env, dead);
    }
    env
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[derive(Deserialize)]
    struct File {
        disturbances: Vec<Disturbance>,
    }

    fn parse(text: &str) -> Result<Vec<Disturbance>, String> {
        toml::from_str::<File>(text)
            .map(|f| f.disturbances)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn every_kind_parses_from_toml() {
        let d = parse(
            r#"
            [[disturbances]]
            kind = "wrench"
            start_s = 1
            end_s = 2.0
            wrench_body = [0.0, 0.0, 0.0, 20.0, 20.0, 20.0]
            [[disturbances]]
            kind = "damping_scale"
            start_s = 0.0
            dof = "yaw"
            scale = 2.25
            [[disturbances]]
            kind = "extra_buoyancy"
            start_s = 0.0
            buoyancy_n = 7.9
            [[disturbances]]
            kind = "current"
            start_s = 0.0
            velocity_ned_m_s = [0.1, 0.0, 0.0]
            [[disturbances]]
            kind = "sinusoidal_current"
            start_s = 0.0
            mean_ned_m_s = [0.0, 0.0, 0.0]
            amplitude_ned_m_s = [0.0, 0.2, 0.0]
            period_s = 30.0
            [[disturbances]]
            kind = "dead_thruster"
            start_s = 5.0
            end_s = 10.0
            index = 2
            "#,
        )
        .unwrap();
        assert_eq!(d.len(), 6);
        assert_eq!(d[0].end_s, 2.0);
        assert_eq!(d[1].end_s, f64::INFINITY);
        assert_eq!(
            d[1].effect,
            Effect::DampingScale {
                dof: Dof::Yaw,
                scale: 2.25
            }
        );
        for x in &d {
            x.validate(4).unwrap();
        }
    }

    #[test]
    fn unknown_fields_and_kinds_are_rejected() {
        let e = parse(
            r#"
            [[disturbances]]
            kind = "wrench"
            start_s = 1.0
            wrench_body = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            torque = 3.0
            "#,
        )
        .unwrap_err();
        assert!(e.contains("torque"), "{e}");
        let e = parse(
            r#"
            [[disturbances]]
            kind = "earthquake"
            start_s = 1.0
            "#,
        )
        .unwrap_err();
        assert!(e.contains("earthquake"), "{e}");
        let e = parse(
            r#"
            [[disturbances]]
            kind = "extra_buoyancy"
            buoyancy_n = 1.0
            "#,
        )
        .unwrap_err();
        assert!(e.contains("start_s"), "{e}");
    }

    #[test]
    fn validation_names_the_field() {
        let bad = Disturbance::new(2.0, 1.0, Effect::ExtraBuoyancy { buoyancy_n: 1.0 });
        assert!(bad.validate(0).unwrap_err().contains("end_s"));
        let bad = Disturbance::new(0.0, 1.0, Effect::DeadThruster { index: 4 });
        assert!(bad.validate(4).unwrap_err().contains("index"));
        let bad = Disturbance::new(
            0.0,
            1.0,
            Effect::DampingScale {
                dof: Dof::Yaw,
                scale: f64::NAN,
            },
        );
        assert!(bad.validate(4).unwrap_err().contains("scale"));
        let bad = Disturbance::new(
            0.0,
            1.0,
            Effect::SinusoidalCurrent {
                mean_ned_m_s: [0.0; 3],
                amplitude_ned_m_s: [0.0; 3],
                period_s: 0.0,
                phase_rad: 0.0,
            },
        );
        assert!(bad.validate(4).unwrap_err().contains("period_s"));
    }

    #[test]
    fn window_is_half_open() {
        let d = Disturbance::new(1.0, 2.0, Effect::ExtraBuoyancy { buoyancy_n: 1.0 });
        let h = 0.01;
        let active: Vec<u32> = (0..300).filter(|&k| d.is_active(k as f64 * h)).collect();
        assert_eq!(active.first(), Some(&100));
        assert_eq!(active.last(), Some(&199));
        assert_eq!(active.len(), 100);
    }

    #[test]
    fn effects_combine() {
        let ds = vec![
            Disturbance::new(
                0.0,
                f64::INFINITY,
                Effect::Wrench {
                    wrench_body: [1.0, 0.0, 0.0, 0.0, 0.0, 20.0],
                },
            ),
            Disturbance::new(
                0.0,
                f64::INFINITY,
                Effect::Wrench {
                    wrench_body: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                },
            ),
            Disturbance::new(
                0.0,
                f64::INFINITY,
                Effect::DampingScale {
                    dof: Dof::Yaw,
                    scale: 2.25,
                },
            ),
            Disturbance::new(
                0.0,
                f64::INFINITY,
                Effect::DampingScale {
                    dof: Dof::Yaw,
                    scale: 2.0,
                },
            ),
            Disturbance::new(0.0, 1.0, Effect::ExtraBuoyancy { buoyancy_n: 7.9 }),
            Disturbance::new(
                0.0,
                f64::INFINITY,
                Effect::Current {
                    velocity_ned_m_s: [0.1, 0.0, 0.0],
                },
            ),
            Disturbance::new(
                0.0,
                f64::INFINITY,
                Effect::SinusoidalCurrent {
                    mean_ned_m_s: [0.0, 0.05, 0.0],
                    amplitude_ned_m_s: [0.0, 0.2, 0.0],
                    period_s: 20.0,
                    phase_rad: 0.0,
                },
            ),
            Disturbance::new(3.0, 4.0, Effect::DeadThruster { index: 1 }),
        ];
        let mut dead = [false; 3];
        let env = environment_at(&ds, 5.0, &mut dead);
        assert_relative_eq!(env.disturbance_body[0], 2.0);
        assert_relative_eq!(env.disturbance_body[5], 20.0);
        assert_relative_eq!(env.damping_scale[5], 4.5);
        assert_relative_eq!(env.damping_scale[0], 1.0);
        assert_eq!(env.extra_buoyancy_n, 0.0, "the floats were removed at 1 s");
        // sin(2π · 5/20) = 1.
        assert_relative_eq!(env.current_ned_m_s, Vector3::new(0.1, 0.25, 0.0));
        assert_eq!(dead, [false; 3]);
        let env = environment_at(&ds, 3.5, &mut dead);
        assert_eq!(dead, [false, true, false]);
        assert_relative_eq!(
            env.current_ned_m_s.y,
            0.05 + 0.2 * (3.5 / 20.0 * std::f64::consts::TAU).sin()
        );
        let env = environment_at(&ds, 0.5, &mut dead);
        assert_eq!(env.extra_buoyancy_n, 7.9);
        assert_eq!(dead, [false; 3]);
    }
}

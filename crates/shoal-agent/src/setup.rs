//! What an agent core is built from: the vehicle model, its actuator, the law and its gains,
//! the control period, the failsafe and the mission limits ([`AgentSetup`]).
//!
//! Two sources give one: a deployable agent file (`crate::file`), and a tank scenario for
//! simulation (`shoal_scenario::Scenario::agent_setup`). Both fill the same fields from the
//! same file vocabulary ([`Controller`], [`GainsSpec`], [`AutopilotOptions`]), and
//! [`autopilot_config`] is the one place those become a `shoal_control::AutopilotConfig`.

use std::fmt;

use serde::{Deserialize, Serialize};
use shoal_control::{
    Autopilot, AutopilotConfig, BbscAxisGains, ControllerKind, Discretization, EstimatorConfig,
    Gains, GstaAxisGains, InertiaModel, ModelTerms, NominalModel, PidAxisGains, PidOptions,
    TrackingMode, WrenchLimitSource,
};
use shoal_dynamics::{Actuator, ThrusterSet, Vehicle, VehicleParams};
use shoal_msgs::Axis;

use crate::actuator::VehicleModel;
use crate::agent::Agent;
use crate::control::{ControlStack, OpenLoopProgram};
use crate::error::Error;
use crate::failsafe::FailsafeConfig;
use crate::mission::MissionConfig;

/// What runs a vehicle, as files name it: a feedback law, or an open-loop thrust programme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Controller {
    Gsta,
    Bbsc,
    Pid,
    OpenLoop,
}

impl Controller {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Gsta => "gsta",
            Self::Bbsc => "bbsc",
            Self::Pid => "pid",
            Self::OpenLoop => "open-loop",
        }
    }

    /// The name the paper's figures use.
    pub fn label(self) -> &'static str {
        match self {
            Self::Gsta => "GSTA",
            Self::Bbsc => "BBSC",
            Self::Pid => "PID",
            Self::OpenLoop => "open loop",
        }
    }

    /// The feedback law, `None` for open loop.
    pub fn feedback(self) -> Option<ControllerKind> {
        match self {
            Self::Gsta => Some(ControllerKind::Gsta),
            Self::Bbsc => Some(ControllerKind::Bbsc),
            Self::Pid => Some(ControllerKind::Pid),
            Self::OpenLoop => None,
        }
    }
}

impl fmt::Display for Controller {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Controller gains: a preset (`shoal_control::Gains`) and per-controller, per-axis overrides.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GainsSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<GainPreset>,
    #[serde(default, skip_serializing_if = "AxisGains::is_empty")]
    pub gsta: AxisGains<GstaAxisGains>,
    #[serde(default, skip_serializing_if = "AxisGains::is_empty")]
    pub bbsc: AxisGains<BbscAxisGains>,
    #[serde(default, skip_serializing_if = "AxisGains::is_empty")]
    pub pid: AxisGains<PidAxisGains>,
}

/// A gain preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum GainPreset {
    /// Table 1 of the paper (6-DOF simulation); PID: a triple pole, not from the paper.
    PaperTable1,
    /// Table 1 with the spiral test's BBSC Γ = diag(20, 20, 20, 10, 10, 10) (§4, Fig. 4).
    PaperTable1Spiral,
    /// Table 2 of the paper (experiments: depth and yaw); PID: a triple pole, not from the paper.
    PaperTable2,
}

impl GainPreset {
    pub fn as_str(self) -> &'static str {
        match self {
            GainPreset::PaperTable1 => "paper-table1",
            GainPreset::PaperTable1Spiral => "paper-table1-spiral",
            GainPreset::PaperTable2 => "paper-table2",
        }
    }

    pub fn gains(self) -> Gains {
        match self {
            GainPreset::PaperTable1 => Gains::paper_table1(),
            GainPreset::PaperTable1Spiral => Gains::paper_table1_spiral(),
            GainPreset::PaperTable2 => Gains::paper_table2(),
        }
    }
}

/// Per-axis overrides.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, bound(deserialize = "T: Deserialize<'de>"))]
pub struct AxisGains<T> {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<T>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<T>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<T>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll: Option<T>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch: Option<T>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw: Option<T>,
}

impl<T> Default for AxisGains<T> {
    fn default() -> Self {
        Self {
            x: None,
            y: None,
            z: None,
            roll: None,
            pitch: None,
            yaw: None,
        }
    }
}

impl<T> AxisGains<T> {
    pub fn axis(&self, axis: Axis) -> Option<&T> {
        match axis {
            Axis::X => self.x.as_ref(),
            Axis::Y => self.y.as_ref(),
            Axis::Z => self.z.as_ref(),
            Axis::Roll => self.roll.as_ref(),
            Axis::Pitch => self.pitch.as_ref(),
            Axis::Yaw => self.yaw.as_ref(),
        }
    }

    pub fn is_empty(&self) -> bool {
        Axis::ALL.iter().all(|&a| self.axis(a).is_none())
    }
}

impl GainsSpec {
    /// The preset (all zero without one: every tracked axis must then be given) with every
    /// override applied.
    pub fn resolve(&self) -> Gains {
        let mut g = self.preset.map_or_else(zero_gains, GainPreset::gains);
        for axis in Axis::ALL {
            let i = axis.index();
            if let Some(a) = self.gsta.axis(axis) {
                g.gsta.lambda[i] = a.lambda;
                g.gsta.k1[i] = a.k1;
                g.gsta.k2[i] = a.k2;
            }
            if let Some(a) = self.bbsc.axis(axis) {
                g.bbsc.gamma[i] = a.gamma;
                g.bbsc.upsilon[i] = a.upsilon;
            }
            if let Some(a) = self.pid.axis(axis) {
                g.pid.kp[i] = a.kp;
                g.pid.ki[i] = a.ki;
                g.pid.kd[i] = a.kd;
            }
        }
        g
    }
}

fn zero_gains() -> Gains {
    Gains {
        gsta: shoal_control::GstaGains {
            lambda: [0.0; 6],
            k1: [0.0; 6],
            k2: [0.0; 6],
        },
        bbsc: shoal_control::BbscGains {
            gamma: [0.0; 6],
            upsilon: [0.0; 6],
        },
        pid: shoal_control::PidGains {
            kp: [0.0; 6],
            ki: [0.0; 6],
            kd: [0.0; 6],
        },
    }
}

/// Control-stack options beyond the gains (`shoal_control::AutopilotConfig`); absent keys take
/// its defaults.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AutopilotOptions {
    /// GSTA discretization: `explicit-euler` (default, the paper's law), `semi-implicit` or
    /// `implicit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub discretization: Option<Discretization>,
    /// Inertia of the reduced laws: `rigid-body` (default) or `with-added-mass`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<InertiaModel>,
    /// Model terms in F(x); absent: the paper's choice per law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_terms: Option<ModelTerms>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pid: Option<PidOptions>,
    /// The controller's model relative to the vehicle file: `"exact"` (default) or factors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal: Option<NominalModel>,
}

/// The autopilot's configuration from the file vocabulary: the one place a scenario's or an
/// agent file's law, gains and options become a `shoal_control::AutopilotConfig`.
pub fn autopilot_config(
    controller: ControllerKind,
    mode: TrackingMode,
    period_s: f64,
    gains: &GainsSpec,
    options: &AutopilotOptions,
    actuator: Actuator,
) -> AutopilotConfig {
    AutopilotConfig {
        controller,
        mode,
        period_s,
        gains: gains.resolve(),
        discretization: options.discretization.unwrap_or_default(),
        inertia: options.inertia.unwrap_or_default(),
        model_terms: options.model_terms,
        wrench_limits: match actuator {
            Actuator::Thrusters => WrenchLimitSource::Thrusters,
            Actuator::IdealWrench => WrenchLimitSource::None,
        },
        estimator: options.estimator.unwrap_or_default(),
        pid: options.pid.unwrap_or_default(),
        nominal: options.nominal.unwrap_or_default(),
    }
}

/// The law of an [`AgentSetup`].
#[derive(Debug, Clone, PartialEq)]
pub enum LawSetup {
    Autopilot(Box<AutopilotConfig>),
    OpenLoop(OpenLoopProgram),
}

/// See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSetup {
    pub vehicle: VehicleParams,
    pub actuator: Actuator,
    pub law: LawSetup,
    /// Control period, s (the real-time loop's timer; in lockstep the tank's tick).
    pub period_s: f64,
    pub failsafe: FailsafeConfig,
    pub mission: MissionConfig,
}

impl AgentSetup {
    /// The control stack (checks the autopilot's configuration against the vehicle).
    pub fn stack(&self) -> Result<ControlStack, Error> {
        self.stack_from(0.0)
    }

    /// The stack of an agent started at `start_s`: an open-loop programme's step times count
    /// from then (0 in lockstep; the start's Unix time for a real-time agent).
    fn stack_from(&self, start_s: f64) -> Result<ControlStack, Error> {
        let thrusters = match self.actuator {
            Actuator::Thrusters => Some(ThrusterSet::from_params(&self.vehicle.thrusters)),
            Actuator::IdealWrench => None,
        };
        Ok(match &self.law {
            LawSetup::Autopilot(config) => {
                let vehicle = Vehicle::new(self.vehicle.clone());
                let autopilot = Autopilot::new((**config).clone(), &vehicle)
                    .map_err(|e| Error::config("control", e.to_string()))?;
                ControlStack::new(autopilot, thrusters)
            }
            LawSetup::OpenLoop(program) => {
                let mut program = program.clone();
                for step in &mut program.steps {
                    step.t_s += start_s;
                }
                ControlStack::open_loop(program, thrusters)
            }
        })
    }

    /// The agent core at `now_s`, nothing assigned yet.
    /// A vehicle heavier than water holds itself at the surface once surfaced
    /// ([`Agent::hold_at_surface`]).
    pub fn agent(&self, now_s: f64) -> Result<Agent, Error> {
        let heavy = self.vehicle.weight_n() > self.vehicle.buoyancy_n();
        let model = match self.actuator {
            Actuator::Thrusters => VehicleModel::new(
                Vehicle::new(self.vehicle.clone()),
                &ThrusterSet::from_params(&self.vehicle.thrusters),
            ),
            Actuator::IdealWrench => None,
        };
        Ok(Agent::new(
            self.stack_from(now_s)?,
            self.failsafe.clone(),
            self.mission.clone(),
            now_s,
        )?
        .hold_at_surface(heavy)
        .with_vehicle_model(model))
    }
}

//! The scenario file, as written in `scenarios/*.toml`.
//!
//! Every table refuses keys it does not know (`deny_unknown_fields`): a typo is an error with the
//! file, line and key, never a silently ignored setting. Units live in the key names (`_s`, `_m`,
//! `_deg`, `_n`); a path names its unit with `unit` (`m` for x, y, z; `deg` by default or `rad`
//! for roll, pitch, yaw). The tank, sensor, disturbance and control-stack tables are the serde
//! types of `shoal-tank` and `shoal-control`, embedded as they are (SI units, radians).
//! Semantic checks (positive periods, finite numbers, known vehicles, …) are in
//! [`crate::validate`].

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Serialize};
use shoal_control::{Discretization, EstimatorConfig, InertiaModel, ModelTerms, PidOptions};
use shoal_tank::{Actuator, Disturbance, SensorConfig, TankConfig};

/// One scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Short name, reported as `scenario` in the run summary.
    pub name: String,
    /// What the scenario reproduces and how it was derived.
    #[serde(default)]
    pub description: String,
    /// Simulated duration.
    pub duration_s: f64,
    /// Control period: one lockstep tick (LIRMIA III: 0.18 s).
    pub control_period_s: f64,
    /// Seed of every random source (sensor noise). `shoal run --seed N` overrides it.
    #[serde(default)]
    pub seed: u64,
    /// The controllers run side by side. Each one gets its own world (a copy of the tank with
    /// every vehicle of the file), so that all of them meet identical conditions and the same
    /// seed. `open-loop` runs the vehicles' `open_loop` thrust programme instead of a controller.
    pub controllers: Vec<ControllerKind>,
    /// Which table of the paper this scenario reproduces, for the report.
    #[serde(default)]
    pub paper: Option<PaperExperiment>,
    /// The tank (`shoal_tank::TankConfig`): `size_m` = [length, width], `depth_m`,
    /// `substep_s` (the control period must be a whole number of substeps), contact settings.
    pub tank: TankConfig,
    pub vehicles: Vec<VehicleSpec>,
}

/// The controllers a vehicle can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    Gsta,
    Bbsc,
    Pid,
    OpenLoop,
}

impl ControllerKind {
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
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The paper's experiments that report an RMSE table (DESIGN §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PaperExperiment {
    /// Table 3, yaw column (Fig. 5).
    YawSine,
    /// Table 3, depth column (Fig. 6).
    DepthSine,
    /// Eq. (59) profile, figure only.
    DepthProfile,
    /// Table 4 (Figs. 7–11).
    DampingPlate,
    /// Table 5 (Figs. 12–15).
    BuoyancyFloats,
    /// Fig. 3, simulation.
    #[serde(rename = "orientation-6dof")]
    Orientation6dof,
    /// Fig. 4, simulation.
    #[serde(rename = "spiral-6dof")]
    Spiral6dof,
}

/// A degree of freedom, in the order of η = (x, y, z, φ, θ, ψ).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
    Roll,
    Pitch,
    Yaw,
}

impl Axis {
    pub const ALL: [Axis; 6] = [
        Axis::X,
        Axis::Y,
        Axis::Z,
        Axis::Roll,
        Axis::Pitch,
        Axis::Yaw,
    ];

    /// Index into η, ν and the wrench τ.
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
            Axis::Roll => "roll",
            Axis::Pitch => "pitch",
            Axis::Yaw => "yaw",
        }
    }

    pub fn is_angle(self) -> bool {
        self.index() >= 3
    }

    /// The unit reports use: metres, or degrees for angles.
    pub fn report_unit(self) -> Unit {
        if self.is_angle() { Unit::Deg } else { Unit::M }
    }

    /// SI (m, rad) → report unit (m, deg).
    pub fn to_report(self, si: f64) -> f64 {
        if self.is_angle() { si.to_degrees() } else { si }
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The unit a path's numbers are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    M,
    Deg,
    Rad,
}

impl Unit {
    /// Multiplier to SI (metres, radians).
    pub fn to_si(self) -> f64 {
        match self {
            Unit::M | Unit::Rad => 1.0,
            Unit::Deg => std::f64::consts::PI / 180.0,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Unit::M => "m",
            Unit::Deg => "deg",
            Unit::Rad => "rad",
        }
    }
}

/// One vehicle. In each controller's world it is called `<id>-<controller>` when the scenario
/// runs more than one controller, `<id>` otherwise.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    pub id: String,
    /// A built-in vehicle (`lirmia3`, `bluerov2-heavy`) or a parameter file, relative to the
    /// scenario file.
    pub model: String,
    /// `thrusters` (allocation, saturation, motor lag) or `ideal_wrench` (the commanded wrench
    /// acts exactly and unsaturated: the paper's simulations).
    #[serde(default)]
    pub actuator: Actuator,
    #[serde(default)]
    pub initial: InitialSpec,
    /// The reference per tracked axis. Either `z` and `yaw` (the reduced depth/yaw laws of
    /// LIRMIA III) or all six axes (the full 6-DOF laws).
    #[serde(default)]
    pub path: BTreeMap<Axis, PathSpec>,
    #[serde(default)]
    pub gains: GainsSpec,
    /// Options of the control stack beyond the gains (all optional).
    #[serde(default)]
    pub autopilot: AutopilotOptions,
    /// Time-windowed disturbances (`shoal_tank::Disturbance`: `kind` = `wrench`,
    /// `damping_scale`, `extra_buoyancy`, `current`, `sinusoidal_current`, `dead_thruster`).
    #[serde(default)]
    pub disturbances: Vec<Disturbance>,
    /// Sensor channels (`shoal_tank::SensorConfig`; SI units, radians). Missing channels take
    /// realistic defaults.
    #[serde(default)]
    pub sensors: SensorConfig,
    /// Replace `sensors` by perfect ones, sampled every substep (the paper's simulations).
    #[serde(default)]
    pub ideal_sensors: bool,
    /// The thrust programme of the `open-loop` controller.
    #[serde(default)]
    pub open_loop: Option<OpenLoopSpec>,
}

/// Control-stack options (`shoal_control::AutopilotConfig`); absent keys take its defaults.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AutopilotOptions {
    /// GSTA discretization: `implicit` (default) or `explicit-euler`.
    #[serde(default)]
    pub discretization: Option<Discretization>,
    /// Inertia of the reduced laws: `with-added-mass` (default) or `rigid-body`.
    #[serde(default)]
    pub inertia: Option<InertiaModel>,
    /// Model terms in F(x); absent: the paper's choice per law.
    #[serde(default)]
    pub model_terms: Option<ModelTerms>,
    #[serde(default)]
    pub estimator: Option<EstimatorConfig>,
    #[serde(default)]
    pub pid: Option<PidOptions>,
}

/// Initial pose, at rest.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// NED position (z = depth).
    #[serde(default)]
    pub position_m: [f64; 3],
    /// Roll, pitch, yaw.
    #[serde(default)]
    pub attitude_deg: [f64; 3],
}

/// A time-parameterised reference x_d(t) for one axis, with its first and second derivatives
/// (Assumption 1 of the paper: bounded).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PathSpec {
    /// x_d = value.
    Constant {
        value: f64,
        #[serde(default)]
        unit: Option<Unit>,
    },
    /// x_d = offset + amplitude · sin(ω t + phase), with ω = 2π / period_s or given directly.
    Sine {
        #[serde(default)]
        offset: f64,
        amplitude: f64,
        #[serde(default)]
        period_s: Option<f64>,
        #[serde(default)]
        omega_rad_s: Option<f64>,
        #[serde(default)]
        phase_deg: f64,
        #[serde(default)]
        unit: Option<Unit>,
    },
    /// x_d = start + rate_per_s · t.
    Ramp {
        #[serde(default)]
        start: f64,
        rate_per_s: f64,
        #[serde(default)]
        unit: Option<Unit>,
    },
    /// Piecewise linear through `points` = [[t_s, value], …] (strictly increasing t), held
    /// constant before the first and after the last point.
    Piecewise {
        points: Vec<[f64; 2]>,
        #[serde(default)]
        unit: Option<Unit>,
    },
}

impl PathSpec {
    pub fn unit(&self) -> Option<Unit> {
        match self {
            PathSpec::Constant { unit, .. }
            | PathSpec::Sine { unit, .. }
            | PathSpec::Ramp { unit, .. }
            | PathSpec::Piecewise { unit, .. } => *unit,
        }
    }
}

/// Controller gains: a preset (`shoal_control::Gains`) and per-controller, per-axis overrides.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GainsSpec {
    #[serde(default)]
    pub preset: Option<GainPreset>,
    #[serde(default)]
    pub gsta: AxisGains<GstaGains>,
    #[serde(default)]
    pub bbsc: AxisGains<BbscGains>,
    #[serde(default)]
    pub pid: AxisGains<PidGains>,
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
}

/// Per-axis overrides.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, bound(deserialize = "T: Deserialize<'de>"))]
pub struct AxisGains<T> {
    #[serde(default)]
    pub x: Option<T>,
    #[serde(default)]
    pub y: Option<T>,
    #[serde(default)]
    pub z: Option<T>,
    #[serde(default)]
    pub roll: Option<T>,
    #[serde(default)]
    pub pitch: Option<T>,
    #[serde(default)]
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
}

/// GSTA (eqs. 9–13): σ = ė + λ e; υ = −k1 φ1(σ) + z, ż = −k2 φ2(σ).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GstaGains {
    pub lambda: f64,
    pub k1: f64,
    pub k2: f64,
}

/// Block backstepping (eq. 34): Γ and Υ entries.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BbscGains {
    pub gamma: f64,
    pub upsilon: f64,
}

/// PID baseline on the earth-frame error, output as an acceleration (scaled by the model's
/// inertia like the other two laws).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
}

/// A thrust programme: piecewise constant from each step's `t_s` on.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopSpec {
    pub steps: Vec<OpenLoopStep>,
}

/// One step: either a thrust per thruster (in the vehicle file's order) or a body wrench
/// (allocated to the thrusters, or applied exactly with the ideal actuator).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopStep {
    pub t_s: f64,
    #[serde(default)]
    pub thrust_n: Option<Vec<f64>>,
    #[serde(default)]
    pub wrench: Option<[f64; 6]>,
}

//! Robustness sweeps (`shoal sweep`): chosen controllers of some base scenarios over a grid of
//! model-error levels, disturbance magnitudes and computation delays, each grid point with many
//! seeds, aggregated into mean, spread and a paired GSTA-against-BBSC comparison.
//!
//! A sweep file (`scenarios/sweeps/*.toml`, [`SweepSpec`]) names its base scenarios, the lanes
//! to run (controllers or `[[variants]]` of each base) and the grid. Each grid point of each base
//! becomes a scenario of its own ([`Case`]), validated like a file ([`Scenario::from_spec`]:
//! a variant's `lmi` gains are designed through that point's model error). A [`Job`] is one case
//! with one seed; [`Sweep::run_job`] runs it with the ordinary direct-transport [`Run`], every
//! lane in its own world as `shoal run` does. Jobs are independent, so a shell may run them on
//! any number of threads; [`aggregate`] orders by job, so the result does not depend on which
//! finished first.
//!
//! The grid's parameters, each a list of values (absent: the base as written):
//!
//! - `model_error` — k scales the base's model error ([`NominalModel`]) about the exact model:
//!   each factor s becomes 1 + k (s − 1), the buoyancy offset b becomes k b. k = 0 is the exact
//!   model, 1 the file's, 2 twice its error, −1 the same error with the other sign.
//! - `disturbance` — k scales every disturbance of the base: wrenches, extra buoyancy and
//!   currents by k, a damping factor s to 1 + k (s − 1). k = 0 removes them.
//! - `compute_delay_periods` — replaces every vehicle's `[vehicles.delays]
//!   compute_delay_periods` (the sensor latency stays the file's).
//!
//! Errors name the sweep file, the line and the field (`grid.model_error[2]`, `lanes[1]`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use shoal_control::NominalModel;
use shoal_tank::{Disturbance, Effect};

use crate::error::ScenarioError;
use crate::load::{Problem, Scenario};
use crate::runner::Run;
use crate::spec::{Axis, Controller, ScenarioSpec, Unit};
use crate::summary::{AxisMetrics, Transport};

/// The most seeds per grid point (a typo guard).
pub const MAX_SEEDS: u32 = 10_000;

fn first_seed() -> u64 {
    1
}

/// One sweep file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Short name (lowercase letters, digits, `-`, `_`).
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Base scenario files, relative to the sweep file.
    pub scenarios: Vec<PathBuf>,
    /// The lanes run in every base: names of its `controllers` or of its `[[variants]]`. At
    /// least one must be a controller.
    pub lanes: Vec<String>,
    /// Runs per grid point, with seeds `first_seed`, `first_seed + 1`, …
    pub seeds: u32,
    #[serde(default = "first_seed")]
    pub first_seed: u64,
    /// Replaces every base's `duration_s` (a quick look; absent: the bases' own).
    #[serde(default)]
    pub duration_s: Option<f64>,
    #[serde(default)]
    pub grid: GridSpec,
}

/// The grid: every combination of the listed values (see the module docs).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    #[serde(default)]
    pub model_error: Option<Vec<f64>>,
    #[serde(default)]
    pub disturbance: Option<Vec<f64>>,
    #[serde(default)]
    pub compute_delay_periods: Option<Vec<u32>>,
}

/// A parameter of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    ModelError,
    Disturbance,
    ComputeDelayPeriods,
}

impl Param {
    pub const ALL: [Param; 3] = [
        Param::ModelError,
        Param::Disturbance,
        Param::ComputeDelayPeriods,
    ];

    /// The key in the file's `[grid]` table (and the CSV's column).
    pub fn key(self) -> &'static str {
        match self {
            Param::ModelError => "model_error",
            Param::Disturbance => "disturbance",
            Param::ComputeDelayPeriods => "compute_delay_periods",
        }
    }

    /// For axis labels and tables.
    pub fn label(self) -> &'static str {
        match self {
            Param::ModelError => "model error (× the file's)",
            Param::Disturbance => "disturbance (× the file's)",
            Param::ComputeDelayPeriods => "computation delay (periods)",
        }
    }

    /// Short, for panel titles: `model error ×2`, `disturbance ×0.5`, `delay 1`.
    pub fn show(self, v: f64) -> String {
        match self {
            Param::ModelError => format!("model error ×{v}"),
            Param::Disturbance => format!("disturbance ×{v}"),
            Param::ComputeDelayPeriods => format!("delay {v}"),
        }
    }
}

/// One point of the grid; a parameter the grid does not list is `None` (the base as written).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Point {
    pub model_error: Option<f64>,
    pub disturbance: Option<f64>,
    pub compute_delay_periods: Option<u32>,
}

impl Point {
    pub fn get(&self, p: Param) -> Option<f64> {
        match p {
            Param::ModelError => self.model_error,
            Param::Disturbance => self.disturbance,
            Param::ComputeDelayPeriods => self.compute_delay_periods.map(f64::from),
        }
    }

    /// `model error ×1, disturbance ×2` (the listed parameters only; `as written` for none).
    pub fn describe(&self) -> String {
        let parts: Vec<String> = Param::ALL
            .iter()
            .filter_map(|&p| self.get(p).map(|v| p.show(v)))
            .collect();
        if parts.is_empty() {
            "as written".into()
        } else {
            parts.join(", ")
        }
    }
}

/// One base scenario at one grid point.
#[derive(Debug, Clone)]
pub struct Case {
    /// Index into [`Sweep::bases`].
    pub base: usize,
    /// Index into [`Sweep::points`].
    pub point: usize,
    pub scenario: Scenario,
}

/// One run: a case with one seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Job {
    /// Index into [`Sweep::cases`].
    pub case: usize,
    pub seed: u64,
}

/// A loaded, validated sweep: its bases, its grid and one scenario per base and point.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub spec: SweepSpec,
    pub file: PathBuf,
    pub bases: Vec<Scenario>,
    /// Every combination, model error outermost, delay innermost.
    pub points: Vec<Point>,
    /// Base-major: `cases[base * points.len() + point]`.
    pub cases: Vec<Case>,
}

/// One tracked axis of one lane in one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    pub case: usize,
    pub seed: u64,
    /// Index into the base's `vehicles`, and its id.
    pub vehicle: usize,
    pub vehicle_id: String,
    /// Index into the sweep's `lanes`, and the name.
    pub lane: usize,
    pub lane_name: String,
    pub controller: Controller,
    pub axis: Axis,
    pub metrics: AxisMetrics,
    /// The lane ran to the end without a failsafe.
    pub completed: bool,
}

impl Sweep {
    /// Reads and validates a sweep file and its base scenarios (relative to it).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses `text` as if read from `file`; the base scenarios are loaded from disk.
    pub fn parse(text: &str, file: &Path) -> Result<Self, ScenarioError> {
        let (spec, fields) =
            shoal_toml::from_str::<SweepSpec>(text).map_err(|f| ScenarioError::Parse {
                file: file.to_path_buf(),
                line: f.line,
                column: f.column,
                field: f.field,
                message: f.message,
            })?;
        let invalid = |p: Problem| ScenarioError::Invalid {
            file: file.to_path_buf(),
            line: shoal_toml::line_of(&fields, text, &p.field),
            field: p.field,
            message: p.message,
        };
        check(&spec).map_err(invalid)?;
        let dir = file.parent().unwrap_or(Path::new("."));
        let mut bases = Vec::with_capacity(spec.scenarios.len());
        for f in &spec.scenarios {
            bases.push(Scenario::load(dir.join(f))?);
        }
        for base in &bases {
            check_base(&spec, base).map_err(invalid)?;
        }
        let points = grid(&spec.grid);
        let mut cases = Vec::with_capacity(bases.len() * points.len());
        for (b, base) in bases.iter().enumerate() {
            for (p, point) in points.iter().enumerate() {
                let derived = derive(&base.spec, &spec, point).map_err(invalid)?;
                let scenario = Scenario::from_spec(derived, &base.file).map_err(|e| {
                    invalid(Problem::new(
                        "grid",
                        format!("{} at {}: {e}", base.file.display(), point.describe()),
                    ))
                })?;
                cases.push(Case {
                    base: b,
                    point: p,
                    scenario,
                });
            }
        }
        Ok(Self {
            spec,
            file: file.to_path_buf(),
            bases,
            points,
            cases,
        })
    }

    /// The case of base `b` at point `p`.
    pub fn case(&self, b: usize, p: usize) -> &Case {
        &self.cases[b * self.points.len() + p]
    }

    /// The seeds of every grid point, in order.
    pub fn seeds(&self) -> impl Iterator<Item = u64> + '_ {
        (0..u64::from(self.spec.seeds)).map(|i| self.spec.first_seed.wrapping_add(i))
    }

    /// Every run, case by case, seed by seed.
    pub fn jobs(&self) -> Vec<Job> {
        (0..self.cases.len())
            .flat_map(|case| self.seeds().map(move |seed| Job { case, seed }))
            .collect()
    }

    /// The grid's parameters, in [`Param::ALL`] order, with their values in file order.
    pub fn params(&self) -> Vec<(Param, Vec<f64>)> {
        let g = &self.spec.grid;
        let mut out = Vec::new();
        if let Some(v) = &g.model_error {
            out.push((Param::ModelError, v.clone()));
        }
        if let Some(v) = &g.disturbance {
            out.push((Param::Disturbance, v.clone()));
        }
        if let Some(v) = &g.compute_delay_periods {
            out.push((
                Param::ComputeDelayPeriods,
                v.iter().map(|&d| d.into()).collect(),
            ));
        }
        out
    }

    /// Index of `name` in the sweep's `lanes`.
    pub fn lane_index(&self, name: &str) -> Option<usize> {
        self.spec.lanes.iter().position(|l| l == name)
    }

    /// Runs one job (the direct transport, no trace) and returns every tracked axis of every
    /// lane.
    pub fn run_job(&self, job: &Job) -> Result<Vec<Sample>, ScenarioError> {
        let scenario = &self.cases[job.case].scenario;
        let mut run = Run::new(scenario, Some(job.seed))?.with_trace(false);
        run.run_to_end(|_, _| {})?;
        let summary = run.summary(Transport::Direct, 0.0);
        let lanes = scenario.lanes()?;
        let mut out = Vec::new();
        for (lane, v) in lanes.iter().zip(&summary.vehicles) {
            let name = match lane.variant {
                Some(i) => scenario.spec.variants[i].name.as_str(),
                None => lane.controller.as_str(),
            };
            let Some(li) = self.lane_index(name) else {
                continue;
            };
            for (&axis, &metrics) in &v.axes {
                out.push(Sample {
                    case: job.case,
                    seed: job.seed,
                    vehicle: lane.vehicle,
                    vehicle_id: scenario.spec.vehicles[lane.vehicle].id.clone(),
                    lane: li,
                    lane_name: name.to_string(),
                    controller: lane.controller,
                    axis,
                    metrics,
                    completed: v.completed,
                });
            }
        }
        Ok(out)
    }
}

fn check(s: &SweepSpec) -> Result<(), Problem> {
    let id_ok = !s.name.is_empty()
        && s.name.len() <= 64
        && (s.name.chars())
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "-_".contains(c))
        && !s.name.starts_with('-');
    if !id_ok {
        return Err(Problem::new(
            "name",
            format!(
                "`{}` is not a valid name: use 1–64 lowercase letters, digits, `-` or `_`",
                s.name
            ),
        ));
    }
    if s.scenarios.is_empty() {
        return Err(Problem::new("scenarios", "list at least one scenario file"));
    }
    if s.lanes.is_empty() {
        return Err(Problem::new(
            "lanes",
            "list at least one controller or variant",
        ));
    }
    let mut seen = BTreeSet::new();
    for (i, l) in s.lanes.iter().enumerate() {
        if !seen.insert(l.as_str()) {
            return Err(Problem::new(
                format!("lanes[{i}]"),
                format!("`{l}` is listed twice"),
            ));
        }
    }
    if s.seeds == 0 || s.seeds > MAX_SEEDS {
        return Err(Problem::new(
            "seeds",
            format!("must be 1 to {MAX_SEEDS}, got {}", s.seeds),
        ));
    }
    if let Some(d) = s.duration_s
        && !(d.is_finite() && d > 0.0)
    {
        return Err(Problem::new(
            "duration_s",
            format!("must be finite and > 0, got {d}"),
        ));
    }
    let g = &s.grid;
    let lists: [(&str, Option<Vec<f64>>); 3] = [
        ("model_error", g.model_error.clone()),
        ("disturbance", g.disturbance.clone()),
        (
            "compute_delay_periods",
            (g.compute_delay_periods.as_ref()).map(|v| v.iter().map(|&d| d.into()).collect()),
        ),
    ];
    for (key, values) in lists {
        let Some(values) = values else { continue };
        let f = format!("grid.{key}");
        if values.is_empty() {
            return Err(Problem::new(f, "list at least one value, or leave it out"));
        }
        for (i, &v) in values.iter().enumerate() {
            let fi = format!("{f}[{i}]");
            if !v.is_finite() {
                return Err(Problem::new(fi, format!("must be finite, got {v}")));
            }
            if key == "disturbance" && v < 0.0 {
                return Err(Problem::new(
                    fi,
                    format!("a magnitude: must be ≥ 0, got {v}"),
                ));
            }
            if values[..i].contains(&v) {
                return Err(Problem::new(fi, format!("{v} is listed twice")));
            }
        }
    }
    Ok(())
}

/// What the grid can change in base `b`: every lane exists, and every swept parameter has
/// something to act on that no chosen variant fixes.
fn check_base(s: &SweepSpec, base: &Scenario) -> Result<(), Problem> {
    let file = base.file.display();
    let spec = &base.spec;
    let mut controllers = 0;
    for (i, name) in s.lanes.iter().enumerate() {
        let f = format!("lanes[{i}]");
        if spec.controllers.iter().any(|c| c.as_str() == name) {
            controllers += 1;
            continue;
        }
        let Some(v) = spec.variants.iter().find(|v| &v.name == name) else {
            let variants: Vec<&str> = spec.variants.iter().map(|v| v.name.as_str()).collect();
            let controllers: Vec<&str> = spec.controllers.iter().map(|c| c.as_str()).collect();
            return Err(Problem::new(
                f,
                format!(
                    "`{name}` is neither a controller nor a variant of {file} (controllers: {}; variants: {})",
                    controllers.join(", "),
                    if variants.is_empty() {
                        "none".to_string()
                    } else {
                        variants.join(", ")
                    }
                ),
            ));
        };
        if s.grid.model_error.is_some() && v.autopilot.nominal.is_some() {
            return Err(Problem::new(
                f,
                format!(
                    "variant `{name}` of {file} fixes its own autopilot.nominal: grid.model_error cannot vary it"
                ),
            ));
        }
        if s.grid.compute_delay_periods.is_some() && v.delays.is_some() {
            return Err(Problem::new(
                f,
                format!(
                    "variant `{name}` of {file} fixes its own delays: grid.compute_delay_periods cannot vary them"
                ),
            ));
        }
    }
    if controllers == 0 {
        return Err(Problem::new(
            "lanes",
            format!("name at least one of the controllers of {file}, not only variants"),
        ));
    }
    if s.grid.model_error.is_some() {
        for (i, v) in spec.vehicles.iter().enumerate() {
            if v.autopilot.nominal.unwrap_or_default().is_exact() {
                return Err(Problem::new(
                    "grid.model_error",
                    format!(
                        "vehicles[{i}] of {file} has the exact model: model_error scales a model error ([vehicles.autopilot.nominal]), and there is none"
                    ),
                ));
            }
        }
    }
    if s.grid.disturbance.is_some() {
        let all: Vec<&Disturbance> = spec.vehicles.iter().flat_map(|v| &v.disturbances).collect();
        if all.is_empty() {
            return Err(Problem::new(
                "grid.disturbance",
                format!("{file} has no disturbance to scale"),
            ));
        }
        if all
            .iter()
            .any(|d| matches!(d.effect, Effect::DeadThruster { .. }))
        {
            return Err(Problem::new(
                "grid.disturbance",
                format!("{file} has a dead_thruster disturbance, which has no magnitude to scale"),
            ));
        }
    }
    Ok(())
}

/// Every combination of the listed values, model error outermost.
fn grid(g: &GridSpec) -> Vec<Point> {
    fn opt<T: Copy>(v: &Option<Vec<T>>) -> Vec<Option<T>> {
        match v {
            Some(v) => v.iter().copied().map(Some).collect(),
            None => vec![None],
        }
    }
    let mut out = Vec::new();
    for &model_error in &opt(&g.model_error) {
        for &disturbance in &opt(&g.disturbance) {
            for &compute_delay_periods in &opt(&g.compute_delay_periods) {
                out.push(Point {
                    model_error,
                    disturbance,
                    compute_delay_periods,
                });
            }
        }
    }
    out
}

/// The model error scaled by `k` about the exact model (see the module docs).
pub fn scale_nominal(m: NominalModel, k: f64) -> NominalModel {
    let about_one = |s: f64| 1.0 + k * (s - 1.0);
    NominalModel {
        damping_scale: about_one(m.damping_scale),
        added_mass_scale: about_one(m.added_mass_scale),
        inertia_scale: about_one(m.inertia_scale),
        net_buoyancy_offset_n: k * m.net_buoyancy_offset_n,
    }
}

/// A disturbance's magnitude scaled by `k` (see the module docs); `None` for a dead thruster.
pub fn scale_disturbance(d: &Disturbance, k: f64) -> Option<Disturbance> {
    let v3 = |v: [f64; 3]| v.map(|x| x * k);
    let effect = match &d.effect {
        Effect::Wrench { wrench_body } => Effect::Wrench {
            wrench_body: wrench_body.map(|x| x * k),
        },
        Effect::DampingScale { dof, scale } => Effect::DampingScale {
            dof: *dof,
            scale: 1.0 + k * (scale - 1.0),
        },
        Effect::ExtraBuoyancy { buoyancy_n } => Effect::ExtraBuoyancy {
            buoyancy_n: k * buoyancy_n,
        },
        Effect::Current { velocity_ned_m_s } => Effect::Current {
            velocity_ned_m_s: v3(*velocity_ned_m_s),
        },
        Effect::SinusoidalCurrent {
            mean_ned_m_s,
            amplitude_ned_m_s,
            period_s,
            phase_rad,
        } => Effect::SinusoidalCurrent {
            mean_ned_m_s: v3(*mean_ned_m_s),
            amplitude_ned_m_s: v3(*amplitude_ned_m_s),
            period_s: *period_s,
            phase_rad: *phase_rad,
        },
        Effect::DeadThruster { .. } => return None,
    };
    Some(Disturbance {
        effect,
        ..d.clone()
    })
}

/// The base's spec at `point`, with only the sweep's lanes.
fn derive(base: &ScenarioSpec, s: &SweepSpec, point: &Point) -> Result<ScenarioSpec, Problem> {
    let mut spec = base.clone();
    let chosen = |name: &str| s.lanes.iter().any(|l| l == name);
    spec.controllers.retain(|c| chosen(c.as_str()));
    spec.variants.retain(|v| chosen(&v.name));
    if let Some(d) = s.duration_s {
        spec.duration_s = d;
    }
    for v in &mut spec.vehicles {
        if let Some(k) = point.model_error {
            let m = v.autopilot.nominal.unwrap_or_default();
            v.autopilot.nominal = Some(scale_nominal(m, k));
        }
        if let Some(k) = point.disturbance {
            v.disturbances = (v.disturbances.iter())
                .map(|d| scale_disturbance(d, k))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| {
                    Problem::new("grid.disturbance", "a dead thruster has no magnitude")
                })?;
        }
        if let Some(n) = point.compute_delay_periods {
            v.delays.compute_delay_periods = n;
        }
    }
    Ok(spec)
}

/// Mean, spread and extremes of one lane's RMSE on one axis at one grid point, over seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stat {
    pub base: usize,
    pub scenario: String,
    pub point: usize,
    pub vehicle: usize,
    pub vehicle_id: String,
    pub lane: usize,
    pub lane_name: String,
    pub controller: Controller,
    pub axis: Axis,
    pub unit: Unit,
    /// Runs that gave this axis, and how many of them completed without a failsafe.
    pub n: usize,
    pub completed: usize,
    pub mean: f64,
    /// Sample standard deviation (n − 1); 0 for one run.
    pub std: f64,
    pub min: f64,
    pub max: f64,
    /// Mean time with a thruster of this axis at its limit, s.
    pub saturated_s: f64,
}

/// A GSTA lane against a BBSC lane on one axis at one grid point, paired by seed (the same
/// sensor noise, start and pushes).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub base: usize,
    pub scenario: String,
    pub point: usize,
    pub vehicle: usize,
    pub axis: Axis,
    pub gsta: String,
    pub bbsc: String,
    pub gsta_mean: f64,
    pub bbsc_mean: f64,
    /// gsta_mean / bbsc_mean: below 1, GSTA's RMSE is the lower.
    pub ratio: f64,
    /// Seeds where GSTA's RMSE is below BBSC's, of `paired`.
    pub gsta_lower: usize,
    pub paired: usize,
}

/// A run that could not go on (its lanes are missing from the statistics).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failed {
    pub scenario: String,
    pub point: usize,
    pub seed: u64,
    pub message: String,
}

/// Everything a sweep measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub samples: Vec<Sample>,
    pub stats: Vec<Stat>,
    pub comparisons: Vec<Comparison>,
    pub failed: Vec<Failed>,
}

impl Report {
    /// Every lane of every run completed, and every run ran to its end.
    pub fn all_completed(&self) -> bool {
        self.failed.is_empty() && self.samples.iter().all(|s| s.completed)
    }

    /// The statistic of one lane (by index) at one point.
    pub fn stat(
        &self,
        base: usize,
        vehicle: usize,
        axis: Axis,
        lane: usize,
        point: usize,
    ) -> Option<&Stat> {
        self.stats.iter().find(|s| {
            s.base == base
                && s.vehicle == vehicle
                && s.axis == axis
                && s.lane == lane
                && s.point == point
        })
    }
}

/// Mean, sample standard deviation, min and max.
pub fn moments(xs: &[f64]) -> (f64, f64, f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, var.sqrt(), min, max)
}

/// Statistics and comparisons from every job's outcome, taken in `jobs` order (so that the
/// result is the same whatever order the jobs finished in).
pub fn aggregate(sweep: &Sweep, outcomes: Vec<(Job, Result<Vec<Sample>, String>)>) -> Report {
    let mut outcomes = outcomes;
    outcomes.sort_by_key(|(j, _)| (j.case, j.seed));
    let mut samples = Vec::new();
    let mut failed = Vec::new();
    for (job, r) in outcomes {
        let case = &sweep.cases[job.case];
        match r {
            Ok(s) => samples.extend(s),
            Err(message) => failed.push(Failed {
                scenario: sweep.bases[case.base].spec.name.clone(),
                point: case.point,
                seed: job.seed,
                message,
            }),
        }
    }
    // (base, vehicle, axis, lane, point) → samples, in seed order.
    let mut groups: BTreeMap<(usize, usize, Axis, usize, usize), Vec<&Sample>> = BTreeMap::new();
    for s in &samples {
        let case = &sweep.cases[s.case];
        groups
            .entry((case.base, s.vehicle, s.axis, s.lane, case.point))
            .or_default()
            .push(s);
    }
    let mut stats = Vec::new();
    for (&(base, vehicle, axis, lane, point), group) in &groups {
        let rmse: Vec<f64> = group.iter().map(|s| s.metrics.rmse).collect();
        let (mean, std, min, max) = moments(&rmse);
        let sat: Vec<f64> = group.iter().map(|s| s.metrics.saturated_s).collect();
        stats.push(Stat {
            base,
            scenario: sweep.bases[base].spec.name.clone(),
            point,
            vehicle,
            vehicle_id: group[0].vehicle_id.clone(),
            lane,
            lane_name: group[0].lane_name.clone(),
            controller: group[0].controller,
            axis,
            unit: group[0].metrics.unit,
            n: group.len(),
            completed: group.iter().filter(|s| s.completed).count(),
            mean,
            std,
            min,
            max,
            saturated_s: moments(&sat).0,
        });
    }
    let mut comparisons = Vec::new();
    let lanes_of = |c: Controller| -> Vec<usize> {
        (stats.iter())
            .filter(|s| s.controller == c)
            .map(|s| s.lane)
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect()
    };
    let (gstas, bbscs) = (lanes_of(Controller::Gsta), lanes_of(Controller::Bbsc));
    let keys: BTreeSet<(usize, usize, Axis, usize)> =
        groups.keys().map(|&(b, v, a, _, p)| (b, v, a, p)).collect();
    for &(base, vehicle, axis, point) in &keys {
        for &g in &gstas {
            for &b in &bbscs {
                let (Some(gs), Some(bs)) = (
                    groups.get(&(base, vehicle, axis, g, point)),
                    groups.get(&(base, vehicle, axis, b, point)),
                ) else {
                    continue;
                };
                let by_seed: BTreeMap<u64, f64> =
                    bs.iter().map(|s| (s.seed, s.metrics.rmse)).collect();
                let pairs: Vec<(f64, f64)> = gs
                    .iter()
                    .filter_map(|s| by_seed.get(&s.seed).map(|&b| (s.metrics.rmse, b)))
                    .collect();
                if pairs.is_empty() {
                    continue;
                }
                let n = pairs.len() as f64;
                let gm = pairs.iter().map(|p| p.0).sum::<f64>() / n;
                let bm = pairs.iter().map(|p| p.1).sum::<f64>() / n;
                comparisons.push(Comparison {
                    base,
                    scenario: sweep.bases[base].spec.name.clone(),
                    point,
                    vehicle,
                    axis,
                    gsta: sweep.spec.lanes[g].clone(),
                    bbsc: sweep.spec.lanes[b].clone(),
                    gsta_mean: gm,
                    bbsc_mean: bm,
                    ratio: gm / bm,
                    gsta_lower: pairs.iter().filter(|p| p.0 < p.1).count(),
                    paired: pairs.len(),
                });
            }
        }
    }
    Report {
        samples,
        stats,
        comparisons,
        failed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper(name: &str) -> String {
        format!(
            "{}/../../scenarios/paper/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        )
    }

    fn sweep_text(grid: &str) -> String {
        format!(
            "name = \"tiny\"\nscenarios = [{:?}]\nlanes = [\"gsta\", \"bbsc\", \"gsta-lmi\"]\nseeds = 2\nduration_s = 3.6\n\n[grid]\n{grid}\n",
            paper("yaw-sine")
        )
    }

    fn parse(text: &str) -> Result<Sweep, ScenarioError> {
        Sweep::parse(text, Path::new("tiny.toml"))
    }

    #[test]
    fn the_grid_is_every_combination_and_scales_about_the_exact_model() {
        let s = parse(&sweep_text(
            "model_error = [0.0, 2.0]\ndisturbance = [0.0, 0.5, 1.0]",
        ))
        .unwrap();
        assert_eq!(s.points.len(), 6);
        assert_eq!(s.cases.len(), 6);
        assert_eq!(s.jobs().len(), 12);
        // Model error 2 of the file's 0.75, 0.85, −0.75 N: 0.5, 0.7, −1.5 N.
        let v = &s.case(0, 3).scenario.spec.vehicles[0];
        assert_eq!(s.points[3].model_error, Some(2.0));
        let m = v.autopilot.nominal.unwrap();
        assert_eq!(
            (m.damping_scale, m.added_mass_scale, m.net_buoyancy_offset_n),
            (0.5, 0.5, -1.5)
        );
        assert!((m.inertia_scale - 0.7).abs() < 1e-12);
        assert!(
            s.case(0, 0).scenario.spec.vehicles[0]
                .autopilot
                .nominal
                .unwrap()
                .is_exact()
        );
        // Disturbance ×0.5: the 20 N, 6 N·m push is 10 N, 3 N·m.
        assert_eq!(
            s.case(0, 4).scenario.spec.vehicles[0].disturbances[0].effect,
            Effect::Wrench {
                wrench_body: [0.0, 10.0, 0.0, 0.0, 0.0, 3.0]
            }
        );
        // Only the chosen lanes, and the LMI designed through each point's inertia error.
        let sc = &s.case(0, 0).scenario;
        assert_eq!(sc.spec.controllers, [Controller::Gsta, Controller::Bbsc]);
        assert_eq!(sc.spec.variants.len(), 1);
        let k1 = |p: usize| {
            s.case(0, p).scenario.lmi[0][0].as_ref().unwrap().axes[1]
                .gains
                .k1
        };
        assert_ne!(k1(0), k1(3));
    }

    #[test]
    fn a_damping_factor_scales_about_one() {
        let d = Disturbance::new(
            0.0,
            f64::INFINITY,
            Effect::DampingScale {
                dof: shoal_tank::Dof::Yaw,
                scale: 2.25,
            },
        );
        match scale_disturbance(&d, 2.0).unwrap().effect {
            Effect::DampingScale { scale, .. } => assert_eq!(scale, 3.5),
            e => panic!("{e:?}"),
        }
    }

    #[test]
    fn statistics_pair_seeds_and_do_not_depend_on_the_order_runs_finished() {
        let s = parse(&sweep_text("disturbance = [1.0]")).unwrap();
        let jobs = s.jobs();
        let outcomes: Vec<_> = jobs
            .iter()
            .map(|j| (*j, s.run_job(j).map_err(|e| e.to_string())))
            .collect();
        let mut reversed = outcomes.clone();
        reversed.reverse();
        let a = aggregate(&s, outcomes);
        assert_eq!(a, aggregate(&s, reversed));
        assert!(a.failed.is_empty());
        // 3 lanes × 2 axes, each over both seeds.
        assert_eq!(a.stats.len(), 6);
        assert!(
            a.stats
                .iter()
                .all(|st| st.n == 2 && st.min <= st.mean && st.mean <= st.max)
        );
        // gsta and gsta-lmi against bbsc, on z and yaw.
        assert_eq!(a.comparisons.len(), 4);
        let c = &a.comparisons[0];
        assert_eq!(c.paired, 2);
        assert_eq!(c.ratio, c.gsta_mean / c.bbsc_mean);
        let yaw = |lane| a.stat(0, 0, Axis::Yaw, lane, 0).unwrap().mean;
        let cy = (a.comparisons.iter())
            .find(|c| c.axis == Axis::Yaw && c.gsta == "gsta")
            .unwrap();
        assert_eq!((cy.gsta_mean, cy.bbsc_mean), (yaw(0), yaw(1)));
    }

    #[test]
    fn moments_of_a_known_sample() {
        let (mean, std, min, max) = moments(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((mean, min, max), (2.5, 1.0, 4.0));
        assert!((std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(moments(&[2.0]).1, 0.0);
    }

    fn error_of(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn bad_sweeps_name_the_line_and_field() {
        let e = error_of(&sweep_text("model_error = [0.0, 1.0, 0.0]"));
        assert!(e.contains("tiny.toml:8: grid.model_error[2]"), "{e}");
        let e = error_of(&sweep_text("disturbance = [-1.0]"));
        assert!(e.contains(":8: grid.disturbance[0]: a magnitude"), "{e}");
        let e = error_of(&sweep_text("speed = [1.0]"));
        assert!(e.contains("tiny.toml:8:") && e.contains("speed"), "{e}");
        let e = error_of(&sweep_text("").replace("\"gsta-lmi\"", "\"gsta-fast\""));
        assert!(
            e.contains("tiny.toml:3: lanes[2]: `gsta-fast` is neither"),
            "{e}"
        );
        // A variant that fixes its own model cannot be swept over model error.
        let e =
            error_of(&sweep_text("model_error = [1.0]").replace("\"gsta-lmi\"", "\"gsta-exact\""));
        assert!(e.contains("lanes[2]: variant `gsta-exact`"), "{e}");
        // A model error that makes a factor non-positive: named at the grid, with the point.
        let e = error_of(&sweep_text("model_error = [5.0]"));
        assert!(
            e.contains("tiny.toml:7: grid:") && e.contains("model error ×5"),
            "{e}"
        );
        // depth-profile has no disturbance to scale.
        let e = error_of(&sweep_text("disturbance = [2.0]").replace("yaw-sine", "depth-profile"));
        assert!(
            e.contains("grid.disturbance: ") && e.contains("no disturbance"),
            "{e}"
        );
        let e = error_of(&sweep_text("").replace("seeds = 2", "seeds = 0"));
        assert!(e.contains("tiny.toml:4: seeds: must be 1 to"), "{e}");
    }
}

//! The direct-transport lockstep runner: a sans-I/O [`Run`] value, stepped one control tick at a
//! time.
//!
//! At tick k (t_k = k·T, T the control period) the runner
//!
//! 1. polls every vehicle's sensors ([`Run::sense`]),
//! 2. hands each sample to that vehicle's [`VehicleController`] (autopilot + thrust allocation,
//!    or an open-loop thrust programme), which answers with an [`Actuation`],
//! 3. applies the actuations ([`Run::actuate`]): thrusts or ideal wrenches are set, metrics and
//!    the trace are recorded, and every tank steps its physics to t_{k+1} (substeps inside).
//!
//! [`Run::step`] does all three in-process. A transport that moves samples and actuations over
//! the network (Zenoh) calls [`Run::sense`] and [`Run::actuate`] itself, with the controllers
//! taken out by [`Run::take_controllers`] and run elsewhere; since a controller is a
//! deterministic function of its samples, the metrics are bit-identical. An actuation that did
//! not arrive is passed as `None`: the previous command is held and a missed deadline counted.
//!
//! Each controller of the scenario runs in its own world (a [`Tank`] holding every vehicle of
//! the file), all worlds alike: the same start, disturbances and sensor seeds.

use nalgebra::{DVector, Vector6};
use shoal_control::metrics::AxisMetrics as MetricsAccumulator;
use shoal_control::reference::angle_error;
use shoal_control::{
    Autopilot, AutopilotConfig, HeldReadings, Measurement, Reference, ReferenceSet, TrackingMode,
    WrenchLimitSource,
};
use shoal_dynamics::{State, ThrusterSet, Vehicle};
use shoal_tank::{Actuator, SensorConfig, SensorSample, Tank, VehicleIndex};

use crate::error::ScenarioError;
use crate::gains;
use crate::load::Scenario;
use crate::spec::{Axis, ControllerKind, OpenLoopSpec, PathSpec, Unit, VehicleSpec};
use crate::summary::{
    AxisMetrics, CollisionReport, FailsafeReport, RunSummary, Transport, VehicleSummary,
};
use crate::validate;

/// What a controller answers to one sensor sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuation {
    /// Thrust per thruster, N (empty for an ideal wrench actuator).
    pub thrust_n: Vec<f64>,
    /// The body wrench the control law asked for (X, Y, Z, K, M, N).
    pub wrench_body: Vector6<f64>,
    /// The body wrench the allocated thrusts give (= `wrench_body` for an ideal actuator).
    pub achieved_body: Vector6<f64>,
    /// Per wrench component: cut by the law's limits or by a saturated thruster serving it.
    pub saturated: [bool; 6],
    /// The pose η the controller used (sensor readings, held between samples), SI.
    pub estimate: Vector6<f64>,
    /// The rates η̇ the law used (measured or estimated), SI.
    pub rate: Vector6<f64>,
    /// Why the controller gave up (it then commands zero thrust for good).
    pub fault: Option<String>,
}

/// The last reading of each sensor channel (zero-order hold between samples).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Held(HeldReadings);

impl Held {
    fn update(&mut self, s: &SensorSample) {
        let h = &mut self.0;
        h.yaw_rad = s.yaw_rad.or(h.yaw_rad);
        h.yaw_rate_rad_s = s.yaw_rate_rad_s.or(h.yaw_rate_rad_s);
        h.roll_pitch_rad = s.roll_pitch_rad.or(h.roll_pitch_rad);
        h.depth_m = s.depth_m.or(h.depth_m);
        h.position_ned_m = s.position_ned_m.or(h.position_ned_m);
        h.velocity_body = s.velocity_body.or(h.velocity_body);
    }

    fn measurement(&self, mode: TrackingMode) -> Option<Measurement> {
        self.0.measurement(mode)
    }
}

#[derive(Debug, Clone)]
enum Law {
    Closed {
        autopilot: Box<Autopilot>,
        mode: TrackingMode,
        path: Box<ReferenceSet>,
    },
    OpenLoop(OpenLoopSpec),
}

/// One vehicle's side of the loop: sensor samples in, thrust commands out. Deterministic.
#[derive(Debug, Clone)]
pub struct VehicleController {
    pub id: String,
    pub controller: ControllerKind,
    law: Law,
    /// `None` for an ideal wrench actuator.
    thrusters: Option<ThrusterSet>,
    held: Held,
    fault: Option<String>,
}

impl VehicleController {
    fn new(
        id: String,
        controller: ControllerKind,
        spec: &VehicleSpec,
        vehicle: &Vehicle,
        period_s: f64,
    ) -> Result<Self, String> {
        let thrusters = match spec.actuator {
            Actuator::Thrusters => Some(ThrusterSet::from_params(&vehicle.params.thrusters)),
            Actuator::IdealWrench => None,
        };
        let law = match controller {
            ControllerKind::OpenLoop => Law::OpenLoop(
                spec.open_loop
                    .clone()
                    .ok_or("the open-loop controller needs [vehicles.open_loop]")?,
            ),
            c => {
                let mode = validate::mode("path", spec).map_err(|p| p.message)?;
                let o = &spec.autopilot;
                let config = AutopilotConfig {
                    controller: match c {
                        ControllerKind::Gsta => shoal_control::ControllerKind::Gsta,
                        ControllerKind::Bbsc => shoal_control::ControllerKind::Bbsc,
                        _ => shoal_control::ControllerKind::Pid,
                    },
                    mode,
                    period_s,
                    gains: gains::resolve(&spec.gains),
                    discretization: o.discretization.unwrap_or_default(),
                    inertia: o.inertia.unwrap_or_default(),
                    model_terms: o.model_terms,
                    wrench_limits: match spec.actuator {
                        Actuator::Thrusters => WrenchLimitSource::Thrusters,
                        Actuator::IdealWrench => WrenchLimitSource::None,
                    },
                    estimator: o.estimator.unwrap_or_default(),
                    pid: o.pid.unwrap_or_default(),
                };
                let autopilot = Autopilot::new(config, vehicle).map_err(|e| e.to_string())?;
                Law::Closed {
                    autopilot: Box::new(autopilot),
                    mode,
                    path: Box::new(reference_set(spec)),
                }
            }
        };
        Ok(Self {
            id,
            controller,
            law,
            thrusters,
            held: Held::default(),
            fault: None,
        })
    }

    fn zero(&self) -> Actuation {
        zero(self.thrusters.as_ref(), &self.fault)
    }

    /// One control sample at `t_s`; `sample` is `None` when no sensor had a new reading.
    pub fn step(&mut self, t_s: f64, sample: Option<&SensorSample>) -> Actuation {
        if let Some(s) = sample {
            self.held.update(s);
        }
        if self.fault.is_some() {
            return self.zero();
        }
        let mut out = self.zero();
        match &mut self.law {
            Law::OpenLoop(ol) => {
                let Some(step) = ol.steps.iter().rev().find(|s| s.t_s <= t_s + 1e-9) else {
                    return out;
                };
                match (&step.thrust_n, &step.wrench) {
                    (Some(f), _) => {
                        if let Some(set) = &self.thrusters {
                            let mut sat = [false; 6];
                            let limited: Vec<f64> = f
                                .iter()
                                .zip(&set.thrusters)
                                .map(|(&x, t)| {
                                    let y = t.saturate(x);
                                    if y != x {
                                        let col = t.wrench_column();
                                        for (i, s) in sat.iter_mut().enumerate() {
                                            *s |= col[i].abs() > 1e-9;
                                        }
                                    }
                                    y
                                })
                                .collect();
                            let w = set.wrench(&DVector::from_vec(limited.clone()));
                            out.wrench_body = set.wrench(&DVector::from_vec(f.clone()));
                            out.achieved_body = w;
                            out.thrust_n = limited;
                            out.saturated = sat;
                        }
                    }
                    (None, Some(w)) => {
                        let w = Vector6::from(*w);
                        allocate(self.thrusters.as_ref(), &w, &mut out);
                    }
                    (None, None) => {}
                }
                out
            }
            Law::Closed {
                autopilot,
                mode,
                path,
            } => {
                let Some(m) = self.held.measurement(*mode) else {
                    // Waiting for the first reading of a channel: no command yet.
                    return out;
                };
                let cmd = autopilot.step_path(t_s, &m, path);
                if let Some(f) = cmd.fault {
                    self.fault = Some(format!("controller fault at t = {t_s:.2} s: {f}"));
                    return zero(self.thrusters.as_ref(), &self.fault);
                }
                let estimate = m.eta.unwrap_or_else(|| {
                    Vector6::new(0.0, 0.0, m.depth_m, m.roll_rad, m.pitch_rad, m.yaw_rad)
                });
                allocate(self.thrusters.as_ref(), &cmd.wrench_body, &mut out);
                autopilot.report_applied(&out.achieved_body);
                for (o, s) in out.saturated.iter_mut().zip(cmd.saturated) {
                    *o |= s;
                }
                out.estimate = estimate;
                out.rate = cmd.rate;
                out
            }
        }
    }
}

fn zero(thrusters: Option<&ThrusterSet>, fault: &Option<String>) -> Actuation {
    Actuation {
        thrust_n: vec![0.0; thrusters.map_or(0, ThrusterSet::len)],
        wrench_body: Vector6::zeros(),
        achieved_body: Vector6::zeros(),
        saturated: [false; 6],
        estimate: Vector6::zeros(),
        rate: Vector6::zeros(),
        fault: fault.clone(),
    }
}

/// Allocates a body wrench to the thrusters (or passes it through an ideal actuator); marks a
/// component saturated when a thruster at its limit serves it.
fn allocate(thrusters: Option<&ThrusterSet>, wrench: &Vector6<f64>, out: &mut Actuation) {
    out.wrench_body = *wrench;
    match thrusters {
        None => {
            out.achieved_body = *wrench;
            out.thrust_n.clear();
        }
        Some(set) => {
            let a = set.allocate(wrench);
            out.achieved_body = a.achieved;
            out.thrust_n = a.thrust_n.iter().copied().collect();
            for (j, &sat) in a.saturated.iter().enumerate() {
                if sat {
                    let col = set.allocation_matrix.column(j);
                    for (i, s) in out.saturated.iter_mut().enumerate() {
                        *s |= col[i].abs() > 1e-9 && wrench[i] != 0.0;
                    }
                }
            }
        }
    }
}

/// A path in SI units, as `shoal_control` wants it.
pub fn reference(axis: Axis, p: &PathSpec) -> Reference {
    let k = p
        .unit()
        .unwrap_or(if axis.is_angle() { Unit::Deg } else { Unit::M })
        .to_si();
    match p {
        PathSpec::Constant { value, .. } => Reference::Constant { value: value * k },
        PathSpec::Sine {
            offset,
            amplitude,
            period_s,
            omega_rad_s,
            phase_deg,
            ..
        } => Reference::Sine {
            offset: offset * k,
            amplitude: amplitude * k,
            period_s: period_s
                .unwrap_or_else(|| std::f64::consts::TAU / omega_rad_s.unwrap_or(1.0)),
            phase_rad: phase_deg.to_radians(),
        },
        PathSpec::Ramp {
            start, rate_per_s, ..
        } => Reference::Ramp {
            value_at_zero: start * k,
            slope_per_s: rate_per_s * k,
        },
        PathSpec::Piecewise { points, .. } => Reference::PiecewiseLinear {
            knots: points.iter().map(|[t, v]| [*t, v * k]).collect(),
        },
    }
}

fn reference_set(spec: &VehicleSpec) -> ReferenceSet {
    let get = |a: Axis| spec.path.get(&a).map(|p| reference(a, p));
    ReferenceSet {
        x: get(Axis::X),
        y: get(Axis::Y),
        z: get(Axis::Z),
        roll: get(Axis::Roll),
        pitch: get(Axis::Pitch),
        yaw: get(Axis::Yaw),
    }
}

/// One row of a vehicle's trajectory, at a tick (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct TraceRow {
    pub t_s: f64,
    /// x_d per axis (0 for untracked axes).
    pub reference: Vector6<f64>,
    pub estimate: Vector6<f64>,
    pub truth: State,
    pub wrench_body: Vector6<f64>,
    pub achieved_body: Vector6<f64>,
    pub thrust_n: Vec<f64>,
}

/// One vehicle in one world, with what is recorded about it.
#[derive(Debug, Clone)]
pub struct Lane {
    pub id: String,
    pub model: String,
    pub controller: ControllerKind,
    /// Index into `spec.vehicles`.
    pub vehicle: usize,
    index: VehicleIndex,
    pub tracked: Vec<Axis>,
    path: ReferenceSet,
    metrics: [MetricsAccumulator; 6],
    pub failsafe: Option<FailsafeReport>,
    pub trace: Vec<TraceRow>,
    last: Option<Actuation>,
}

#[derive(Debug)]
struct World {
    tank: Tank,
    lanes: Vec<Lane>,
}

/// A scenario being run. See the module docs.
#[derive(Debug)]
pub struct Run {
    pub scenario: String,
    pub seed: u64,
    pub period_s: f64,
    pub n_ticks: u64,
    tick: u64,
    worlds: Vec<World>,
    controllers: Option<Vec<VehicleController>>,
    collisions: Vec<CollisionReport>,
    missed_deadlines: u64,
    record_trace: bool,
}

/// The sensor seed of vehicle `i` of the file: the same in every world.
fn vehicle_seed(seed: u64, i: usize) -> u64 {
    // SplitMix64 of (seed, i): decorrelated streams for neighbouring seeds and vehicles.
    let mut z = seed ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Run {
    /// Builds every world of `scenario`; `seed` overrides the file's.
    pub fn new(scenario: &Scenario, seed: Option<u64>) -> Result<Self, ScenarioError> {
        let spec = &scenario.spec;
        let seed = seed.unwrap_or(spec.seed);
        let invalid = |field: String, message: String| ScenarioError::Invalid {
            file: scenario.file.clone(),
            line: None,
            field,
            message,
        };
        let mut worlds = Vec::new();
        let mut controllers = Vec::new();
        for &controller in &spec.controllers {
            let mut tank =
                Tank::new(spec.tank).map_err(|e| invalid("tank".into(), e.to_string()))?;
            let mut lanes = Vec::new();
            for (i, (v, params)) in spec.vehicles.iter().zip(&scenario.models).enumerate() {
                let id = scenario.vehicle_id(i, controller);
                let vehicle = Vehicle::new(params.clone());
                let [x, y, z] = v.initial.position_m;
                let [r, p, w] = v.initial.attitude_deg.map(f64::to_radians);
                let mut ts = shoal_tank::VehicleSpec::new(
                    id.clone(),
                    vehicle.clone(),
                    Vector6::new(x, y, z, r, p, w),
                );
                ts.actuator = v.actuator;
                ts.sensors = if v.ideal_sensors {
                    SensorConfig::ideal()
                } else {
                    v.sensors
                };
                ts.seed = vehicle_seed(seed, i);
                ts.disturbances = v.disturbances.clone();
                let index = tank
                    .add_vehicle(ts)
                    .map_err(|e| invalid(format!("vehicles[{i}].initial"), e.to_string()))?;
                let ctl = VehicleController::new(
                    id.clone(),
                    controller,
                    v,
                    &vehicle,
                    spec.control_period_s,
                )
                .map_err(|m| invalid(format!("vehicles[{i}]"), m))?;
                let tracked: Vec<Axis> = if controller == ControllerKind::OpenLoop {
                    Vec::new()
                } else {
                    v.path.keys().copied().collect()
                };
                lanes.push(Lane {
                    id,
                    model: params.id.clone(),
                    controller,
                    vehicle: i,
                    index,
                    tracked,
                    path: reference_set(v),
                    metrics: std::array::from_fn(|k| MetricsAccumulator::new(k >= 3)),
                    failsafe: None,
                    trace: Vec::new(),
                    last: None,
                });
                controllers.push(ctl);
            }
            worlds.push(World { tank, lanes });
        }
        let n_ticks = (spec.duration_s / spec.control_period_s).round() as u64;
        Ok(Self {
            scenario: spec.name.clone(),
            seed,
            period_s: spec.control_period_s,
            n_ticks,
            tick: 0,
            worlds,
            controllers: Some(controllers),
            collisions: Vec::new(),
            missed_deadlines: 0,
            record_trace: true,
        })
    }

    /// Whether to keep every tick's [`TraceRow`] (on by default; off saves memory in long tests).
    pub fn with_trace(mut self, on: bool) -> Self {
        self.record_trace = on;
        self
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.period_s
    }

    pub fn is_done(&self) -> bool {
        self.tick >= self.n_ticks
    }

    /// Every vehicle of every world, in a fixed order (world by world, file order inside).
    pub fn lanes(&self) -> impl Iterator<Item = &Lane> {
        self.worlds.iter().flat_map(|w| w.lanes.iter())
    }

    /// The controllers, for a transport that runs them elsewhere; [`Run::step`] then cannot be
    /// used.
    pub fn take_controllers(&mut self) -> Option<Vec<VehicleController>> {
        self.controllers.take()
    }

    /// Step 1 of a tick: every vehicle's sensor sample at t_k, in [`Run::lanes`] order.
    pub fn sense(&mut self) -> Vec<Option<SensorSample>> {
        let mut out = Vec::new();
        for w in &mut self.worlds {
            for lane in &w.lanes {
                out.push(w.tank.sense(lane.index));
            }
        }
        out
    }

    /// Step 3 of a tick: applies one actuation per lane (`None`: it missed its deadline, the
    /// previous command is held), records metrics and trace, and steps physics to t_{k+1}.
    pub fn actuate(&mut self, actuations: Vec<Option<Actuation>>) -> Result<(), ScenarioError> {
        let t = self.time_s();
        let period = self.period_s;
        let mut it = actuations.into_iter();
        for w in &mut self.worlds {
            for lane in &mut w.lanes {
                let a = match it.next().flatten() {
                    Some(a) => a,
                    None => {
                        self.missed_deadlines += 1;
                        match &lane.last {
                            Some(a) => a.clone(),
                            None => continue,
                        }
                    }
                };
                let run_err = |e: shoal_tank::TankError| ScenarioError::Run {
                    scenario: self.scenario.clone(),
                    t_s: t,
                    message: e.to_string(),
                };
                if a.thrust_n.is_empty() {
                    w.tank
                        .set_wrench(lane.index, a.achieved_body)
                        .map_err(run_err)?;
                } else {
                    w.tank
                        .set_thrust(lane.index, &a.thrust_n)
                        .map_err(run_err)?;
                }
                if let (Some(reason), None) = (&a.fault, &lane.failsafe) {
                    lane.failsafe = Some(FailsafeReport {
                        t_s: t,
                        reason: format!("{reason}; thrusters off (surface on buoyancy)"),
                    });
                }
                let truth = w.tank.true_state(lane.index);
                let targets = lane.path.sample(t);
                for &axis in &lane.tracked {
                    let i = axis.index();
                    let x_d = targets.axes[i].value;
                    let e = if axis.is_angle() {
                        angle_error(x_d, truth.eta[i])
                    } else {
                        x_d - truth.eta[i]
                    };
                    lane.metrics[i].record(period, e, a.wrench_body[i], a.saturated[i]);
                }
                if self.record_trace {
                    lane.trace.push(TraceRow {
                        t_s: t,
                        reference: targets.values(),
                        estimate: a.estimate,
                        truth,
                        wrench_body: a.wrench_body,
                        achieved_body: a.achieved_body,
                        thrust_n: a.thrust_n.clone(),
                    });
                }
                lane.last = Some(a);
            }
            w.tank.step(period).map_err(|e| ScenarioError::Run {
                scenario: self.scenario.clone(),
                t_s: t,
                message: e.to_string(),
            })?;
            for c in w.tank.drain_collisions() {
                self.collisions.push(CollisionReport {
                    t_s: c.t_s,
                    a: c.a,
                    b: c.b,
                    impulse: c.impulse_n_s,
                });
            }
        }
        self.tick += 1;
        Ok(())
    }

    /// One whole tick in-process (the direct transport). Returns whether the run goes on.
    pub fn step(&mut self) -> Result<bool, ScenarioError> {
        if self.is_done() {
            return Ok(false);
        }
        let t = self.time_s();
        let samples = self.sense();
        let Some(controllers) = self.controllers.as_mut() else {
            return Err(ScenarioError::Run {
                scenario: self.scenario.clone(),
                t_s: t,
                message: "the controllers were taken by another transport".into(),
            });
        };
        let actuations = controllers
            .iter_mut()
            .zip(&samples)
            .map(|(c, s)| Some(c.step(t, s.as_ref())))
            .collect();
        self.actuate(actuations)?;
        Ok(!self.is_done())
    }

    /// Runs to the end, calling `progress(tick, n_ticks)` after every tick.
    pub fn run_to_end(&mut self, mut progress: impl FnMut(u64, u64)) -> Result<(), ScenarioError> {
        while self.step()? {
            progress(self.tick, self.n_ticks);
        }
        progress(self.tick, self.n_ticks);
        Ok(())
    }

    /// The summary so far; `wall_time_s` is measured by the caller.
    pub fn summary(&self, transport: Transport, wall_time_s: f64) -> RunSummary {
        let sim = self.time_s();
        let vehicles = self
            .lanes()
            .map(|lane| VehicleSummary {
                id: lane.id.clone(),
                model: lane.model.clone(),
                controller: lane.controller,
                completed: self.is_done() && lane.failsafe.is_none(),
                failsafe: lane.failsafe.clone(),
                axes: lane
                    .tracked
                    .iter()
                    .map(|&axis| {
                        let s = lane.metrics[axis.index()].summary();
                        let k = axis.to_report(1.0);
                        (
                            axis,
                            AxisMetrics {
                                rmse: s.rmse * k,
                                iae: s.iae * k,
                                max_abs: s.max_abs_error * k,
                                effort: s.effort,
                                chattering: s.chattering,
                                saturated_s: s.saturated_s,
                                unit: axis.report_unit(),
                            },
                        )
                    })
                    .collect(),
            })
            .collect();
        RunSummary {
            scenario: self.scenario.clone(),
            transport,
            sim_time_s: sim,
            wall_time_s,
            realtime_factor: if wall_time_s > 0.0 {
                sim / wall_time_s
            } else {
                0.0
            },
            ticks: self.tick,
            missed_deadlines: self.missed_deadlines,
            collisions: self.collisions.clone(),
            vehicles,
            seed: self.seed,
        }
    }
}

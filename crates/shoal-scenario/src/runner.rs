//! The lockstep runner: a sans-I/O [`Run`] value, stepped one control tick at a time.
//!
//! At tick k (t_k = k·T, T the control period) a run
//!
//! 1. samples every vehicle's sensors ([`Run::sense`]: one wire [`SensorSample`] per lane),
//! 2. gives each sample to that lane's agent, which answers with a [`ThrustCommand`] and its
//!    [`ControlReport`],
//! 3. applies the commands ([`Run::actuate`]): thrusts or ideal wrenches are set, metrics and
//!    the trace are recorded, and every tank steps its physics to t_{k+1} (substeps inside).
//!
//! The agents are `shoal_agent::Agent`s, the core a vehicle runs, built by
//! [`Scenario::agent_setup`] and assigned [`Scenario::path_assignment`] at t = 0. In the direct
//! transport ([`Run::new`], [`Run::step`]) they live in this value and are called in-process;
//! a transport that moves samples and commands over the network ([`Run::world`]) calls
//! [`Run::sense`] and [`Run::actuate`] itself, with the same agents elsewhere. Both give the
//! commands to [`Run::actuate`] in the same form, so the two transports are identical by
//! construction. A command that did not arrive is passed as `None`: the previous one is held
//! and a missed deadline counted.
//!
//! Each controller of the scenario runs in its own world (a [`Tank`] holding every vehicle of
//! the file), all worlds alike: the same start, disturbances and sensor seeds.

use nalgebra::Vector6;
use shoal_agent::{Agent, Output};
use shoal_control::ReferenceSet;
use shoal_control::metrics::AxisMetrics as MetricsAccumulator;
use shoal_control::reference::angle_error;
use shoal_dynamics::{Actuator, State};
use shoal_msgs::{
    Actuation, ControlReport, Envelope, NodeId, SensorSample, Sequencer, ThrustCommand,
};
use shoal_tank::{SensorConfig, Tank, VehicleIndex};

use crate::agents::{Lane, reference_set};
use crate::error::ScenarioError;
use crate::load::Scenario;
use crate::spec::{Axis, Controller, report_unit, to_report};
use crate::summary::{
    AxisMetrics, CollisionReport, FailsafeReport, RunSummary, Transport, VehicleSummary,
};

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

/// One lane in its world, with what is recorded about it.
#[derive(Debug, Clone)]
pub struct LaneRecord {
    pub lane: Lane,
    pub model: String,
    index: VehicleIndex,
    /// Thrusters of the vehicle, `None` for an ideal wrench actuator.
    thrusters: Option<usize>,
    pub tracked: Vec<Axis>,
    path: ReferenceSet,
    metrics: [MetricsAccumulator; 6],
    pub failsafe: Option<FailsafeReport>,
    pub trace: Vec<TraceRow>,
    last: Option<Output>,
    variant: Option<String>,
    /// Sensor latency in tank substeps, and the sample taken that long before the next tick.
    latency_substeps: u64,
    pending_sample: Option<SensorSample>,
    /// Computation delay in ticks, and the commands waiting to act.
    compute_delay: usize,
    queue: std::collections::VecDeque<Output>,
}

impl LaneRecord {
    pub fn id(&self) -> &str {
        self.lane.id.as_str()
    }

    pub fn controller(&self) -> Controller {
        self.lane.controller
    }

    /// The variant's name, `None` for a plain controller's lane.
    pub fn variant(&self) -> Option<&str> {
        self.variant.as_deref()
    }

    /// What reports call the lane: the controller's label or the variant's name.
    pub fn label(&self) -> &str {
        self.variant
            .as_deref()
            .unwrap_or(self.lane.controller.label())
    }

    /// Index into `spec.vehicles`.
    pub fn vehicle(&self) -> usize {
        self.lane.vehicle
    }

    /// What the tank applies and records for a command: the thrusts (or wrench) of the command,
    /// the law's side of it from the report. A command that does not fit the vehicle's
    /// actuator is refused (`None`: a missed deadline).
    fn output(&self, command: ThrustCommand, report: Option<ControlReport>) -> Option<Output> {
        let (thrust_n, wrench) = match command.actuation {
            Actuation::ThrustN(f) => {
                if self.thrusters != Some(f.len()) {
                    tracing::warn!(
                        "{}: {} thrusts for {:?} thrusters",
                        self.id(),
                        f.len(),
                        self.thrusters
                    );
                    return None;
                }
                (f, None)
            }
            Actuation::Wrench(w) => {
                if self.thrusters.is_some() {
                    tracing::warn!("{}: a wrench for a thruster vehicle", self.id());
                    return None;
                }
                let [x, y, z] = w.force_body_n;
                let [k, m, n] = w.torque_body_n_m;
                (Vec::new(), Some(Vector6::new(x, y, z, k, m, n)))
            }
        };
        let v = |a: [f64; 6]| Vector6::from(a);
        Some(match report {
            Some(r) => Output {
                thrust_n,
                wrench_body: v(r.wrench_body),
                achieved_body: wrench.unwrap_or(v(r.achieved_body)),
                saturated: r.saturated,
                estimate: v(r.estimate),
                rate: v(r.rate),
                fault: r.fault,
            },
            // A client without reports: what it commanded is all the tank knows.
            None => Output {
                thrust_n,
                wrench_body: wrench.unwrap_or_else(Vector6::zeros),
                achieved_body: wrench.unwrap_or_else(Vector6::zeros),
                saturated: [false; 6],
                estimate: Vector6::zeros(),
                rate: Vector6::zeros(),
                fault: None,
            },
        })
    }
}

#[derive(Debug)]
struct World {
    tank: Tank,
    lanes: Vec<LaneRecord>,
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
    /// The direct transport's agents, in [`Run::lanes`] order; empty for [`Run::world`].
    agents: Vec<Agent>,
    collisions: Vec<CollisionReport>,
    missed_deadlines: u64,
    record_trace: bool,
}

/// The sensor seed of vehicle `i` of the file: the same in every world.
/// A command and when it came, s after t_k ([`Run::actuate_timed`]).
pub type TimedCommand = (f64, (ThrustCommand, Option<ControlReport>));

/// Sets a lane's command in its tank: a wrench on an ideal actuator, else the thrusts.
fn apply(tank: &mut Tank, lane: &LaneRecord, a: &Output) -> Result<(), shoal_tank::TankError> {
    if lane.thrusters.is_none() {
        tank.set_wrench(lane.index, a.achieved_body)
    } else {
        tank.set_thrust(lane.index, &a.thrust_n)
    }
}

fn vehicle_seed(seed: u64, i: usize) -> u64 {
    // SplitMix64 of (seed, i): decorrelated streams for neighbouring seeds and vehicles.
    let mut z = seed ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Run {
    /// The direct transport: every world of `scenario` and every lane's agent in this value,
    /// each agent assigned its path at t = 0. `seed` overrides the file's.
    pub fn new(scenario: &Scenario, seed: Option<u64>) -> Result<Self, ScenarioError> {
        let mut run = Self::world(scenario, seed)?;
        let mut shore = Sequencer::new(NodeId::shore());
        for record in run.worlds.iter().flat_map(|w| &w.lanes) {
            let lane = &record.lane;
            let mut agent =
                scenario
                    .agent_setup(lane)?
                    .agent(0.0)
                    .map_err(|e| ScenarioError::Invalid {
                        file: scenario.file.clone(),
                        line: None,
                        field: format!("vehicles[{}]", lane.vehicle),
                        message: e.to_string(),
                    })?;
            if let Some(body) = scenario.path_assignment(lane) {
                let env = Envelope {
                    header: shore.next(0.0),
                    body,
                };
                let ack = agent.on_path(Ok(env), 0.0);
                if !ack.accepted {
                    return Err(ScenarioError::Invalid {
                        file: scenario.file.clone(),
                        line: None,
                        field: format!("vehicles[{}].path", lane.vehicle),
                        message: format!(
                            "agent `{}` refused its path ({:?}): {}",
                            lane.id, ack.reason, ack.detail
                        ),
                    });
                }
            }
            run.agents.push(agent);
        }
        Ok(run)
    }

    /// Every world of `scenario`, without agents: for a transport whose agents run elsewhere
    /// (see the module docs). `seed` overrides the file's.
    pub fn world(scenario: &Scenario, seed: Option<u64>) -> Result<Self, ScenarioError> {
        let spec = &scenario.spec;
        let seed = seed.unwrap_or(spec.seed);
        let invalid = |field: String, message: String| ScenarioError::Invalid {
            file: scenario.file.clone(),
            line: None,
            field,
            message,
        };
        let lanes = scenario.lanes()?;
        let mut worlds = Vec::new();
        for (controller, variant) in scenario.worlds() {
            let mut tank =
                Tank::new(spec.tank).map_err(|e| invalid("tank".into(), e.to_string()))?;
            let mut records = Vec::new();
            for lane in
                (lanes.iter()).filter(|l| l.controller == controller && l.variant == variant)
            {
                let i = lane.vehicle;
                let (v, params) = (&spec.vehicles[i], &scenario.models[i]);
                let [x, y, z] = v.initial.position_m;
                let [r, p, w] = v.initial.attitude_deg.map(f64::to_radians);
                let mut ts = shoal_tank::VehicleSpec::new(
                    lane.id.to_string(),
                    shoal_dynamics::Vehicle::new(params.clone()),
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
                let tracked: Vec<Axis> = if controller == Controller::OpenLoop {
                    Vec::new()
                } else {
                    v.path.keys().copied().collect()
                };
                records.push(LaneRecord {
                    lane: lane.clone(),
                    model: params.id.clone(),
                    index,
                    thrusters: match v.actuator {
                        Actuator::Thrusters => Some(params.thrusters.len()),
                        Actuator::IdealWrench => None,
                    },
                    tracked,
                    path: reference_set(v),
                    metrics: std::array::from_fn(|k| MetricsAccumulator::new(k >= 3)),
                    failsafe: None,
                    trace: Vec::new(),
                    last: None,
                    variant: variant.map(|i| spec.variants[i].name.clone()),
                    latency_substeps: {
                        let d = scenario.lane_delays(lane);
                        (d.sensor_latency_s / spec.tank.substep_s).round() as u64
                    },
                    pending_sample: None,
                    compute_delay: scenario.lane_delays(lane).compute_delay_periods as usize,
                    queue: std::collections::VecDeque::new(),
                });
            }
            worlds.push(World {
                tank,
                lanes: records,
            });
        }
        let n_ticks = (spec.duration_s / spec.control_period_s).round() as u64;
        Ok(Self {
            scenario: spec.name.clone(),
            seed,
            period_s: spec.control_period_s,
            n_ticks,
            tick: 0,
            worlds,
            agents: Vec::new(),
            collisions: Vec::new(),
            missed_deadlines: 0,
            record_trace: true,
        })
    }

    /// Ticks of `tick_s` instead of the scenario's control period, for the same duration: a
    /// tank whose vehicles run their own loops (MAVLink vehicles at their autopilot's pace).
    pub fn with_tick_s(mut self, tick_s: f64) -> Self {
        let duration_s = self.n_ticks as f64 * self.period_s;
        self.period_s = tick_s;
        self.n_ticks = (duration_s / tick_s).round() as u64;
        self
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

    /// Every lane of every world, in a fixed order (world by world, file order inside; the
    /// order of [`Scenario::lanes`]).
    pub fn lanes(&self) -> impl Iterator<Item = &LaneRecord> {
        self.worlds.iter().flat_map(|w| w.lanes.iter())
    }

    /// Step 1 of a tick: every lane's sensor sample at t_k, in [`Run::lanes`] order, stamped
    /// with tick k and t_k (every reading `None` when no sensor had a new one).
    pub fn sense(&mut self) -> Vec<SensorSample> {
        let (k, t) = (self.tick, self.time_s());
        let mut out = Vec::new();
        for w in &mut self.worlds {
            for lane in &mut w.lanes {
                // A late sensor: what the tank read `latency` before this tick (see actuate).
                let s = match lane.pending_sample.take() {
                    Some(s) => s,
                    None => w
                        .tank
                        .sense(lane.index, k, t)
                        .unwrap_or_else(|| SensorSample::empty(k, t)),
                };
                out.push(s);
            }
        }
        out
    }

    /// Step 3 of a tick: one command (with its control report) per lane, `None` when it
    /// missed its deadline (the previous command is held); records metrics and trace, and
    /// steps physics to t_{k+1}.
    pub fn actuate(
        &mut self,
        commands: Vec<Option<(ThrustCommand, Option<ControlReport>)>>,
    ) -> Result<(), ScenarioError> {
        self.actuate_timed(
            commands
                .into_iter()
                .map(|c| c.map(|c| (0.0, c)).into_iter().collect())
                .collect(),
        )
    }

    /// [`Run::actuate`] with every command of the period and when it came, s after t_k (a
    /// real-time tank: commands act from when they arrive, to the substep, as a vehicle's
    /// autopilot applies them; before the first, the previous one holds). The newest is the
    /// lane's command of the tick (metrics, trace, what holds after); an empty list is a missed
    /// deadline. With a computation delay, the newest acts from t_k as in [`Run::actuate`].
    pub fn actuate_timed(&mut self, commands: Vec<Vec<TimedCommand>>) -> Result<(), ScenarioError> {
        let t = self.time_s();
        let period = self.period_s;
        let mut it = commands.into_iter();
        for w in &mut self.worlds {
            let n = (period / w.tank.config().substep_s).round() as u64;
            // (substep, lane, output): thrust switches inside the period.
            let mut switches: Vec<(u64, usize, Output)> = Vec::new();
            for (li, lane) in w.lanes.iter_mut().enumerate() {
                let mut timed: Vec<(f64, Output)> = (it.next().unwrap_or_default().into_iter())
                    .filter_map(|(at, (c, r))| lane.output(c, r).map(|o| (at, o)))
                    .collect();
                let given = timed.pop();
                if lane.compute_delay == 0
                    && let Some((at, a)) = &given
                {
                    let substep = |at: f64| {
                        let s = (at / w.tank.config().substep_s).round();
                        if s.is_finite() && s > 0.0 {
                            (s as u64).min(n.saturating_sub(1))
                        } else {
                            0
                        }
                    };
                    for (at, o) in timed.drain(..) {
                        switches.push((substep(at), li, o));
                    }
                    switches.push((substep(*at), li, a.clone()));
                }
                let given = given.map(|(_, a)| a);
                let a = match given {
                    Some(a) => {
                        // Computation delay: the command acts `compute_delay` ticks later;
                        // until the first one does, the thrusters are off.
                        let a = if lane.compute_delay == 0 {
                            a
                        } else {
                            let idle = Output {
                                thrust_n: vec![0.0; a.thrust_n.len()],
                                wrench_body: Vector6::zeros(),
                                achieved_body: Vector6::zeros(),
                                saturated: [false; 6],
                                ..a.clone()
                            };
                            lane.queue.push_back(a);
                            if lane.queue.len() > lane.compute_delay {
                                lane.queue.pop_front().unwrap_or(idle)
                            } else {
                                idle
                            }
                        };
                        let run_err = |e: shoal_tank::TankError| ScenarioError::Run {
                            scenario: self.scenario.clone(),
                            t_s: t,
                            message: e.to_string(),
                        };
                        if lane.compute_delay != 0 {
                            apply(&mut w.tank, lane, &a).map_err(run_err)?;
                        }
                        a
                    }
                    // No command: the tank holds the last one until its command watchdog
                    // zeroes it (`command_timeout_s`); the metrics see what it applies.
                    None => {
                        self.missed_deadlines += 1;
                        match (&lane.last, w.tank.watchdog_since_s(lane.index)) {
                            (None, _) => continue,
                            (Some(last), None) => last.clone(),
                            (Some(last), Some(_)) => Output {
                                thrust_n: vec![0.0; last.thrust_n.len()],
                                wrench_body: Vector6::zeros(),
                                achieved_body: Vector6::zeros(),
                                saturated: [false; 6],
                                ..last.clone()
                            },
                        }
                    }
                };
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
            let run_err = |e: shoal_tank::TankError| ScenarioError::Run {
                scenario: self.scenario.clone(),
                t_s: t,
                message: e.to_string(),
            };
            // Physics to t_{k+1}, stopping where a late sensor reads (latency before it) and
            // where a command comes in (in arrival order; at substep 0: from t_k).
            let mut stops: Vec<u64> = (w.lanes.iter())
                .map(|l| l.latency_substeps)
                .filter(|&l| l > 0 && l < n)
                .map(|l| n - l)
                .chain(switches.iter().map(|s| s.0))
                .collect();
            stops.sort_unstable();
            stops.dedup();
            switches.sort_by_key(|s| s.0); // stable: arrival order within a substep
            let mut switches = switches.into_iter().peekable();
            let mut done = 0;
            let (k1, t1) = (self.tick + 1, t + period);
            for stop in stops {
                if stop > done {
                    w.tank.step_substeps(stop - done).map_err(run_err)?;
                    done = stop;
                }
                while let Some((_, li, o)) = switches.next_if(|s| s.0 <= stop) {
                    apply(&mut w.tank, &w.lanes[li], &o).map_err(run_err)?;
                }
                for lane in (w.lanes.iter_mut()).filter(|x| {
                    x.latency_substeps > 0
                        && x.latency_substeps < n
                        && n - x.latency_substeps == stop
                }) {
                    let s = w.tank.sense(lane.index, k1, t1);
                    lane.pending_sample = Some(s.unwrap_or_else(|| SensorSample::empty(k1, t1)));
                }
            }
            if done == 0 {
                w.tank.step(period).map_err(run_err)?;
            } else if n > done {
                w.tank.step_substeps(n - done).map_err(run_err)?;
            }
            let timeout_s = w.tank.config().command_timeout_s;
            for lane in &mut w.lanes {
                if let (Some(since), None) = (w.tank.watchdog_since_s(lane.index), &lane.failsafe) {
                    tracing::warn!(
                        "{}: no command for {timeout_s} s: thrust zeroed by the command watchdog at t = {since:.2} s",
                        lane.id()
                    );
                    lane.failsafe = Some(FailsafeReport {
                        t_s: since,
                        reason: format!(
                            "no command for {timeout_s} s: thrusters off (the tank's command watchdog)"
                        ),
                    });
                }
            }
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
        if self.agents.is_empty() {
            return Err(ScenarioError::Run {
                scenario: self.scenario.clone(),
                t_s: self.time_s(),
                message: "this run has no agents of its own (built by Run::world)".into(),
            });
        }
        let samples = self.sense();
        let commands = self
            .agents
            .iter_mut()
            .zip(&samples)
            .map(|(agent, s)| {
                // As the agent's Zenoh shell does in lockstep: the sample, then one control
                // step for its tick.
                agent.on_sample(s, s.t_s);
                let step = agent.control(s.tick, s.t_s);
                Some((step.command, Some(step.output.report())))
            })
            .collect();
        self.actuate(commands)?;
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
                id: lane.id().to_owned(),
                model: lane.model.clone(),
                controller: lane.controller(),
                variant: lane.variant().map(str::to_owned),
                completed: self.is_done() && lane.failsafe.is_none(),
                failsafe: lane.failsafe.clone(),
                axes: lane
                    .tracked
                    .iter()
                    .map(|&axis| {
                        let s = lane.metrics[axis.index()].summary();
                        let k = to_report(axis, 1.0);
                        (
                            axis,
                            AxisMetrics {
                                rmse: s.rmse * k,
                                iae: s.iae * k,
                                max_abs: s.max_abs_error * k,
                                effort: s.effort,
                                chattering: s.chattering,
                                saturated_s: s.saturated_s,
                                unit: report_unit(axis),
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

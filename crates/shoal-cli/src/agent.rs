//! `shoal agent --vehicle ID --config FILE [--zenoh-config FILE]`: the vehicle process.
//!
//! The agent file (TOML, strict: unknown keys are errors that name the file, line and field)
//! says which fleet the vehicle is in, how its loop is clocked, which hardware it drives and
//! where its vehicle setup is: the `[[vehicles]]` entry of a scenario file, the same one
//! `shoal run` builds its controllers from, so that a vehicle behaves alike in-process and as a
//! process of its own. `--vehicle` names the vehicle as the scenario's lanes do
//! (`<vehicle id>-<controller>` when the scenario runs several controllers, e.g.
//! `lirmia-gsta`; the plain vehicle id otherwise). See `deploy/agents/` for examples.
//!
//! The agent answers path assignments (`shoal/<fleet>/<vehicle>/path`) and operator commands,
//! publishes state, telemetry and failsafe transitions, and holds a liveliness token until it
//! stops (Ctrl-C or SIGTERM).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::Args;
use serde::Deserialize;
use shoal_agent::{Agent, ControlStack, FailsafeConfig, MissionConfig, Node, NodeConfig, Timing};
use shoal_control::{Autopilot, AutopilotConfig, WrenchLimitSource};
use shoal_dynamics::{ThrusterSet, Vehicle};
use shoal_link::TankLink;
use shoal_link::session::{self, CLOSE_TIMEOUT, OPEN_TIMEOUT};
use shoal_msgs::{Axis as WireAxis, FleetId, Freshness, PathAxes, Reference as WireRef, VehicleId};
use shoal_scenario::spec::{Axis, ControllerKind};
use shoal_scenario::{Scenario, runner};
use shoal_tank::Actuator;

use crate::CommandResult;

#[derive(Debug, Args)]
pub struct AgentArgs {
    /// The vehicle this process is (a lane id of the agent file's scenario, e.g. lirmia-gsta)
    #[arg(long, value_name = "ID")]
    pub vehicle: String,
    /// The agent file (TOML), e.g. deploy/agents/yaw-sine.toml
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// A Zenoh configuration (JSON5, e.g. deploy/zenoh/agent-client.json5); default: a client
    /// of the router at tcp/127.0.0.1:7447
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
}

/// Which drivers the agent uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HardwareKind {
    /// The tank world over Zenoh (`shoal tank`): samples in, thrust out.
    Tank,
}

fn default_state_period() -> f64 {
    0.2
}
fn default_telemetry_period() -> f64 {
    1.0
}

/// The agent file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentFile {
    /// The fleet (second chunk of every key).
    pub fleet: String,
    /// The scenario file whose `[[vehicles]]` entry sets up this vehicle (relative to the agent
    /// file).
    pub scenario: PathBuf,
    /// `lockstep` (the tank's samples clock the loop) or `real-time` (the agent's timer).
    pub timing: Timing,
    pub hardware: HardwareKind,
    /// How often `state` is published, s.
    #[serde(default = "default_state_period")]
    pub state_period_s: f64,
    /// How often `telemetry` is published, s.
    #[serde(default = "default_telemetry_period")]
    pub telemetry_period_s: f64,
    /// How fresh requests must be (default ±5 s of the fleet clock).
    #[serde(default)]
    pub freshness: Option<Freshness>,
    #[serde(default)]
    pub failsafe: FailsafeConfig,
    #[serde(default)]
    pub mission: MissionConfig,
}

impl AgentFile {
    /// Reads and checks an agent file; errors name the file, line and field.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("agent file `{}`: {e}", path.display()))?;
        let mut f: AgentFile =
            toml::from_str(&text).map_err(|e| format!("agent file `{}`: {e}", path.display()))?;
        let fields = shoal_toml::FieldMap::new(&text);
        let bad = |field: &str, problem: String| {
            let line = shoal_toml::line_of(&fields, &text, field)
                .map(|l| format!(", line {l}"))
                .unwrap_or_default();
            format!(
                "agent file `{}`{line}: field `{field}`: {problem}",
                path.display()
            )
        };
        FleetId::new(f.fleet.clone()).map_err(|e| bad("fleet", e.to_string()))?;
        for (field, v) in [
            ("state_period_s", f.state_period_s),
            ("telemetry_period_s", f.telemetry_period_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, format!("must be a finite number >= 0, got {v}")));
            }
        }
        f.failsafe
            .validate()
            .map_err(|e| bad("failsafe", e.to_string()))?;
        f.mission
            .validate()
            .map_err(|e| bad("mission", e.to_string()))?;
        if f.scenario.is_relative() {
            f.scenario = path.parent().unwrap_or(Path::new(".")).join(&f.scenario);
        }
        Ok(f)
    }
}

/// One vehicle of a scenario as an agent runs it: which entry, which controller.
#[derive(Debug, Clone)]
pub struct Lane {
    pub id: VehicleId,
    /// Index into `spec.vehicles`.
    pub vehicle: usize,
    pub controller: ControllerKind,
}

/// Every lane of a scenario, in the runner's order (controller by controller, file order
/// inside).
pub fn lanes(scenario: &Scenario) -> Result<Vec<Lane>, String> {
    let mut out = Vec::new();
    for &controller in &scenario.spec.controllers {
        for vehicle in 0..scenario.spec.vehicles.len() {
            let id = scenario.vehicle_id(vehicle, controller);
            let id = VehicleId::new(id.clone()).map_err(|e| {
                format!("scenario vehicle `{id}` cannot be a Zenoh vehicle id: {e}")
            })?;
            out.push(Lane {
                id,
                vehicle,
                controller,
            });
        }
    }
    Ok(out)
}

/// The control stack of a lane, built exactly as the direct runner builds its controller
/// (`shoal_scenario::runner::VehicleController`); the zenoh-transport test checks the two stay
/// alike.
pub fn stack_for(scenario: &Scenario, lane: &Lane) -> Result<ControlStack, String> {
    let spec = &scenario.spec;
    let v = &spec.vehicles[lane.vehicle];
    let vehicle = Vehicle::new(scenario.models[lane.vehicle].clone());
    let thrusters = match v.actuator {
        Actuator::Thrusters => Some(ThrusterSet::from_params(&vehicle.params.thrusters)),
        Actuator::IdealWrench => None,
    };
    let controller = match lane.controller {
        ControllerKind::Gsta => shoal_control::ControllerKind::Gsta,
        ControllerKind::Bbsc => shoal_control::ControllerKind::Bbsc,
        ControllerKind::Pid => shoal_control::ControllerKind::Pid,
        ControllerKind::OpenLoop => {
            return Err(format!(
                "vehicle `{}` runs open loop: an open-loop thrust programme has no agent; use --transport direct",
                lane.id
            ));
        }
    };
    let mode = shoal_scenario::validate::mode("path", v).map_err(|p| p.message)?;
    let o = &v.autopilot;
    let config = AutopilotConfig {
        controller,
        mode,
        period_s: spec.control_period_s,
        gains: shoal_scenario::gains::resolve(&v.gains),
        discretization: o.discretization.unwrap_or_default(),
        inertia: o.inertia.unwrap_or_default(),
        model_terms: o.model_terms,
        wrench_limits: match v.actuator {
            Actuator::Thrusters => WrenchLimitSource::Thrusters,
            Actuator::IdealWrench => WrenchLimitSource::None,
        },
        estimator: o.estimator.unwrap_or_default(),
        pid: o.pid.unwrap_or_default(),
    };
    let autopilot = Autopilot::new(config, &vehicle).map_err(|e| e.to_string())?;
    Ok(ControlStack::new(autopilot, thrusters))
}

fn wire_axis(a: Axis) -> WireAxis {
    match a {
        Axis::X => WireAxis::X,
        Axis::Y => WireAxis::Y,
        Axis::Z => WireAxis::Z,
        Axis::Roll => WireAxis::Roll,
        Axis::Pitch => WireAxis::Pitch,
        Axis::Yaw => WireAxis::Yaw,
    }
}

/// The wire form of a controller reference (the same numbers: the agent converts it back
/// bit for bit).
pub fn wire_reference(r: &shoal_control::Reference) -> Result<WireRef, String> {
    use shoal_control::Reference as R;
    Ok(match r {
        R::Constant { value } => WireRef::Constant { value: *value },
        R::Ramp {
            value_at_zero,
            slope_per_s,
        } => WireRef::Ramp {
            value_at_zero: *value_at_zero,
            slope_per_s: *slope_per_s,
        },
        R::Sine {
            offset,
            amplitude,
            period_s,
            phase_rad,
        } => WireRef::Sine {
            offset: *offset,
            amplitude: *amplitude,
            period_s: *period_s,
            phase_rad: *phase_rad,
        },
        R::PiecewiseLinear { knots } => WireRef::PiecewiseLinear {
            knots: knots.clone(),
        },
        R::Spline(_) => return Err("spline paths are not sent from scenarios".into()),
    })
}

/// A lane's scenario path as wire axes (SI units).
pub fn wire_path(scenario: &Scenario, lane: &Lane) -> Result<PathAxes, String> {
    let v = &scenario.spec.vehicles[lane.vehicle];
    let mut axes = PathAxes::default();
    for (&axis, p) in &v.path {
        let r = Some(wire_reference(&runner::reference(axis, p))?);
        match wire_axis(axis) {
            WireAxis::X => axes.x = r,
            WireAxis::Y => axes.y = r,
            WireAxis::Z => axes.z = r,
            WireAxis::Roll => axes.roll = r,
            WireAxis::Pitch => axes.pitch = r,
            WireAxis::Yaw => axes.yaw = r,
        }
    }
    Ok(axes)
}

/// The failsafe of an agent inside `shoal run`: only what the direct transport has too. The
/// direct runner models no shore link, sensor watchdog or depth limit, so those monitors are
/// off (timeouts and limits out of reach; the in-process shore's heartbeats follow the wall
/// clock, which a lockstep tank outruns); a controller fault still stops the vehicle, as it
/// does there.
pub fn run_failsafe() -> FailsafeConfig {
    FailsafeConfig {
        link_timeout_s: 1e9,
        sensor_timeout_s: 1e9,
        max_depth_m: 1e9,
        geofence: None,
        ..FailsafeConfig::default()
    }
}

/// The mission limits of an agent inside `shoal run`: the scenario file was validated already,
/// so every axis and any speed the scenario asks for is accepted.
pub fn run_mission() -> MissionConfig {
    MissionConfig {
        axes: WireAxis::ALL.to_vec(),
        min_depth_m: -1e9,
        max_depth_m: 1e9,
        geofence: None,
        max_tilt_rad: 1e9,
        max_speed_m_s: 1e9,
        max_accel_m_s2: 1e9,
        max_rate_rad_s: 1e9,
        max_angular_accel_rad_s2: 1e9,
        ..MissionConfig::default()
    }
}

/// Waits for Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(s) => s,
                Err(_) => {
                    let _ = tokio::signal::ctrl_c().await;
                    return;
                }
            };
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

pub fn run(args: &AgentArgs) -> CommandResult {
    let file = AgentFile::load(&args.config)?;
    let scenario = Scenario::load(&file.scenario)?;
    let all = lanes(&scenario)?;
    let lane = all
        .iter()
        .find(|l| l.id.as_str() == args.vehicle)
        .ok_or_else(|| {
            format!(
                "vehicle `{}` is not in scenario `{}` (its vehicles: {})",
                args.vehicle,
                file.scenario.display(),
                all.iter()
                    .map(|l| l.id.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?
        .clone();
    let zconfig = match &args.zenoh_config {
        Some(p) => session::load_config(p)?,
        None => session::default_client()?,
    };
    let stack = stack_for(&scenario, &lane)?;
    let period_s = stack.period_s();
    let fleet = FleetId::new(file.fleet.clone())?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let session = session::open(zconfig, OPEN_TIMEOUT).await?;
        let now = match file.timing {
            Timing::Lockstep => 0.0,
            Timing::RealTime => std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
        };
        let agent = Agent::new(stack, file.failsafe.clone(), file.mission.clone(), now)?;
        let HardwareKind::Tank = file.hardware;
        let hal = TankLink::declare(&session, &fleet, &lane.id, Duration::from_secs(30)).await?;
        let config = NodeConfig {
            fleet: fleet.clone(),
            vehicle: lane.id.clone(),
            timing: file.timing,
            period_s,
            state_period_s: file.state_period_s,
            telemetry_period_s: file.telemetry_period_s,
            freshness: file.freshness.unwrap_or_default(),
        };
        let node = Node::declare(&session, config, agent, hal).await?;
        eprintln!(
            "shoal agent: {} in fleet `{fleet}` ({:?}), alive at shoal/{fleet}/{}/alive",
            lane.id, file.timing, lane.id
        );
        let (report, stop) = node.run(shutdown_signal()).await?;
        eprintln!(
            "shoal agent: {} stopped ({stop:?}): {} samples, {} commands, {} paths accepted of {}, {} failsafe transitions, {} missed deadlines",
            lane.id,
            report.samples,
            report.commands,
            report.paths_accepted,
            report.path_requests,
            report.transitions.len(),
            report.missed_deadlines
        );
        session::close(session, CLOSE_TIMEOUT).await;
        Ok::<_, Box<dyn std::error::Error>>(ExitCode::SUCCESS)
    })
}

//! The agent file: everything a vehicle's agent needs, in one TOML file a deployment keeps
//! beside the vehicle (`deploy/agents/`), with no tank scenario behind it.
//!
//! ```toml
//! fleet = "lab"
//! vehicle = "auv1"                 # `shoal agent --vehicle` overrides it
//! timing = "real-time"             # or "lockstep" (the tank's samples clock the loop)
//! period_s = 0.18                  # control period
//!
//! [hardware]
//! kind = "tank"                    # the Zenoh tank link of `shoal tank`
//!
//! [model]
//! vehicle = "lirmia3"              # a built-in id, or a parameter file relative to this file
//! actuator = "thrusters"           # or "ideal_wrench"
//!
//! [control]
//! controller = "gsta"              # gsta | bbsc | pid | open-loop
//! mode = "depth-yaw"               # or "six-dof"
//! gains.preset = "paper-table2"    # and/or [control.gains.gsta.z] lambda, k1, k2 …
//!
//! [failsafe]                       # shoal_agent::FailsafeConfig
//! [mission]                        # shoal_agent::MissionConfig: what a path may ask
//! [freshness]                      # how fresh requests must be
//! ```
//!
//! Parsing is strict: an unknown key, a wrong type or a value out of range is an error that
//! names the file, the line and the field. [`AgentFile::setup`] turns a file into the
//! [`AgentSetup`] the core is built from; `shoal agent --print-config` prints the file with
//! every default filled in ([`AgentFile::to_toml`]).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use shoal_control::TrackingMode;
use shoal_dynamics::{Actuator, VehicleParams};
use shoal_msgs::{FleetId, Freshness, VehicleId};

use crate::control::OpenLoopProgram;
use crate::failsafe::FailsafeConfig;
use crate::hal::Timing;
use crate::mission::MissionConfig;
use crate::setup::{AgentSetup, AutopilotOptions, Controller, GainsSpec, LawSetup};

fn default_state_period() -> f64 {
    0.2
}
fn default_telemetry_period() -> f64 {
    1.0
}

/// See the module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentFile {
    /// The fleet (second chunk of every key).
    pub fleet: String,
    /// The vehicle id (third chunk of its keys); `shoal agent --vehicle` overrides it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<String>,
    /// `lockstep` (the tank's samples clock the loop) or `real-time` (the agent's timer).
    pub timing: Timing,
    /// Control period, s (the real-time timer; in lockstep the tank's tick).
    pub period_s: f64,
    /// How often `state` is published, s.
    #[serde(default = "default_state_period")]
    pub state_period_s: f64,
    /// How often `telemetry` is published, s.
    #[serde(default = "default_telemetry_period")]
    pub telemetry_period_s: f64,
    /// How fresh requests must be (default ±5 s of the fleet clock).
    #[serde(default)]
    pub freshness: Freshness,
    pub hardware: HardwareSpec,
    pub model: ModelSpec,
    pub control: ControlSpec,
    #[serde(default)]
    pub failsafe: FailsafeConfig,
    #[serde(default)]
    pub mission: MissionConfig,
}

/// Which drivers the agent uses (`[hardware]`, tagged by `kind`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum HardwareSpec {
    /// The tank world over Zenoh (`shoal tank`): samples in, thrust out.
    Tank,
    /// ArduSub over MAVLink 2 (a BlueROV2's flight controller, or `shoal tank --mavlink`):
    /// telemetry in, MANUAL_CONTROL out. The backend is `shoal_mavlink::MavlinkHardware`;
    /// `docs/hardware.md` explains every field.
    Mavlink(MavlinkSpec),
}

/// Where depth comes from on an ArduSub vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DepthSource {
    /// GLOBAL_POSITION_INT.relative_alt (mm, up positive): ArduSub's depth estimate.
    #[default]
    GlobalPositionInt,
    /// VFR_HUD.alt (m, up positive).
    VfrHud,
    /// SCALED_PRESSURE2.press_abs (hPa, the external Bar30 sensor), with
    /// `water_density_kg_m3` and `surface_pressure_hpa` of this file.
    ScaledPressure2,
}

fn default_url() -> String {
    "udpin:0.0.0.0:14550".into()
}
fn default_system_id() -> u8 {
    255
}
fn default_component_id() -> u8 {
    190
}
fn default_heartbeat_hz() -> f64 {
    2.0
}
fn default_telemetry_hz() -> f64 {
    20.0
}
fn default_connect_timeout() -> f64 {
    15.0
}
fn default_command_timeout() -> f64 {
    0.5
}
fn default_pilot_gain() -> f64 {
    0.5
}
fn default_one() -> f64 {
    1.0
}
fn default_density() -> f64 {
    1000.0
}
fn default_surface_pressure() -> f64 {
    1013.25
}

/// `[hardware] kind = "mavlink"`: how to reach ArduSub and how to read and drive it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MavlinkSpec {
    /// The `mavlink` crate's address: `udpin:ADDR:PORT` (listen; what BlueOS and
    /// mavlink-router forward to), `udpout:ADDR:PORT`, `tcpout:ADDR:PORT`,
    /// `serial:PATH:BAUD`. `shoal agent --hardware-url` overrides it.
    #[serde(default = "default_url")]
    pub url: String,
    /// Our MAVLink system id: ArduSub takes manual input only from `SYSID_MYGCS` (255).
    #[serde(default = "default_system_id")]
    pub system_id: u8,
    /// Our component id (190: MAV_COMP_ID_MISSIONPLANNER, a ground station).
    #[serde(default = "default_component_id")]
    pub component_id: u8,
    /// The autopilot's system id; 0 takes the first ArduSub heartbeat's.
    #[serde(default)]
    pub target_system: u8,
    /// Our HEARTBEAT rate, Hz (ArduSub's GCS failsafe wants at least 1).
    #[serde(default = "default_heartbeat_hz")]
    pub heartbeat_hz: f64,
    /// The rate asked for ATTITUDE and the depth message (MAV_CMD_SET_MESSAGE_INTERVAL), Hz.
    #[serde(default = "default_telemetry_hz")]
    pub telemetry_hz: f64,
    /// How long to wait for the autopilot's heartbeat and each command's ack, s.
    #[serde(default = "default_connect_timeout")]
    pub connect_timeout_s: f64,
    /// No command from the control loop for this long → the backend sends neutral, s.
    #[serde(default = "default_command_timeout")]
    pub command_timeout_s: f64,
    /// ArduSub's pilot gain at start (`JS_GAIN_DEFAULT`, default 0.5): full stick gives this
    /// fraction of full thrust. Must match the vehicle.
    #[serde(default = "default_pilot_gain")]
    pub pilot_gain: f64,
    /// ArduSub's `JS_THR_GAIN` (default 1.0): an extra gain on throttle.
    #[serde(default = "default_one")]
    pub throttle_gain: f64,
    #[serde(default)]
    pub depth_source: DepthSource,
    /// For `depth_source = "scaled-pressure2"`, kg/m³ (1000 fresh, 1025 sea water).
    #[serde(default = "default_density")]
    pub water_density_kg_m3: f64,
    /// For `depth_source = "scaled-pressure2"`: the pressure at the surface, hPa.
    #[serde(default = "default_surface_pressure")]
    pub surface_pressure_hpa: f64,
    /// Arm the vehicle at start (and disarm at stop). Off: the operator arms it.
    #[serde(default = "default_true")]
    pub arm: bool,
}

fn default_true() -> bool {
    true
}

impl Default for MavlinkSpec {
    fn default() -> Self {
        Self {
            url: default_url(),
            system_id: default_system_id(),
            component_id: default_component_id(),
            target_system: 0,
            heartbeat_hz: default_heartbeat_hz(),
            telemetry_hz: default_telemetry_hz(),
            connect_timeout_s: default_connect_timeout(),
            command_timeout_s: default_command_timeout(),
            pilot_gain: default_pilot_gain(),
            throttle_gain: default_one(),
            depth_source: DepthSource::default(),
            water_density_kg_m3: default_density(),
            surface_pressure_hpa: default_surface_pressure(),
            arm: true,
        }
    }
}

impl MavlinkSpec {
    /// Checks the numbers and the address form; the error names the field (under `hardware.`).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let f = |name: &str| format!("hardware.{name}");
        let scheme = self.url.split(':').next().unwrap_or("");
        let parts = self.url.split(':').count();
        if !matches!(scheme, "udpin" | "udpout" | "tcpout" | "tcpin" | "serial") || parts < 3 {
            return Err((
                f("url"),
                format!(
                    "`{}` is not a MAVLink address: udpin:ADDR:PORT, udpout:ADDR:PORT, tcpout:ADDR:PORT or serial:PATH:BAUD",
                    self.url
                ),
            ));
        }
        for (name, v) in [
            ("heartbeat_hz", self.heartbeat_hz),
            ("telemetry_hz", self.telemetry_hz),
            ("connect_timeout_s", self.connect_timeout_s),
            ("command_timeout_s", self.command_timeout_s),
            ("water_density_kg_m3", self.water_density_kg_m3),
            ("surface_pressure_hpa", self.surface_pressure_hpa),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((f(name), format!("must be a finite number > 0, got {v}")));
            }
        }
        if self.heartbeat_hz < 1.0 {
            return Err((
                f("heartbeat_hz"),
                format!(
                    "ArduSub's GCS failsafe needs at least 1 Hz, got {}",
                    self.heartbeat_hz
                ),
            ));
        }
        for (name, v) in [
            ("pilot_gain", self.pilot_gain),
            ("throttle_gain", self.throttle_gain),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err((f(name), format!("must be in (0, 1], got {v}")));
            }
        }
        if self.system_id == 0 {
            return Err((f("system_id"), "0 is the broadcast id".into()));
        }
        Ok(())
    }
}

/// The vehicle model (`[model]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// A built-in vehicle (`lirmia3`, `bluerov2-heavy`) or a parameter file, relative to the
    /// agent file.
    pub vehicle: String,
    /// `thrusters` (allocation and saturation) or `ideal_wrench` (an ideal body wrench).
    #[serde(default)]
    pub actuator: Actuator,
}

/// The law and its gains (`[control]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSpec {
    pub controller: Controller,
    /// `depth-yaw` (the reduced laws) or `six-dof`; required by a feedback law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<TrackingMode>,
    #[serde(default)]
    pub gains: GainsSpec,
    #[serde(default)]
    pub autopilot: AutopilotOptions,
    /// The programme of `controller = "open-loop"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub open_loop: Option<OpenLoopProgram>,
}

/// Why an agent file was refused: the file, the line when known, the field and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("agent file `{}`{}: field `{field}`: {message}", file.display(), line.map(|l| format!(", line {l}")).unwrap_or_default())]
pub struct FileError {
    pub file: PathBuf,
    pub line: Option<usize>,
    pub field: String,
    pub message: String,
}

impl AgentFile {
    /// Reads and checks an agent file.
    pub fn load(path: &Path) -> Result<Self, FileError> {
        let text = std::fs::read_to_string(path).map_err(|e| FileError {
            file: path.to_path_buf(),
            line: None,
            field: "(file)".into(),
            message: e.to_string(),
        })?;
        Self::parse(&text, path)
    }

    /// Parses and checks `text` as if read from `file`.
    pub fn parse(text: &str, file: &Path) -> Result<Self, FileError> {
        let (f, fields) = shoal_toml::from_str::<AgentFile>(text).map_err(|p| FileError {
            file: file.to_path_buf(),
            line: Some(p.line),
            field: p.field.unwrap_or_else(|| "(document)".into()),
            message: p.message,
        })?;
        let bad = |field: &str, message: String| FileError {
            file: file.to_path_buf(),
            line: shoal_toml::line_of(&fields, text, field),
            field: field.to_owned(),
            message,
        };
        FleetId::new(f.fleet.clone()).map_err(|e| bad("fleet", e.to_string()))?;
        if let Some(v) = &f.vehicle {
            VehicleId::new(v.clone()).map_err(|e| bad("vehicle", e.to_string()))?;
        }
        for (field, v, zero_ok) in [
            ("period_s", f.period_s, false),
            ("state_period_s", f.state_period_s, true),
            ("telemetry_period_s", f.telemetry_period_s, true),
        ] {
            let ok = v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0));
            if !ok {
                let bound = if zero_ok { ">= 0" } else { "> 0" };
                return Err(bad(
                    field,
                    format!("must be a finite number {bound}, got {v}"),
                ));
            }
        }
        for (field, v) in [
            ("freshness.max_age_s", f.freshness.max_age_s),
            ("freshness.max_ahead_s", f.freshness.max_ahead_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, format!("must be a finite number >= 0, got {v}")));
            }
        }
        if let HardwareSpec::Mavlink(m) = &f.hardware {
            m.validate()
                .map_err(|(field, message)| bad(&field, message))?;
            if f.timing != Timing::RealTime {
                return Err(bad(
                    "timing",
                    "a MAVLink vehicle has no lockstep clock: timing = \"real-time\"".into(),
                ));
            }
        }
        f.failsafe
            .validate()
            .map_err(|e| bad("failsafe", e.to_string()))?;
        f.mission
            .validate()
            .map_err(|e| bad("mission", e.to_string()))?;
        match (f.control.controller, f.control.mode, &f.control.open_loop) {
            (Controller::OpenLoop, _, None) => {
                return Err(bad(
                    "control.open_loop",
                    "controller `open-loop` needs [control.open_loop] steps".into(),
                ));
            }
            (Controller::OpenLoop, _, Some(_)) => {}
            (c, None, _) => {
                return Err(bad(
                    "control.mode",
                    format!("controller `{c}` needs mode = \"depth-yaw\" or \"six-dof\""),
                ));
            }
            (c, Some(_), Some(_)) => {
                return Err(bad(
                    "control.open_loop",
                    format!("an open-loop programme with controller `{c}`: one or the other"),
                ));
            }
            (_, Some(_), None) => {}
        }
        Ok(f)
    }

    /// The vehicle id: `--vehicle` if given, else the file's.
    pub fn vehicle_id(&self, cli: Option<&str>) -> Result<VehicleId, String> {
        let id = cli
            .map(str::to_owned)
            .or_else(|| self.vehicle.clone())
            .ok_or("the agent file names no `vehicle`; give one or pass --vehicle ID")?;
        VehicleId::new(id.clone()).map_err(|e| format!("vehicle `{id}`: {e}"))
    }

    /// The agent core's setup; `file` is where this file was read from (parameter files are
    /// relative to it). Errors name the field.
    pub fn setup(&self, file: &Path) -> Result<AgentSetup, FileError> {
        let bad = |field: &str, message: String| FileError {
            file: file.to_path_buf(),
            line: None,
            field: field.to_owned(),
            message,
        };
        let base = file.parent().unwrap_or(Path::new("."));
        let vehicle = VehicleParams::by_name_or_file(&self.model.vehicle, base)
            .map_err(|m| bad("model.vehicle", m))?;
        let c = &self.control;
        let law = match (c.controller.feedback(), c.mode, &c.open_loop) {
            (Some(kind), Some(mode), _) => {
                LawSetup::Autopilot(Box::new(crate::setup::autopilot_config(
                    kind,
                    mode,
                    self.period_s,
                    &c.gains,
                    &c.autopilot,
                    self.model.actuator,
                )))
            }
            (None, _, Some(program)) => LawSetup::OpenLoop(program.clone()),
            _ => return Err(bad("control", "checked by AgentFile::parse".into())),
        };
        let setup = AgentSetup {
            vehicle,
            actuator: self.model.actuator,
            law,
            period_s: self.period_s,
            failsafe: self.failsafe.clone(),
            mission: self.mission.clone(),
        };
        // Build it once: gains against the vehicle, limits, the failsafe's numbers.
        setup
            .agent(0.0)
            .map_err(|e| bad("control", e.to_string()))?;
        Ok(setup)
    }

    /// `shoal agent --hardware-url URL`: the MAVLink address instead of the file's.
    pub fn set_hardware_url(&mut self, url: &str) -> Result<(), String> {
        match &mut self.hardware {
            HardwareSpec::Mavlink(m) => {
                m.url = url.to_owned();
                m.validate().map_err(|(field, message)| {
                    format!("--hardware-url (`{field}`): {message}")
                })
            }
            HardwareSpec::Tank => Err(
                "--hardware-url is for [hardware] kind = \"mavlink\"; this agent file drives the tank link".into(),
            ),
        }
    }

    /// The file as TOML, every default written out (what `--print-config` shows).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot print the config: {e}\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIRMIA: &str = r#"
fleet = "lab"
vehicle = "auv1"
timing = "lockstep"
period_s = 0.18

[hardware]
kind = "tank"

[model]
vehicle = "lirmia3"

[control]
controller = "gsta"
mode = "depth-yaw"
gains.preset = "paper-table2"

[control.gains.gsta.yaw]
lambda = 1.0
k1 = 0.9
k2 = 0.02
"#;

    #[test]
    fn a_complete_file_gives_a_core_and_prints_back_to_the_same_file() {
        let path = Path::new("auv1.toml");
        let f = AgentFile::parse(LIRMIA, path).unwrap();
        let setup = f.setup(path).unwrap();
        assert_eq!(setup.vehicle.id, "lirmia3");
        assert_eq!(setup.period_s, 0.18);
        match &setup.law {
            LawSetup::Autopilot(c) => {
                assert_eq!(c.mode, TrackingMode::DepthYaw);
                assert_eq!(c.gains.gsta.k1[5], 0.9);
            }
            LawSetup::OpenLoop(_) => panic!("open loop"),
        }
        assert_eq!(f.vehicle_id(None).unwrap().as_str(), "auv1");
        assert_eq!(f.vehicle_id(Some("auv2")).unwrap().as_str(), "auv2");
        let printed = f.to_toml();
        let again = AgentFile::parse(&printed, path).unwrap();
        assert_eq!(again, f, "{printed}");
        assert!(
            printed.contains("link_timeout_s"),
            "defaults are written out:\n{printed}"
        );
    }

    #[test]
    fn errors_name_the_file_line_and_field() {
        let path = Path::new("bad.toml");
        let typo = LIRMIA.replace("mode = \"depth-yaw\"", "mood = \"depth-yaw\"");
        let e = AgentFile::parse(&typo, path).unwrap_err().to_string();
        assert!(
            e.contains("bad.toml") && e.contains("line 15") && e.contains("mood"),
            "{e}"
        );

        let negative = LIRMIA.replace("period_s = 0.18", "period_s = -0.18");
        let e = AgentFile::parse(&negative, path).unwrap_err().to_string();
        assert!(
            e.contains("line 5") && e.contains("period_s") && e.contains("got -0.18"),
            "{e}"
        );

        let no_mode = LIRMIA.replace("mode = \"depth-yaw\"\n", "");
        let e = AgentFile::parse(&no_mode, path).unwrap_err().to_string();
        assert!(e.contains("control.mode"), "{e}");

        let unknown_model = LIRMIA.replace("vehicle = \"lirmia3\"", "vehicle = \"nautilus\"");
        let f = AgentFile::parse(&unknown_model, path).unwrap();
        let e = f.setup(path).unwrap_err().to_string();
        assert!(e.contains("model.vehicle") && e.contains("nautilus"), "{e}");

        let zero_gain = LIRMIA.replace("k1 = 0.9", "k1 = 0.0");
        let f = AgentFile::parse(&zero_gain, path).unwrap();
        let e = f.setup(path).unwrap_err().to_string();
        assert!(e.contains("control") && e.contains("k1"), "{e}");
    }

    #[test]
    fn every_agent_file_the_repository_ships_is_valid() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut files = Vec::new();
        for dir in ["deploy/agents", "scenarios/missions/fleet"] {
            for e in std::fs::read_dir(root.join(dir)).unwrap() {
                let p = e.unwrap().path();
                let is_agent = p.extension().is_some_and(|x| x == "toml")
                    && (dir == "deploy/agents" || p.to_string_lossy().ends_with("-agent.toml"));
                if is_agent {
                    files.push(p);
                }
            }
        }
        assert!(files.len() >= 4, "{files:?}");
        for p in files {
            let f = AgentFile::load(&p).unwrap_or_else(|e| panic!("{e}"));
            f.setup(&p).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

//! [`SimVehicle`]: a tank vehicle behind an ArduSub-like MAVLink endpoint.
//!
//! What it does, as ArduSub 4.x does it (`docs/hardware.md`):
//! - HEARTBEAT at 1 Hz: `MAV_TYPE_SUBMARINE`, `MAV_AUTOPILOT_ARDUPILOTMEGA`, the custom mode
//!   (STABILIZE at boot) and the armed flag;
//! - COMMAND_LONG: `SET_MESSAGE_INTERVAL` for ATTITUDE, GLOBAL_POSITION_INT, VFR_HUD and
//!   SCALED_PRESSURE2, `DO_SET_MODE` (STABILIZE, ALT_HOLD or MANUAL; only MANUAL is flown
//!   here, the others hold neutral), `COMPONENT_ARM_DISARM`; each answered by COMMAND_ACK;
//! - MANUAL_CONTROL only from `SYSID_MYGCS` (255) addressed to us, through ArduSub's joystick
//!   scaling and the vectored-6DOF mixer into per-thruster thrust ([`crate::ardusub`]);
//! - the pilot-input failsafe (`FS_PILOT_INPUT` = 2: no MANUAL_CONTROL for `FS_PILOT_TIMEOUT`
//!   → neutral and disarm) and the GCS failsafe (`FS_GCS_ENABLE` = 2: no GCS heartbeat for
//!   5 s once one was seen → disarm).
//!
//! Telemetry is the tank's sensor readings (noise, rates and dropouts included): the newest
//! of each is sent at the interval the ground station asked for.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mavlink::{AsyncConnection, AsyncMavConnection, MavHeader};
use shoal_dynamics::{ThrusterSet, VehicleParams};
use shoal_msgs::SensorSample;
use tokio::task::JoinHandle;

use crate::ardusub::{self, ManualControl, Mixer, PilotGain};
use crate::dialect::{
    ATTITUDE_DATA, COMMAND_ACK_DATA, GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA, MavAutopilot,
    MavCmd, MavMessage, MavModeFlag, MavResult, MavSeverity, MavState, MavType,
    SCALED_PRESSURE2_DATA, STATUSTEXT_DATA, VFR_HUD_DATA,
};

type Conn = Arc<AsyncConnection<MavMessage>>;

/// ArduSub's `SYSID_MYGCS` default: the only system whose MANUAL_CONTROL counts.
pub const SYSID_MYGCS: u8 = 255;
/// ArduSub's `FS_GCS_TIMEOUT`, s.
pub const FS_GCS_TIMEOUT_S: f64 = 5.0;
/// Surface pressure of the simulated SCALED_PRESSURE2, hPa.
pub const SURFACE_PRESSURE_HPA: f64 = 1013.25;

/// How a simulated ArduSub is set up.
#[derive(Debug, Clone, PartialEq)]
pub struct SimVehicleConfig {
    /// The `mavlink` address it speaks on (e.g. `udpout:127.0.0.1:14550`, toward the agent).
    pub url: String,
    pub system_id: u8,
    /// `JS_GAIN_DEFAULT`, `JS_THR_GAIN`.
    pub gain: PilotGain,
    /// `FS_PILOT_TIMEOUT`, s (ArduSub: 3).
    pub pilot_timeout_s: f64,
}

impl SimVehicleConfig {
    pub fn new(url: impl Into<String>, system_id: u8) -> Self {
        Self {
            url: url.into(),
            system_id,
            gain: PilotGain::default(),
            pilot_timeout_s: 3.0,
        }
    }
}

/// What the endpoint saw, for the tank's report and the tests.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SimVehicleStats {
    pub gcs_heartbeats: u64,
    pub manual_controls: u64,
    /// MANUAL_CONTROL from another system or for another target (dropped, as ArduSub does).
    pub ignored_manual_controls: u64,
    pub commands: u64,
    pub armed: bool,
    pub custom_mode: u32,
    /// Times a failsafe disarmed the vehicle, and why.
    pub failsafes: Vec<String>,
}

#[derive(Debug, Default)]
struct Telemetry {
    roll: f64,
    pitch: f64,
    yaw: f64,
    rates: [f64; 3],
    depth_m: f64,
}

#[derive(Debug)]
struct State {
    armed: bool,
    mode: u32,
    intervals: HashMap<u32, Duration>,
    next_due: HashMap<u32, Instant>,
    manual: Option<(ManualControl, Instant)>,
    last_gcs: Option<Instant>,
    telemetry: Telemetry,
    stats: SimVehicleStats,
    boot: Instant,
    water_density_kg_m3: f64,
}

impl State {
    fn disarm(&mut self, why: &str) {
        if self.armed {
            self.armed = false;
            self.stats.failsafes.push(why.to_owned());
            tracing::warn!("simulated ArduSub: {why}: disarmed");
        }
    }
}

/// See the module docs.
pub struct SimVehicle {
    config: SimVehicleConfig,
    state: Arc<Mutex<State>>,
    thrusters: ThrusterSet,
    mixer: Mixer,
    tasks: Vec<JoinHandle<()>>,
}

impl Drop for SimVehicle {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

fn lock(state: &Mutex<State>) -> std::sync::MutexGuard<'_, State> {
    state.lock().unwrap_or_else(|p| p.into_inner())
}

impl SimVehicle {
    /// Opens the endpoint for a vehicle with `params`' thrusters and starts its heartbeat,
    /// command handling and telemetry.
    pub async fn open(config: SimVehicleConfig, params: &VehicleParams) -> Result<Self, String> {
        let thrusters = ThrusterSet::from_params(&params.thrusters);
        if thrusters.len() != 8 {
            return Err(format!(
                "vehicle `{}` has {} thrusters; the simulated ArduSub flies the vectored-6DOF frame (8, a BlueROV2 Heavy)",
                params.id,
                thrusters.len()
            ));
        }
        let conn = mavlink::connect_async::<MavMessage>(&config.url)
            .await
            .map_err(|e| format!("cannot open MAVLink `{}`: {e}", config.url))?;
        let conn: Conn = Arc::new(conn);
        let me = MavHeader {
            system_id: u32::from(config.system_id),
            component_id: 1,
            sequence: 0,
        };
        let state = Arc::new(Mutex::new(State {
            armed: false,
            mode: ardusub::MODE_STABILIZE,
            intervals: HashMap::new(),
            next_due: HashMap::new(),
            manual: None,
            last_gcs: None,
            telemetry: Telemetry::default(),
            stats: SimVehicleStats::default(),
            boot: Instant::now(),
            water_density_kg_m3: params.rigid_body.water_density_kg_m3,
        }));
        let mut tasks = Vec::new();
        // Heartbeat, 1 Hz, and the GCS failsafe.
        let (c, s) = (conn.clone(), state.clone());
        tasks.push(tokio::spawn(async move {
            let mut every = tokio::time::interval(Duration::from_secs(1));
            loop {
                every.tick().await;
                let hb = {
                    let mut st = lock(&s);
                    if st
                        .last_gcs
                        .is_some_and(|t| t.elapsed().as_secs_f64() > FS_GCS_TIMEOUT_S)
                    {
                        st.disarm("GCS failsafe: heartbeat lost");
                    }
                    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                        | MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED;
                    if st.armed {
                        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
                    }
                    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                        custom_mode: st.mode,
                        mavtype: MavType::MAV_TYPE_SUBMARINE,
                        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                        base_mode: base,
                        system_status: if st.armed {
                            MavState::MAV_STATE_ACTIVE
                        } else {
                            MavState::MAV_STATE_STANDBY
                        },
                        mavlink_version: 3,
                    })
                };
                let _ = c.send(&me, &hb).await;
            }
        }));
        // Commands and pilot input.
        let (c, s) = (conn.clone(), state.clone());
        let own = config.system_id;
        tasks.push(tokio::spawn(async move {
            loop {
                let Ok((h, m)) = c.recv().await else { break };
                let replies = handle(&s, own, &h, &m);
                for r in replies {
                    let _ = c.send(&me, &r).await;
                }
            }
        }));
        // Telemetry at the requested intervals.
        let (c, s) = (conn.clone(), state.clone());
        tasks.push(tokio::spawn(async move {
            let mut every = tokio::time::interval(Duration::from_millis(5));
            loop {
                every.tick().await;
                let due = telemetry_due(&s);
                for m in due {
                    let _ = c.send(&me, &m).await;
                }
            }
        }));
        Ok(Self {
            mixer: Mixer::vectored_6dof(&thrusters),
            thrusters,
            config,
            state,
            tasks,
        })
    }

    /// The newest readings of a tank sensor sample (channels without one keep theirs).
    pub fn observe(&self, s: &SensorSample) {
        let mut st = lock(&self.state);
        let t = &mut st.telemetry;
        t.roll = s.roll_rad.unwrap_or(t.roll);
        t.pitch = s.pitch_rad.unwrap_or(t.pitch);
        t.yaw = s.yaw_rad.unwrap_or(t.yaw);
        t.rates = [
            s.roll_rate_rad_s.unwrap_or(t.rates[0]),
            s.pitch_rate_rad_s.unwrap_or(t.rates[1]),
            s.yaw_rate_rad_s.unwrap_or(t.rates[2]),
        ];
        t.depth_m = s.depth_m.unwrap_or(t.depth_m);
    }

    /// The thrust of each thruster now, N: the newest MANUAL_CONTROL through ArduSub's
    /// scaling and mixer while armed in MANUAL; zero when disarmed, in another mode, or after
    /// the pilot-input failsafe.
    pub fn thrust_n(&self) -> Vec<f64> {
        let mut st = lock(&self.state);
        let timeout = self.config.pilot_timeout_s;
        if let Some((_, at)) = st.manual
            && st.armed
            && at.elapsed().as_secs_f64() > timeout
        {
            st.manual = None;
            st.disarm(&format!(
                "pilot input failsafe: no MANUAL_CONTROL for {timeout} s"
            ));
        }
        let mc = match (st.armed, st.mode, st.manual) {
            (true, ardusub::MODE_MANUAL, Some((mc, _))) => mc,
            _ => ManualControl::NEUTRAL,
        };
        drop(st);
        self.mixer
            .thrust_n(&self.thrusters, &self.config.gain.inputs(&mc))
    }

    /// The body wrench of `thrust_n` (B f).
    pub fn wrench(&self, thrust_n: &[f64]) -> nalgebra::Vector6<f64> {
        self.thrusters
            .wrench(&nalgebra::DVector::from_column_slice(thrust_n))
    }

    pub fn stats(&self) -> SimVehicleStats {
        let st = lock(&self.state);
        SimVehicleStats {
            armed: st.armed,
            custom_mode: st.mode,
            ..st.stats.clone()
        }
    }

    pub fn url(&self) -> &str {
        &self.config.url
    }
}

fn ack(cmd: MavCmd, result: MavResult) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: cmd,
        result,
    })
}

fn text(severity: MavSeverity, s: &str) -> MavMessage {
    let mut data = STATUSTEXT_DATA {
        severity,
        ..STATUSTEXT_DATA::default()
    };
    let bytes = s.as_bytes();
    let n = bytes.len().min(50);
    data.text[..n].copy_from_slice(&bytes[..n]);
    MavMessage::STATUSTEXT(data)
}

/// One incoming message; the replies to send.
fn handle(state: &Mutex<State>, own: u8, h: &MavHeader, m: &MavMessage) -> Vec<MavMessage> {
    let mut st = lock(state);
    let from_gcs = h.system_id == u32::from(SYSID_MYGCS);
    match m {
        MavMessage::HEARTBEAT(hb) if hb.mavtype == MavType::MAV_TYPE_GCS => {
            if from_gcs {
                st.stats.gcs_heartbeats += 1;
                st.last_gcs = Some(Instant::now());
            }
            Vec::new()
        }
        MavMessage::MANUAL_CONTROL(mc) => {
            if from_gcs && mc.target == own {
                st.stats.manual_controls += 1;
                let now = Instant::now();
                st.last_gcs = Some(now);
                let clamp = |v: i16, lo: i16| v.clamp(lo, 1000);
                st.manual = Some((
                    ManualControl {
                        x: clamp(mc.x, -1000),
                        y: clamp(mc.y, -1000),
                        z: clamp(mc.z, 0),
                        r: clamp(mc.r, -1000),
                    },
                    now,
                ));
            } else {
                st.stats.ignored_manual_controls += 1;
            }
            Vec::new()
        }
        MavMessage::COMMAND_LONG(c) if c.target_system == own => {
            st.stats.commands += 1;
            match c.command {
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                    let id = c.param1 as u32;
                    if ![30, 33, 74, 137].contains(&id) {
                        return vec![ack(c.command, MavResult::MAV_RESULT_UNSUPPORTED)];
                    }
                    if c.param2 < 0.0 {
                        st.intervals.remove(&id);
                    } else {
                        let us = if c.param2 == 0.0 { 250_000.0 } else { c.param2 };
                        st.intervals
                            .insert(id, Duration::from_secs_f64(f64::from(us) / 1e6));
                        st.next_due.insert(id, Instant::now());
                    }
                    vec![ack(c.command, MavResult::MAV_RESULT_ACCEPTED)]
                }
                MavCmd::MAV_CMD_DO_SET_MODE => {
                    let custom = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32;
                    let mode = c.param2 as u32;
                    let known = [
                        ardusub::MODE_STABILIZE,
                        ardusub::MODE_ALT_HOLD,
                        ardusub::MODE_MANUAL,
                    ];
                    if c.param1 as u32 & custom as u32 == 0 || !known.contains(&mode) {
                        return vec![ack(c.command, MavResult::MAV_RESULT_FAILED)];
                    }
                    st.mode = mode;
                    vec![ack(c.command, MavResult::MAV_RESULT_ACCEPTED)]
                }
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                    if c.param1 == 1.0 {
                        st.armed = true;
                        st.manual = None;
                        st.last_gcs = Some(Instant::now());
                        vec![
                            ack(c.command, MavResult::MAV_RESULT_ACCEPTED),
                            text(MavSeverity::MAV_SEVERITY_INFO, "Arming motors"),
                        ]
                    } else {
                        st.armed = false;
                        vec![
                            ack(c.command, MavResult::MAV_RESULT_ACCEPTED),
                            text(MavSeverity::MAV_SEVERITY_INFO, "Disarming motors"),
                        ]
                    }
                }
                _ => vec![ack(c.command, MavResult::MAV_RESULT_UNSUPPORTED)],
            }
        }
        _ => Vec::new(),
    }
}

/// The telemetry messages due now, from the newest readings.
fn telemetry_due(state: &Mutex<State>) -> Vec<MavMessage> {
    let mut st = lock(state);
    let now = Instant::now();
    let boot_ms = now.duration_since(st.boot).as_millis() as u32;
    let mut out = Vec::new();
    let ids: Vec<(u32, Duration)> = st.intervals.iter().map(|(k, v)| (*k, *v)).collect();
    for (id, every) in ids {
        let due = st.next_due.get(&id).copied().unwrap_or(now);
        if now < due {
            continue;
        }
        st.next_due.insert(id, due.max(now - every) + every);
        let t = &st.telemetry;
        let rho = st.water_density_kg_m3;
        out.push(match id {
            30 => MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: boot_ms,
                roll: t.roll as f32,
                pitch: t.pitch as f32,
                yaw: t.yaw as f32,
                rollspeed: t.rates[0] as f32,
                pitchspeed: t.rates[1] as f32,
                yawspeed: t.rates[2] as f32,
            }),
            33 => MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: boot_ms,
                alt: (-t.depth_m * 1000.0).round() as i32,
                relative_alt: (-t.depth_m * 1000.0).round() as i32,
                hdg: (t.yaw.to_degrees().rem_euclid(360.0) * 100.0).round() as u16,
                ..GLOBAL_POSITION_INT_DATA::default()
            }),
            74 => MavMessage::VFR_HUD(VFR_HUD_DATA {
                alt: -t.depth_m as f32,
                heading: t.yaw.to_degrees().rem_euclid(360.0).round() as i16,
                ..VFR_HUD_DATA::default()
            }),
            _ => MavMessage::SCALED_PRESSURE2(SCALED_PRESSURE2_DATA {
                time_boot_ms: boot_ms,
                press_abs: (SURFACE_PRESSURE_HPA + rho * 9.80665 * t.depth_m / 100.0) as f32,
                temperature: 1500,
                ..SCALED_PRESSURE2_DATA::default()
            }),
        });
    }
    out
}

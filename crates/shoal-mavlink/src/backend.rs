//! [`MavlinkHardware`]: the agent's hardware when ArduSub owns the thrusters.
//!
//! Start ([`MavlinkHardware::connect`]), each step bounded by `connect_timeout_s`:
//! 1. open the address; send HEARTBEAT (a ground station, `system_id`, default 255 =
//!    ArduSub's `SYSID_MYGCS`) at `heartbeat_hz` from now until the backend is dropped;
//! 2. wait for the autopilot's HEARTBEAT and refuse anything but ArduSub on a submarine;
//! 3. ask for ATTITUDE and the depth message at `telemetry_hz` (MAV_CMD_SET_MESSAGE_INTERVAL);
//! 4. MANUAL mode (MAV_CMD_DO_SET_MODE, custom mode 19), neutral sticks, then arm
//!    (MAV_CMD_COMPONENT_ARM_DISARM); a refusal is an error that quotes ArduSub's STATUSTEXT.
//!
//! Running: every ATTITUDE and depth message is a sensor sample (stamped with the Unix time
//! it arrived); each control step's achieved body wrench is one MANUAL_CONTROL
//! ([`crate::ardusub::manual_control_for`]). A watchdog sends neutral sticks whenever the
//! control loop has been silent for `command_timeout_s`. [`Hardware::stop`] sends neutral,
//! then disarms. Telemetry that stops simply stops the samples: the agent's failsafe sees a
//! sensor timeout.

use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use mavlink::{AsyncConnection, AsyncMavConnection, MavHeader};
use shoal_agent::file::{DepthSource, MavlinkSpec};
use shoal_agent::{HalError, Hardware, Step};
use shoal_dynamics::{ThrusterSet, VehicleParams};
use shoal_msgs::SensorSample;
use tokio::sync::{Mutex, mpsc};
use tokio::task::JoinHandle;

use crate::ardusub::{self, ManualControl, Mixer, PilotGain, WrenchLimits};
use crate::dialect::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MANUAL_CONTROL_DATA, MavAutopilot, MavCmd, MavMessage,
    MavModeFlag, MavResult, MavState, MavType,
};

type Conn = Arc<AsyncConnection<MavMessage>>;

/// Standard gravity for the pressure → depth conversion, m/s².
const GRAVITY_M_S2: f64 = 9.80665;

fn unix_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

fn err(msg: impl Into<String>) -> HalError {
    HalError(msg.into())
}

/// What a MAVLink message id is called, for errors.
fn message_id(source: DepthSource) -> (u32, &'static str) {
    match source {
        DepthSource::GlobalPositionInt => (33, "GLOBAL_POSITION_INT"),
        DepthSource::VfrHud => (74, "VFR_HUD"),
        DepthSource::ScaledPressure2 => (137, "SCALED_PRESSURE2"),
    }
}

/// The autopilot as its heartbeats describe it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleStatus {
    pub system_id: u8,
    pub component_id: u8,
    pub armed: bool,
    pub custom_mode: u32,
    pub heartbeats: u64,
}

/// The ArduSub backend. See the module docs.
pub struct MavlinkHardware {
    conn: Conn,
    me: MavHeader,
    spec: MavlinkSpec,
    target: (u8, u8),
    rx: mpsc::Receiver<(MavHeader, MavMessage)>,
    limits: WrenchLimits,
    gain: PilotGain,
    last_command: Arc<Mutex<Instant>>,
    status: VehicleStatus,
    tick: u64,
    /// The reader and the heartbeat: they run until the backend is dropped.
    tasks: Vec<JoinHandle<()>>,
    /// The neutral-sticks watchdog: stopped first at [`Hardware::stop`].
    watchdog: Option<JoinHandle<()>>,
    /// Recent STATUSTEXTs, for error messages.
    texts: Vec<String>,
    warned_mode: bool,
}

impl Drop for MavlinkHardware {
    fn drop(&mut self) {
        for t in self.tasks.iter().chain(&self.watchdog) {
            t.abort();
        }
    }
}

fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn manual_control(mc: ManualControl, target: u8) -> MavMessage {
    MavMessage::MANUAL_CONTROL(MANUAL_CONTROL_DATA {
        x: mc.x,
        y: mc.y,
        z: mc.z,
        r: mc.r,
        buttons: 0,
        target,
    })
}

impl MavlinkHardware {
    /// Opens `spec.url` and brings ArduSub to MANUAL, armed (see the module docs).
    /// `vehicle` gives the thruster geometry the wrench is scaled by.
    pub async fn connect(spec: &MavlinkSpec, vehicle: &VehicleParams) -> Result<Self, HalError> {
        spec.validate()
            .map_err(|(field, message)| err(format!("{field}: {message}")))?;
        let thrusters = ThrusterSet::from_params(&vehicle.thrusters);
        if thrusters.is_empty() {
            return Err(err(format!(
                "vehicle `{}` has no thrusters: ArduSub's mixer needs their geometry",
                vehicle.id
            )));
        }
        let mixer = Mixer::vectored_6dof(&thrusters);
        let limits = WrenchLimits::of(&mixer, &thrusters);
        let conn = mavlink::connect_async::<MavMessage>(&spec.url)
            .await
            .map_err(|e| err(format!("cannot open MAVLink `{}`: {e}", spec.url)))?;
        let conn: Conn = Arc::new(conn);
        let me = MavHeader {
            system_id: u32::from(spec.system_id),
            component_id: spec.component_id,
            sequence: 0,
        };
        let (tx, rx) = mpsc::channel(4096);
        let mut tasks = Vec::new();
        let reader = conn.clone();
        let own = spec.system_id;
        tasks.push(tokio::spawn(async move {
            loop {
                match reader.recv().await {
                    Ok((h, m)) => {
                        if h.system_id == u32::from(own) {
                            continue;
                        }
                        // A full queue means nobody reads: drop rather than block the socket.
                        if tx.try_send((h, m)).is_err() && tx.is_closed() {
                            break;
                        }
                    }
                    Err(e) => {
                        tracing::warn!("MAVLink: the link closed: {e}");
                        break;
                    }
                }
            }
        }));
        let beat = conn.clone();
        let period = Duration::from_secs_f64(1.0 / spec.heartbeat_hz);
        tasks.push(tokio::spawn(async move {
            let mut every = tokio::time::interval(period);
            loop {
                every.tick().await;
                if let Err(e) = beat.send(&me, &heartbeat()).await {
                    tracing::warn!("MAVLink: cannot send HEARTBEAT: {e}");
                }
            }
        }));
        let mut hw = Self {
            conn,
            me,
            spec: spec.clone(),
            target: (spec.target_system, 1),
            rx,
            limits,
            gain: PilotGain {
                gain: spec.pilot_gain,
                throttle_gain: spec.throttle_gain,
            },
            last_command: Arc::new(Mutex::new(Instant::now())),
            status: VehicleStatus::default(),
            tick: 0,
            tasks,
            watchdog: None,
            texts: Vec::new(),
            warned_mode: false,
        };
        hw.handshake().await?;
        hw.start_watchdog();
        Ok(hw)
    }

    /// The per-axis wrench a full input gives (what commands are scaled by).
    pub fn limits(&self) -> &WrenchLimits {
        &self.limits
    }

    /// The autopilot as its newest heartbeat describes it.
    pub fn status(&self) -> VehicleStatus {
        self.status
    }

    fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.spec.connect_timeout_s)
    }

    async fn send(&self, m: &MavMessage) -> Result<(), HalError> {
        self.conn
            .send(&self.me, m)
            .await
            .map(|_| ())
            .map_err(|e| err(format!("MAVLink send to `{}`: {e}", self.spec.url)))
    }

    /// Next message from the autopilot, keeping track of heartbeats and texts.
    async fn recv_until(&mut self, deadline: Instant) -> Option<(MavHeader, MavMessage)> {
        let (h, m) = tokio::time::timeout_at(deadline.into(), self.rx.recv())
            .await
            .ok()??;
        self.note(&h, &m);
        Some((h, m))
    }

    fn note(&mut self, h: &MavHeader, m: &MavMessage) {
        let from_target = self.target.0 == 0 || h.system_id == u32::from(self.target.0);
        match m {
            MavMessage::HEARTBEAT(hb)
                if from_target && hb.mavtype != MavType::MAV_TYPE_GCS && self.target.0 != 0 =>
            {
                self.status = VehicleStatus {
                    system_id: self.target.0,
                    component_id: h.component_id,
                    armed: hb
                        .base_mode
                        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                    custom_mode: hb.custom_mode,
                    heartbeats: self.status.heartbeats + 1,
                };
            }
            MavMessage::STATUSTEXT(t) if from_target => {
                let text = t
                    .text
                    .to_str()
                    .unwrap_or("")
                    .trim_end_matches('\0')
                    .to_owned();
                tracing::info!("ArduSub: {text}");
                self.texts.push(text);
                if self.texts.len() > 8 {
                    self.texts.remove(0);
                }
            }
            _ => {}
        }
    }

    fn recent_texts(&self) -> String {
        if self.texts.is_empty() {
            String::new()
        } else {
            format!(" (ArduSub said: {})", self.texts.join("; "))
        }
    }

    async fn handshake(&mut self) -> Result<(), HalError> {
        let deadline = Instant::now() + self.timeout();
        // 1. The autopilot's heartbeat.
        let mut others = Vec::new();
        loop {
            let Some((h, m)) = self.recv_until(deadline).await else {
                let seen = if others.is_empty() {
                    "nothing".to_owned()
                } else {
                    others.join(", ")
                };
                return Err(err(format!(
                    "no ArduSub heartbeat on `{}` within {} s (heard: {seen}); is the autopilot's stream forwarded here?",
                    self.spec.url, self.spec.connect_timeout_s
                )));
            };
            let MavMessage::HEARTBEAT(hb) = m else {
                continue;
            };
            if hb.mavtype == MavType::MAV_TYPE_GCS {
                continue;
            }
            let sys = h.system_id as u8;
            if self.spec.target_system != 0 && sys != self.spec.target_system {
                others.push(format!("system {sys}"));
                continue;
            }
            if hb.autopilot != MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA
                || hb.mavtype != MavType::MAV_TYPE_SUBMARINE
            {
                return Err(err(format!(
                    "system {sys} on `{}` is {:?} on {:?}, not ArduSub (MAV_AUTOPILOT_ARDUPILOTMEGA on MAV_TYPE_SUBMARINE); refusing to drive it",
                    self.spec.url, hb.autopilot, hb.mavtype
                )));
            }
            self.target = (sys, h.component_id);
            self.status = VehicleStatus {
                system_id: sys,
                component_id: h.component_id,
                armed: hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                custom_mode: hb.custom_mode,
                heartbeats: 1,
            };
            break;
        }
        // 2. Telemetry at the rate the controller needs.
        let interval_us = 1e6 / self.spec.telemetry_hz;
        let (depth_id, depth_name) = message_id(self.spec.depth_source);
        for (id, name) in [(30, "ATTITUDE"), (depth_id, depth_name)] {
            self.command(
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [id as f32, interval_us as f32, 0.0],
                &format!("streaming {name} at {} Hz", self.spec.telemetry_hz),
            )
            .await?;
        }
        // 3. MANUAL mode, neutral sticks, arm.
        self.command(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [
                MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32,
                ardusub::MODE_MANUAL as f32,
                0.0,
            ],
            "MANUAL mode (19)",
        )
        .await?;
        self.send(&manual_control(ManualControl::NEUTRAL, self.target.0))
            .await?;
        if self.spec.arm {
            self.command(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0],
                "arming",
            )
            .await?;
        }
        *self.last_command.lock().await = Instant::now();
        tracing::info!(
            "MAVLink: ArduSub system {} on `{}`: MANUAL{}, telemetry at {} Hz",
            self.target.0,
            self.spec.url,
            if self.spec.arm {
                ", armed"
            } else {
                " (not armed by us)"
            },
            self.spec.telemetry_hz
        );
        Ok(())
    }

    /// Sends a COMMAND_LONG (resent every second while unanswered) and waits for its
    /// COMMAND_ACK; anything but ACCEPTED is an error naming `what`.
    async fn command(&mut self, cmd: MavCmd, p: [f32; 3], what: &str) -> Result<(), HalError> {
        self.command_within(cmd, p, what, self.timeout()).await
    }

    async fn command_within(
        &mut self,
        cmd: MavCmd,
        p: [f32; 3],
        what: &str,
        timeout: Duration,
    ) -> Result<(), HalError> {
        let deadline = Instant::now() + timeout;
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            command: cmd,
            target_system: self.target.0,
            target_component: self.target.1,
            confirmation: 0,
            ..COMMAND_LONG_DATA::default()
        });
        let mut attempt = 0u8;
        loop {
            self.send(&msg).await?;
            let resend = Instant::now() + Duration::from_secs(1);
            loop {
                let until = resend.min(deadline);
                match self.recv_until(until).await {
                    Some((_, MavMessage::COMMAND_ACK(a))) if a.command == cmd => {
                        return match a.result {
                            MavResult::MAV_RESULT_ACCEPTED => Ok(()),
                            MavResult::MAV_RESULT_IN_PROGRESS => continue,
                            r => {
                                // A STATUSTEXT explaining a refusal usually follows the ack.
                                let grace = Instant::now() + Duration::from_millis(300);
                                while self.recv_until(grace).await.is_some() {}
                                Err(err(format!(
                                    "{what}: ArduSub answered {r:?}{}",
                                    self.recent_texts()
                                )))
                            }
                        };
                    }
                    Some(_) => continue,
                    None => break,
                }
            }
            attempt += 1;
            if Instant::now() >= deadline {
                return Err(err(format!(
                    "{what}: no COMMAND_ACK for {cmd:?} from system {} within {:.1} s ({attempt} tries){}",
                    self.target.0,
                    timeout.as_secs_f64(),
                    self.recent_texts()
                )));
            }
        }
    }

    fn start_watchdog(&mut self) {
        let conn = self.conn.clone();
        let me = self.me;
        let last = self.last_command.clone();
        let timeout = Duration::from_secs_f64(self.spec.command_timeout_s);
        let target = self.target.0;
        self.watchdog = Some(tokio::spawn(async move {
            let mut every = tokio::time::interval(timeout / 2);
            let mut silent = false;
            loop {
                every.tick().await;
                let idle = last.lock().await.elapsed();
                if idle >= timeout {
                    if !silent {
                        tracing::warn!(
                            "MAVLink: no command for {} s: neutral sticks",
                            timeout.as_secs_f64()
                        );
                        silent = true;
                    }
                    let _ = conn
                        .send(&me, &manual_control(ManualControl::NEUTRAL, target))
                        .await;
                } else {
                    silent = false;
                }
            }
        }));
    }

    fn sample(&mut self, m: &MavMessage) -> Option<SensorSample> {
        let mut s = SensorSample::empty(self.tick, unix_s());
        match (m, self.spec.depth_source) {
            (MavMessage::ATTITUDE(a), _) => {
                s.roll_rad = Some(f64::from(a.roll));
                s.pitch_rad = Some(f64::from(a.pitch));
                s.yaw_rad = Some(f64::from(a.yaw));
                s.roll_rate_rad_s = Some(f64::from(a.rollspeed));
                s.pitch_rate_rad_s = Some(f64::from(a.pitchspeed));
                s.yaw_rate_rad_s = Some(f64::from(a.yawspeed));
            }
            (MavMessage::GLOBAL_POSITION_INT(g), DepthSource::GlobalPositionInt) => {
                s.depth_m = Some(-f64::from(g.relative_alt) / 1000.0);
            }
            (MavMessage::VFR_HUD(v), DepthSource::VfrHud) => {
                s.depth_m = Some(-f64::from(v.alt));
            }
            (MavMessage::SCALED_PRESSURE2(p), DepthSource::ScaledPressure2) => {
                let dp_pa = (f64::from(p.press_abs) - self.spec.surface_pressure_hpa) * 100.0;
                s.depth_m = Some(dp_pa / (self.spec.water_density_kg_m3 * GRAVITY_M_S2));
            }
            _ => return None,
        }
        let finite = [s.depth_m, s.roll_rad, s.pitch_rad, s.yaw_rad]
            .iter()
            .flatten()
            .all(|v| v.is_finite());
        if !finite {
            return None;
        }
        self.tick += 1;
        Some(s)
    }
}

impl Hardware for MavlinkHardware {
    async fn next_sample(&mut self) -> Result<Option<SensorSample>, HalError> {
        loop {
            let Some((h, m)) = self.rx.recv().await else {
                return Ok(None);
            };
            self.note(&h, &m);
            if h.system_id != u32::from(self.target.0) {
                continue;
            }
            if let MavMessage::HEARTBEAT(hb) = &m {
                let manual = hb.custom_mode == ardusub::MODE_MANUAL;
                let armed = hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                if (!manual || (self.spec.arm && !armed)) && !self.warned_mode {
                    tracing::warn!(
                        "ArduSub left MANUAL or disarmed (mode {}, armed {armed}): our commands have no effect until it is back",
                        hb.custom_mode
                    );
                    self.warned_mode = true;
                } else if manual && armed {
                    self.warned_mode = false;
                }
                continue;
            }
            if let Some(s) = self.sample(&m) {
                return Ok(Some(s));
            }
        }
    }

    async fn actuate(&mut self, step: &Step) -> Result<(), HalError> {
        let mc = ardusub::manual_control_for(&step.output.achieved_body, &self.limits, &self.gain);
        tracing::debug!(
            "MANUAL_CONTROL {mc:?} for wrench {:?}",
            step.output.achieved_body.as_slice()
        );
        self.send(&manual_control(mc, self.target.0)).await?;
        *self.last_command.lock().await = Instant::now();
        Ok(())
    }

    async fn stop(&mut self) -> Result<(), HalError> {
        // The watchdog would send neutral too; stop it so nothing follows the disarm.
        if let Some(t) = self.watchdog.take() {
            t.abort();
        }
        for _ in 0..3 {
            self.send(&manual_control(ManualControl::NEUTRAL, self.target.0))
                .await?;
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        if self.spec.arm {
            // Bounded well inside a service manager's stop timeout.
            let within = self.timeout().min(Duration::from_secs(3));
            self.command_within(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [0.0, 0.0, 0.0],
                "disarming",
                within,
            )
            .await
            .map_err(|e| {
                err(format!(
                    "{}; the vehicle may still be armed (neutral sticks were sent; ArduSub's FS_PILOT_INPUT disarms it)",
                    e.0
                ))
            })?;
        }
        tracing::info!(
            "MAVLink: neutral sent{}",
            if self.spec.arm { ", disarmed" } else { "" }
        );
        Ok(())
    }
}

//! The vehicle's control stack: sensor hold, the autopilot (controller + velocity estimator of
//! `shoal-control`) and thrust allocation (`shoal-dynamics`), driven by targets.
//!
//! It is the closed-loop half of `shoal_scenario::runner::VehicleController` with the path
//! taken out: whoever owns the stack decides the targets (the accepted mission, a failsafe
//! hold, an ascent). Given the targets the direct runner samples from its path, it computes
//! the same numbers bit for bit — `shoal run --transport zenoh` checks exactly that against
//! `--transport direct` for every paper scenario — so the two must change together.
//!
//! Sensor channels are held between readings (zero-order hold), as a real vehicle's driver
//! does: a control step uses the newest reading of every channel.

use nalgebra::Vector6;
use shoal_control::{Autopilot, HeldReadings, Measurement, Targets, TrackingMode};
use shoal_dynamics::ThrusterSet;
use shoal_msgs::SensorSample;

/// What one control step commands, and what the law saw (for the control report).
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Thrust per thruster, N (empty for an ideal wrench actuator).
    pub thrust_n: Vec<f64>,
    /// The body wrench the law asked for.
    pub wrench_body: Vector6<f64>,
    /// The body wrench the allocated thrusts give (= `wrench_body` for an ideal actuator).
    pub achieved_body: Vector6<f64>,
    /// Per wrench component: cut by the law's limits or by a saturated thruster serving it.
    pub saturated: [bool; 6],
    /// The pose η the law used, SI.
    pub estimate: Vector6<f64>,
    /// The rates η̇ the law used, SI.
    pub rate: Vector6<f64>,
    /// Why the controller gave up (latched: from then on the stack commands zero).
    pub fault: Option<String>,
}

impl Output {
    /// Every number finite (what the failsafe's non-finite check looks at).
    pub fn is_finite(&self) -> bool {
        self.thrust_n.iter().all(|x| x.is_finite())
            && self.wrench_body.iter().all(|x| x.is_finite())
            && self.achieved_body.iter().all(|x| x.is_finite())
    }
}

/// The newest reading of each sensor channel.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Held {
    yaw_rad: Option<f64>,
    yaw_rate_rad_s: Option<f64>,
    roll_rad: Option<f64>,
    pitch_rad: Option<f64>,
    depth_m: Option<f64>,
    position_ned_m: Option<[f64; 3]>,
    velocity_body: Option<[f64; 6]>,
}

impl Held {
    fn update(&mut self, s: &SensorSample) {
        self.yaw_rad = s.yaw_rad.or(self.yaw_rad);
        self.yaw_rate_rad_s = s.yaw_rate_rad_s.or(self.yaw_rate_rad_s);
        self.roll_rad = s.roll_rad.or(self.roll_rad);
        self.pitch_rad = s.pitch_rad.or(self.pitch_rad);
        self.depth_m = s.depth_m.or(self.depth_m);
        self.position_ned_m = s.position_ned_m.or(self.position_ned_m);
        // ν = (u, v, w, p, q, r) needs the velocity sensor's linear part and the body rates.
        if let (Some([u, v, w]), Some(p), Some(q), Some(r)) = (
            s.velocity_body_m_s,
            s.roll_rate_rad_s,
            s.pitch_rate_rad_s,
            s.yaw_rate_rad_s,
        ) {
            self.velocity_body = Some([u, v, w, p, q, r]);
        }
    }

    /// The measurement the autopilot needs, once every channel it needs has been read (the
    /// direct runner's rules: [`HeldReadings::measurement`]).
    fn measurement(&self, mode: TrackingMode) -> Option<Measurement> {
        let roll_pitch_rad = (self.roll_rad.is_some() || self.pitch_rad.is_some())
            .then(|| [self.roll_rad.unwrap_or(0.0), self.pitch_rad.unwrap_or(0.0)]);
        HeldReadings {
            yaw_rad: self.yaw_rad,
            yaw_rate_rad_s: self.yaw_rate_rad_s,
            roll_pitch_rad,
            depth_m: self.depth_m,
            position_ned_m: self.position_ned_m,
            velocity_body: self.velocity_body,
        }
        .measurement(mode)
    }
}

/// See the module docs.
#[derive(Debug, Clone)]
pub struct ControlStack {
    autopilot: Autopilot,
    /// `None` for an ideal wrench actuator.
    thrusters: Option<ThrusterSet>,
    held: Held,
    fault: Option<String>,
}

impl ControlStack {
    /// `thrusters` is `None` for an ideal wrench actuator (the paper's simulations).
    pub fn new(autopilot: Autopilot, thrusters: Option<ThrusterSet>) -> Self {
        Self {
            autopilot,
            thrusters,
            held: Held::default(),
            fault: None,
        }
    }

    pub fn mode(&self) -> TrackingMode {
        self.autopilot.config().mode
    }

    pub fn period_s(&self) -> f64 {
        self.autopilot.config().period_s
    }

    pub fn thruster_count(&self) -> usize {
        self.thrusters.as_ref().map_or(0, ThrusterSet::len)
    }

    pub fn is_ideal_wrench(&self) -> bool {
        self.thrusters.is_none()
    }

    /// The latched controller fault, if any.
    pub fn fault(&self) -> Option<&str> {
        self.fault.as_deref()
    }

    /// Takes in a sensor sample (channels without a reading keep their last value).
    pub fn observe(&mut self, sample: &SensorSample) {
        self.held.update(sample);
    }

    /// The measurement from the held readings (`None` until depth and heading were read, and
    /// in 6-DOF mode a position).
    pub fn measurement(&self) -> Option<Measurement> {
        self.held.measurement(self.mode())
    }

    /// The pose estimate η from the held readings (x, y zero without a position fix).
    pub fn pose(&self) -> Option<Vector6<f64>> {
        let m = self.measurement()?;
        Some(m.eta.unwrap_or_else(|| {
            Vector6::new(0.0, 0.0, m.depth_m, m.roll_rad, m.pitch_rad, m.yaw_rad)
        }))
    }

    /// Zero thrust (with the latched fault, if any).
    pub fn zero(&self) -> Output {
        Output {
            thrust_n: vec![0.0; self.thruster_count()],
            wrench_body: Vector6::zeros(),
            achieved_body: Vector6::zeros(),
            saturated: [false; 6],
            estimate: Vector6::zeros(),
            rate: Vector6::zeros(),
            fault: self.fault.clone(),
        }
    }

    /// One control step at `t_s` toward `targets`. Zero thrust while a needed channel has not
    /// been read yet, and for good after a controller fault.
    pub fn step(&mut self, t_s: f64, targets: &Targets) -> Output {
        if self.fault.is_some() {
            return self.zero();
        }
        let mut out = self.zero();
        let Some(m) = self.measurement() else {
            return out;
        };
        let cmd = self.autopilot.step(t_s, &m, targets);
        if let Some(f) = cmd.fault {
            self.fault = Some(format!("controller fault at t = {t_s:.2} s: {f}"));
            return self.zero();
        }
        let estimate = m.eta.unwrap_or_else(|| {
            Vector6::new(0.0, 0.0, m.depth_m, m.roll_rad, m.pitch_rad, m.yaw_rad)
        });
        allocate(self.thrusters.as_ref(), &cmd.wrench_body, &mut out);
        self.autopilot.report_applied(&out.achieved_body);
        for (o, s) in out.saturated.iter_mut().zip(cmd.saturated) {
            *o |= s;
        }
        out.estimate = estimate;
        out.rate = cmd.rate;
        out
    }
}

/// Allocates a body wrench to the thrusters (or passes it through an ideal actuator); marks a
/// component saturated when a thruster at its limit serves it.
fn allocate(thrusters: Option<&ThrusterSet>, wrench: &Vector6<f64>, out: &mut Output) {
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

//! The vehicle's control stack: sensor hold, the law (the autopilot — controller + velocity
//! estimator of `shoal-control` — or an open-loop thrust programme) and thrust allocation
//! (`shoal-dynamics`), driven by targets.
//!
//! Whoever owns the stack decides the targets (the accepted mission, a failsafe hold, an
//! ascent): the [`crate::Agent`]. This is the only code that turns sensor samples into thrust,
//! in every transport (`shoal run --transport direct`, the Zenoh tank link, a real vehicle).
//!
//! Sensor channels are held between readings (zero-order hold), as a real vehicle's driver
//! does: a control step uses the newest reading of every channel.

use nalgebra::{DVector, Vector6};
use serde::{Deserialize, Serialize};
use shoal_control::{Autopilot, HeldReadings, Measurement, Targets, TrackingMode};
use shoal_dynamics::ThrusterSet;
use shoal_msgs::{ControlReport, SensorSample};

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
    /// The control report of this output (the attachment of the thrust command on the wire).
    pub fn report(&self) -> ControlReport {
        let a = |v: &Vector6<f64>| std::array::from_fn(|i| v[i]);
        ControlReport {
            wrench_body: a(&self.wrench_body),
            achieved_body: a(&self.achieved_body),
            saturated: self.saturated,
            estimate: a(&self.estimate),
            rate: a(&self.rate),
            fault: self.fault.clone(),
        }
    }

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

/// A thrust programme: piecewise constant from each step's `t_s` on (no feedback). Times
/// count from the agent's start (`AgentSetup::agent`'s `now_s`: 0 in a tank scenario).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopProgram {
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

/// What turns readings and targets into a body wrench.
#[derive(Debug, Clone)]
enum Law {
    /// Feedback: GSTA, BBSC or PID with its estimator (`shoal_control::Autopilot`).
    Autopilot(Box<Autopilot>),
    /// A thrust programme in time; targets and readings are ignored.
    OpenLoop(OpenLoopProgram),
}

/// See the module docs.
#[derive(Debug, Clone)]
pub struct ControlStack {
    law: Law,
    /// `None` for an ideal wrench actuator.
    thrusters: Option<ThrusterSet>,
    held: Held,
    fault: Option<String>,
}

impl ControlStack {
    /// `thrusters` is `None` for an ideal wrench actuator (the paper's simulations).
    pub fn new(autopilot: Autopilot, thrusters: Option<ThrusterSet>) -> Self {
        Self::with_law(Law::Autopilot(Box::new(autopilot)), thrusters)
    }

    /// A stack that plays `program` (the tank's open-loop experiments).
    pub fn open_loop(program: OpenLoopProgram, thrusters: Option<ThrusterSet>) -> Self {
        Self::with_law(Law::OpenLoop(program), thrusters)
    }

    fn with_law(law: Law, thrusters: Option<ThrusterSet>) -> Self {
        Self {
            law,
            thrusters,
            held: Held::default(),
            fault: None,
        }
    }

    /// The tracked axes: the autopilot's mode; an open-loop programme reports depth and yaw.
    pub fn mode(&self) -> TrackingMode {
        match &self.law {
            Law::Autopilot(a) => a.config().mode,
            Law::OpenLoop(_) => TrackingMode::DepthYaw,
        }
    }

    pub fn is_open_loop(&self) -> bool {
        matches!(self.law, Law::OpenLoop(_))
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
        let measurement = self.measurement();
        let autopilot = match &mut self.law {
            Law::OpenLoop(program) => {
                play(program, self.thrusters.as_ref(), t_s, &mut out);
                return out;
            }
            Law::Autopilot(a) => a,
        };
        let Some(m) = measurement else {
            return out;
        };
        let cmd = autopilot.step(t_s, &m, targets);
        if let Some(f) = cmd.fault {
            self.fault = Some(format!("controller fault at t = {t_s:.2} s: {f}"));
            return self.zero();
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

/// The open-loop programme's command at `t_s` (the last step that has begun): a thrust per
/// thruster is saturated at each thruster's limits, a wrench is allocated. Before the first
/// step, or a thrust list on an ideal wrench actuator: zero.
fn play(program: &OpenLoopProgram, thrusters: Option<&ThrusterSet>, t_s: f64, out: &mut Output) {
    let Some(step) = program.steps.iter().rev().find(|s| s.t_s <= t_s + 1e-9) else {
        return;
    };
    match (&step.thrust_n, &step.wrench) {
        (Some(f), _) => {
            let Some(set) = thrusters else { return };
            let mut saturated = [false; 6];
            let limited: Vec<f64> = f
                .iter()
                .zip(&set.thrusters)
                .map(|(&x, t)| {
                    let y = t.saturate(x);
                    if y != x {
                        let col = t.wrench_column();
                        for (i, s) in saturated.iter_mut().enumerate() {
                            *s |= col[i].abs() > 1e-9;
                        }
                    }
                    y
                })
                .collect();
            out.wrench_body = set.wrench(&DVector::from_vec(f.clone()));
            out.achieved_body = set.wrench(&DVector::from_vec(limited.clone()));
            out.thrust_n = limited;
            out.saturated = saturated;
        }
        (None, Some(w)) => allocate(thrusters, &Vector6::from(*w), out),
        (None, None) => {}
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

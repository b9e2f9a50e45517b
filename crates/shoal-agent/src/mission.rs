//! Path assignments: validation against the vehicle's limits (ack, or nack with a reason), and
//! the accepted path's timing, targets and progress.
//!
//! A path is accepted only if, over its whole duration, every axis it drives is one the
//! vehicle controls, stays within the depth range, geofence and tilt limit, and has
//! |ẋ_d| and |ẍ_d| within the vehicle's speed and acceleration limits (the paper's
//! Assumption 1, made quantitative), and its start epoch is not further in the past than a
//! tolerance. τ = t − start_epoch_s; before the start the vehicle holds x_d(0), after
//! `duration_s` it holds x_d(duration_s).

use serde::{Deserialize, Serialize};
use shoal_msgs::{
    Ack, AgentMode, At, Axis, Error as MsgError, Kind, MissionId, MissionProgress, NackReason,
    PathAssignment, PathErrors, Pose, Validate, Violation,
};

use shoal_control::reference::angle_error;
use shoal_control::{RefSample, ReferenceSet, Targets};

use crate::error::{Error, check_positive};
use crate::failsafe::Geofence;
use crate::path::{Bounds, bounds, to_control};

/// What a vehicle can follow (a `[mission]` table of the agent's configuration).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MissionConfig {
    /// Axes the vehicle controls; a path driving any other is refused. LIRMIA III: z and yaw.
    pub axes: Vec<Axis>,
    /// Shallowest allowed depth of the path, m (0 = the surface).
    pub min_depth_m: f64,
    /// Deepest allowed depth of the path, m.
    pub max_depth_m: f64,
    /// An earth-frame box the path must stay in (NED, m).
    pub geofence: Option<Geofence>,
    /// Largest |roll| or |pitch| a path may ask for, rad.
    pub max_tilt_rad: f64,
    /// Largest |ẋ_d| on x, y, z, m/s.
    pub max_speed_m_s: f64,
    /// Largest |ẍ_d| on x, y, z, m/s².
    pub max_accel_m_s2: f64,
    /// Largest |ẋ_d| on roll, pitch, yaw, rad/s.
    pub max_rate_rad_s: f64,
    /// Largest |ẍ_d| on roll, pitch, yaw, rad/s².
    pub max_angular_accel_rad_s2: f64,
    /// How far in the past a start epoch may be, s (a path that should have started a moment
    /// ago is still tracked, from where it is now).
    pub start_tolerance_s: f64,
    /// How far in the future a start epoch may be, s.
    pub max_start_lead_s: f64,
}

impl Default for MissionConfig {
    /// LIRMIA III-like: depth and yaw, 10 m, 0.5 m/s, 1 rad/s. The paper's references need
    /// 0.16 m/s (depth sine) and 0.27 rad/s (yaw sine).
    fn default() -> Self {
        Self {
            axes: vec![Axis::Z, Axis::Yaw],
            min_depth_m: 0.0,
            max_depth_m: 10.0,
            geofence: None,
            max_tilt_rad: 0.8,
            max_speed_m_s: 0.5,
            max_accel_m_s2: 0.5,
            max_rate_rad_s: 1.0,
            max_angular_accel_rad_s2: 2.0,
            start_tolerance_s: 1.0,
            max_start_lead_s: 3600.0,
        }
    }
}

impl MissionConfig {
    /// Checks every number; errors name the field.
    pub fn validate(&self) -> Result<(), Error> {
        for (f, v) in [
            ("mission.max_tilt_rad", self.max_tilt_rad),
            ("mission.max_speed_m_s", self.max_speed_m_s),
            ("mission.max_accel_m_s2", self.max_accel_m_s2),
            ("mission.max_rate_rad_s", self.max_rate_rad_s),
            (
                "mission.max_angular_accel_rad_s2",
                self.max_angular_accel_rad_s2,
            ),
            ("mission.max_start_lead_s", self.max_start_lead_s),
        ] {
            check_positive(f, v)?;
        }
        if !(self.start_tolerance_s.is_finite() && self.start_tolerance_s >= 0.0) {
            return Err(Error::config(
                "mission.start_tolerance_s",
                "must be a finite number >= 0",
            ));
        }
        if !(self.min_depth_m.is_finite()
            && self.max_depth_m.is_finite()
            && self.min_depth_m < self.max_depth_m)
        {
            return Err(Error::config(
                "mission.max_depth_m",
                format!(
                    "must be finite and above min_depth_m ({}), got {}",
                    self.min_depth_m, self.max_depth_m
                ),
            ));
        }
        if self.axes.is_empty() {
            return Err(Error::config("mission.axes", "lists no axis"));
        }
        Ok(())
    }
}

/// A refused assignment (or command): the machine-readable reason and a sentence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rejection {
    pub reason: NackReason,
    pub detail: String,
}

impl Rejection {
    fn new(reason: NackReason, detail: impl Into<String>) -> Self {
        Self {
            reason,
            detail: detail.into(),
        }
    }
}

impl From<Violation> for Rejection {
    fn from(v: Violation) -> Self {
        match v {
            Violation::NonFinite { field, value } => Rejection::new(
                NackReason::NonFinite,
                format!("field `{field}` is not finite ({value})"),
            ),
            Violation::Invalid { field, problem } => {
                Rejection::new(NackReason::Malformed, format!("field `{field}`: {problem}"))
            }
        }
    }
}

/// The nack reason for a request that [`shoal_msgs::decode`] or [`shoal_msgs::Inbox`] refused.
pub fn nack_for(err: &MsgError) -> Rejection {
    let reason = match err {
        MsgError::VersionMismatch { .. } => NackReason::Version,
        MsgError::Replayed { .. } | MsgError::SequenceJump { .. } => NackReason::Replayed,
        MsgError::Stale { .. } | MsgError::FromFuture { .. } => NackReason::Stale,
        MsgError::WrongSender { .. } => NackReason::WrongSender,
        MsgError::NonFinite { .. } => NackReason::NonFinite,
        _ => NackReason::Malformed,
    };
    Rejection::new(reason, err.to_string())
}

/// The reply to a request of `request_kind` with sequence number `request_seq` (0 when the
/// request could not be decoded at all).
pub fn ack(
    request_kind: Kind,
    request_seq: u64,
    mission_id: Option<MissionId>,
    verdict: Result<(), &Rejection>,
) -> Ack {
    match verdict {
        Ok(()) => Ack {
            request_kind,
            request_seq,
            mission_id,
            accepted: true,
            reason: None,
            detail: String::new(),
        },
        Err(r) => Ack {
            request_kind,
            request_seq,
            mission_id,
            accepted: false,
            reason: Some(r.reason),
            detail: r
                .detail
                .chars()
                .take(shoal_msgs::MAX_DETAIL_LEN / 4)
                .collect(),
        },
    }
}

/// An accepted path assignment.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    assignment: PathAssignment,
    references: ReferenceSet,
    axes: Vec<Axis>,
}

impl Assignment {
    /// Validates `assignment` at time `now_s` against `config`.
    pub fn accept(
        assignment: PathAssignment,
        config: &MissionConfig,
        now_s: f64,
    ) -> Result<Self, Rejection> {
        assignment.validate(At::root("path"))?;
        let start = assignment.start_epoch_s;
        if !now_s.is_finite() {
            return Err(Rejection::new(
                NackReason::Stale,
                format!("the agent's clock is not finite ({now_s})"),
            ));
        }
        if start < now_s - config.start_tolerance_s {
            return Err(Rejection::new(
                NackReason::StartInPast,
                format!(
                    "start epoch {start} s is {} s before now ({now_s} s); tolerance {} s",
                    now_s - start,
                    config.start_tolerance_s
                ),
            ));
        }
        if start > now_s + config.max_start_lead_s {
            return Err(Rejection::new(
                NackReason::StartTooLate,
                format!(
                    "start epoch {start} s is {} s after now ({now_s} s); at most {} s ahead",
                    start - now_s,
                    config.max_start_lead_s
                ),
            ));
        }
        let duration = assignment.duration_s;
        let mut references = ReferenceSet::default();
        let mut axes = Vec::new();
        for (axis, reference) in assignment.axes.iter() {
            if !config.axes.contains(&axis) {
                return Err(Rejection::new(
                    NackReason::UnsupportedAxis,
                    format!(
                        "axis `{axis}` is not controlled by this vehicle (controls {:?})",
                        config.axes.iter().map(|a| a.name()).collect::<Vec<_>>()
                    ),
                ));
            }
            let r = to_control(reference).map_err(|e| {
                Rejection::new(NackReason::Malformed, format!("axis `{axis}`: {e}"))
            })?;
            let b = bounds(&r, duration).map_err(|e| {
                Rejection::new(NackReason::Malformed, format!("axis `{axis}`: {e}"))
            })?;
            check_axis(axis, &b, config)?;
            *slot(&mut references, axis) = Some(r);
            axes.push(axis);
        }
        Ok(Self {
            assignment,
            references,
            axes,
        })
    }

    pub fn id(&self) -> &MissionId {
        &self.assignment.mission_id
    }

    pub fn assignment(&self) -> &PathAssignment {
        &self.assignment
    }

    /// τ at `now_s`, clamped to [0, duration_s].
    pub fn tau_s(&self, now_s: f64) -> f64 {
        (now_s - self.assignment.start_epoch_s).clamp(0.0, self.assignment.duration_s)
    }

    /// Waiting before the start epoch, Tracking during the path, Done after it.
    pub fn mode(&self, now_s: f64) -> AgentMode {
        let tau = now_s - self.assignment.start_epoch_s;
        if tau < 0.0 {
            AgentMode::Waiting
        } else if tau < self.assignment.duration_s {
            AgentMode::Tracking
        } else {
            AgentMode::Done
        }
    }

    /// The axes the path drives.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// x_d, ẋ_d, ẍ_d of every axis at `now_s`, for [`shoal_control::Autopilot::step`]. Outside
    /// the path's time span the end value is held with zero rate and acceleration; axes the path
    /// does not drive are zero.
    pub fn targets(&self, now_s: f64) -> Targets {
        let mut t = self.references.sample(self.tau_s(now_s));
        if self.mode(now_s) != AgentMode::Tracking {
            for s in &mut t.axes {
                *s = RefSample::hold(s.value);
            }
        }
        t
    }

    /// e = x_d − x for every axis the path drives and the pose knows (angles wrapped to
    /// (−π, π]).
    pub fn tracking_error(&self, now_s: f64, pose: &Pose) -> PathErrors {
        let mut e = PathErrors::default();
        let targets = self.targets(now_s);
        for &axis in &self.axes {
            let target = targets.axes[axis.index()];
            let actual = match axis {
                Axis::X => pose.north_m,
                Axis::Y => pose.east_m,
                Axis::Z => Some(pose.depth_m),
                Axis::Roll => Some(pose.roll_rad),
                Axis::Pitch => Some(pose.pitch_rad),
                Axis::Yaw => Some(pose.yaw_rad),
            };
            let err = actual.map(|x| {
                if axis.is_angle() {
                    angle_error(target.value, x)
                } else {
                    target.value - x
                }
            });
            e.set(axis, err.filter(|v| v.is_finite()));
        }
        e
    }

    /// The progress report for telemetry.
    pub fn progress(&self, now_s: f64, pose: &Pose) -> MissionProgress {
        let elapsed_s = self.tau_s(now_s);
        let duration_s = self.assignment.duration_s;
        MissionProgress {
            mission_id: self.assignment.mission_id.clone(),
            elapsed_s,
            duration_s,
            fraction: (elapsed_s / duration_s).clamp(0.0, 1.0),
            tracking_error: self.tracking_error(now_s, pose),
        }
    }
}

fn slot(set: &mut ReferenceSet, axis: Axis) -> &mut Option<shoal_control::Reference> {
    match axis {
        Axis::X => &mut set.x,
        Axis::Y => &mut set.y,
        Axis::Z => &mut set.z,
        Axis::Roll => &mut set.roll,
        Axis::Pitch => &mut set.pitch,
        Axis::Yaw => &mut set.yaw,
    }
}

fn check_axis(axis: Axis, b: &Bounds, c: &MissionConfig) -> Result<(), Rejection> {
    if ![b.min_value, b.max_value, b.max_rate, b.max_accel]
        .iter()
        .all(|v| v.is_finite())
    {
        return Err(Rejection::new(
            NackReason::NonFinite,
            format!("axis `{axis}`: the path's values or derivatives overflow"),
        ));
    }
    let range = |lo: f64, hi: f64| b.min_value >= lo && b.max_value <= hi;
    let out_of = |reason, what: &str, lo: f64, hi: f64| {
        Err(Rejection::new(
            reason,
            format!(
                "axis `{axis}` spans [{}, {}] {}, outside the allowed {what} [{lo}, {hi}]",
                b.min_value,
                b.max_value,
                axis.unit()
            ),
        ))
    };
    if axis == Axis::Z && !range(c.min_depth_m, c.max_depth_m) {
        return out_of(
            NackReason::DepthLimit,
            "depth",
            c.min_depth_m,
            c.max_depth_m,
        );
    }
    if let Some(g) = &c.geofence {
        let box_range = match axis {
            Axis::X => Some(g.north_m),
            Axis::Y => Some(g.east_m),
            Axis::Z => Some(g.depth_m),
            _ => None,
        };
        if let Some([lo, hi]) = box_range
            && !range(lo, hi)
        {
            return out_of(NackReason::Geofence, "geofence", lo, hi);
        }
    }
    if matches!(axis, Axis::Roll | Axis::Pitch) && !range(-c.max_tilt_rad, c.max_tilt_rad) {
        return out_of(
            NackReason::AttitudeLimit,
            "tilt",
            -c.max_tilt_rad,
            c.max_tilt_rad,
        );
    }
    let (max_rate, max_accel, unit) = if axis.is_angle() {
        (c.max_rate_rad_s, c.max_angular_accel_rad_s2, "rad")
    } else {
        (c.max_speed_m_s, c.max_accel_m_s2, "m")
    };
    if b.max_rate > max_rate {
        return Err(Rejection::new(
            NackReason::SpeedLimit,
            format!(
                "axis `{axis}`: |dx_d/dt| reaches {} {unit}/s, limit {max_rate} {unit}/s",
                b.max_rate
            ),
        ));
    }
    if b.max_accel > max_accel {
        return Err(Rejection::new(
            NackReason::AccelerationLimit,
            format!(
                "axis `{axis}`: |d2x_d/dt2| reaches {} {unit}/s2, limit {max_accel} {unit}/s2",
                b.max_accel
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_msgs::{PathAxes, Reference};
    use std::f64::consts::PI;

    fn depth_sine(amplitude: f64, period_s: f64) -> Reference {
        Reference::Sine {
            offset: 2.0,
            amplitude,
            period_s,
            phase_rad: 0.0,
        }
    }

    fn assignment(axes: PathAxes, start: f64) -> PathAssignment {
        PathAssignment {
            mission_id: MissionId::new("m1").unwrap(),
            start_epoch_s: start,
            duration_s: 60.0,
            axes,
        }
    }

    fn paper_paths() -> PathAxes {
        PathAxes {
            z: Some(depth_sine(0.5, 20.0)),
            yaw: Some(Reference::Sine {
                offset: 100f64.to_radians(),
                amplitude: 50f64.to_radians(),
                period_s: 20.0,
                phase_rad: 0.0,
            }),
            ..PathAxes::default()
        }
    }

    fn reason(axes: PathAxes, start: f64, now: f64, c: &MissionConfig) -> (NackReason, String) {
        let r = Assignment::accept(assignment(axes, start), c, now).unwrap_err();
        (r.reason, r.detail)
    }

    #[test]
    fn defaults_are_valid_and_strict() {
        MissionConfig::default().validate().unwrap();
        let c: MissionConfig =
            toml::from_str("axes = [\"x\", \"y\", \"z\"]\nmax_speed_m_s = 2.0").unwrap();
        assert_eq!(c.axes, [Axis::X, Axis::Y, Axis::Z]);
        assert!(toml::from_str::<MissionConfig>("max_speed = 2.0").is_err());
        let bad = MissionConfig {
            max_depth_m: -1.0,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("max_depth_m")
        );
    }

    #[test]
    fn accepts_the_papers_references() {
        let m = Assignment::accept(
            assignment(paper_paths(), 10.0),
            &MissionConfig::default(),
            9.0,
        )
        .unwrap();
        assert_eq!(m.id().as_str(), "m1");
        assert_eq!(m.mode(9.0), AgentMode::Waiting);
        assert_eq!(m.mode(10.0), AgentMode::Tracking);
        assert_eq!(m.mode(70.0), AgentMode::Done);
        // The path's own start may be a little in the past.
        Assignment::accept(
            assignment(paper_paths(), 10.0),
            &MissionConfig::default(),
            10.9,
        )
        .unwrap();
    }

    #[test]
    fn refuses_with_a_reason() {
        let c = MissionConfig::default();
        let z = |r| PathAxes {
            z: Some(r),
            ..PathAxes::default()
        };
        let cases: Vec<(PathAxes, f64, NackReason, &str)> = vec![
            (paper_paths(), 0.0, NackReason::StartInPast, "before now"),
            (paper_paths(), 1e5, NackReason::StartTooLate, "after now"),
            (
                PathAxes {
                    roll: Some(Reference::Constant { value: 0.0 }),
                    ..PathAxes::default()
                },
                10.0,
                NackReason::UnsupportedAxis,
                "`roll`",
            ),
            (
                z(Reference::Constant { value: 12.0 }),
                10.0,
                NackReason::DepthLimit,
                "depth",
            ),
            (
                z(Reference::Constant { value: -0.5 }),
                10.0,
                NackReason::DepthLimit,
                "[-0.5, -0.5]",
            ),
            (z(depth_sine(1.0, 2.0)), 10.0, NackReason::SpeedLimit, "m/s"),
            (
                z(depth_sine(0.05, 1.0)),
                10.0,
                NackReason::AccelerationLimit,
                "m/s2",
            ),
            (
                z(Reference::Ramp {
                    value_at_zero: 1.0,
                    slope_per_s: 0.2,
                }),
                10.0,
                NackReason::DepthLimit,
                "[1, 13]",
            ),
            (
                z(Reference::Constant { value: f64::NAN }),
                10.0,
                NackReason::NonFinite,
                "path.axes.z.value",
            ),
            (
                z(Reference::PiecewiseLinear {
                    knots: vec![[0.0, 1.0], [0.0, 2.0]],
                }),
                10.0,
                NackReason::Malformed,
                "strictly increase",
            ),
        ];
        for (axes, start, want, text) in cases {
            let (got, detail) = reason(axes.clone(), start, 10.0, &c);
            assert_eq!(got, want, "{axes:?}: {detail}");
            assert!(detail.contains(text), "{detail}");
        }
    }

    #[test]
    fn geofence_and_tilt() {
        let c = MissionConfig {
            axes: Axis::ALL.to_vec(),
            geofence: Some(Geofence {
                north_m: [-2.0, 2.0],
                east_m: [-2.0, 2.0],
                depth_m: [0.0, 3.0],
            }),
            ..Default::default()
        };
        let (r, _) = reason(
            PathAxes {
                x: Some(Reference::Sine {
                    offset: 1.5,
                    amplitude: 1.0,
                    period_s: 60.0,
                    phase_rad: 0.0,
                }),
                ..PathAxes::default()
            },
            10.0,
            10.0,
            &c,
        );
        assert_eq!(r, NackReason::Geofence);
        let (r, _) = reason(
            PathAxes {
                pitch: Some(Reference::Constant { value: 1.0 }),
                ..PathAxes::default()
            },
            10.0,
            10.0,
            &c,
        );
        assert_eq!(r, NackReason::AttitudeLimit);
    }

    #[test]
    fn targets_hold_outside_the_path_and_progress_reports() {
        let m = Assignment::accept(
            assignment(
                PathAxes {
                    z: Some(Reference::PiecewiseLinear {
                        knots: vec![[0.0, 0.0], [60.0, 4.0]],
                    }),
                    yaw: Some(Reference::Constant { value: PI - 0.1 }),
                    ..PathAxes::default()
                },
                10.0,
            ),
            &MissionConfig::default(),
            10.0,
        )
        .unwrap();
        let z = |t| m.targets(t).axes[Axis::Z.index()];
        assert_eq!(z(5.0), RefSample::hold(0.0));
        let mid = z(40.0);
        assert!((mid.value - 2.0).abs() < 1e-12 && (mid.rate - 1.0 / 15.0).abs() < 1e-15);
        assert_eq!(z(100.0), RefSample::hold(4.0));

        let pose = Pose {
            north_m: None,
            east_m: None,
            depth_m: 1.5,
            roll_rad: 0.0,
            pitch_rad: 0.0,
            yaw_rad: -PI + 0.1,
        };
        let p = m.progress(40.0, &pose);
        assert_eq!((p.elapsed_s, p.duration_s, p.fraction), (30.0, 60.0, 0.5));
        assert!((p.tracking_error.z.unwrap() - 0.5).abs() < 1e-12);
        // ψ_d = π − 0.1, ψ = −π + 0.1: the short way round is −0.2 rad, not 2π − 0.2.
        assert!(
            (p.tracking_error.yaw.unwrap() + 0.2).abs() < 1e-12,
            "{:?}",
            p.tracking_error
        );
        assert_eq!(p.tracking_error.x, None);
        p.validate(At::root("p")).unwrap();
        assert_eq!(m.progress(0.0, &pose).fraction, 0.0);
        assert_eq!(m.progress(1e6, &pose).fraction, 1.0);
    }

    #[test]
    fn acks_and_nacks() {
        let id = MissionId::new("m1").unwrap();
        let a = ack(Kind::PathAssignment, 4, Some(id.clone()), Ok(()));
        assert!(a.accepted && a.reason.is_none());
        a.validate(At::root("ack")).unwrap();
        let r = Rejection::new(NackReason::DepthLimit, "too deep");
        let n = ack(Kind::PathAssignment, 4, Some(id), Err(&r));
        assert_eq!(
            (n.accepted, n.reason),
            (false, Some(NackReason::DepthLimit))
        );
        n.validate(At::root("ack")).unwrap();

        let e = shoal_msgs::decode::<shoal_msgs::PathAssignment>(b"{\"v\":9}").unwrap_err();
        assert_eq!(nack_for(&e).reason, NackReason::Version);
        let e = shoal_msgs::decode::<shoal_msgs::PathAssignment>(b"garbage").unwrap_err();
        assert_eq!(nack_for(&e).reason, NackReason::Malformed);
    }
}

//! One example message of each kind, on its key: the examples of `docs/protocol.md` (a test
//! checks the document against them), the seeds of the fuzz tests and the inputs of the codec
//! benchmark.

use crate::envelope::{Header, Kind, Message, encode};
use crate::id::{FleetId, MissionId, NodeId, VehicleId};
use crate::keys::{Key, ShoreTopic, TankTopic, VehicleTopic};
use crate::messages::*;
use crate::reference::{PathAxes, Reference};

/// The fleet of the examples.
pub fn fleet() -> FleetId {
    FleetId::new("tank1").expect("valid id")
}

/// The vehicle of the examples.
pub fn vehicle() -> VehicleId {
    VehicleId::new("lirmia3-a").expect("valid id")
}

fn header(sender: NodeId, seq: u64, t_s: f64) -> Header {
    // Examples carry no session id (`boot` is optional on the wire).
    Header {
        sender,
        boot: 0,
        seq,
        t_s,
    }
}

pub fn sensor_sample() -> SensorSample {
    SensorSample {
        tick: 42,
        t_s: 7.56,
        depth_m: Some(1.9731),
        roll_rad: Some(0.0123),
        pitch_rad: Some(-0.0045),
        yaw_rad: Some(1.6406),
        roll_rate_rad_s: None,
        pitch_rate_rad_s: None,
        yaw_rate_rad_s: Some(0.2711),
        position_ned_m: None,
        velocity_body_m_s: None,
    }
}

pub fn thrust_command() -> ThrustCommand {
    ThrustCommand {
        tick: 42,
        t_s: 7.56,
        actuation: Actuation::ThrustN(vec![3.25, 3.25, -1.5, 1.5]),
    }
}

pub fn wrench_command() -> ThrustCommand {
    ThrustCommand {
        tick: 42,
        t_s: 7.56,
        actuation: Actuation::Wrench(Wrench {
            force_body_n: [0.0, 0.0, 12.5],
            torque_body_n_m: [0.0, 0.0, -0.8],
        }),
    }
}

pub fn vehicle_state() -> VehicleState {
    VehicleState {
        mode: AgentMode::Tracking,
        pose: Pose {
            north_m: None,
            east_m: None,
            depth_m: 1.9731,
            roll_rad: 0.0123,
            pitch_rad: -0.0045,
            yaw_rad: 1.6406,
        },
        pose_rate: PoseRate {
            north_m_s: None,
            east_m_s: None,
            depth_m_s: Some(0.1512),
            roll_rad_s: None,
            pitch_rad_s: None,
            yaw_rad_s: Some(0.2711),
        },
    }
}

pub fn mission_id() -> MissionId {
    MissionId::new("depth-yaw-sine-1").expect("valid id")
}

pub fn telemetry() -> Telemetry {
    Telemetry {
        mode: AgentMode::Tracking,
        failsafe: FailsafeMode::Nominal,
        mission: Some(MissionProgress {
            mission_id: mission_id(),
            elapsed_s: 7.56,
            duration_s: 60.0,
            fraction: 0.126,
            tracking_error: PathErrors {
                z: Some(0.0213),
                yaw: Some(-0.0311),
                ..PathErrors::default()
            },
        }),
        thrust_n: vec![3.25, 3.25, -1.5, 1.5],
        missed_deadlines: 0,
        sensor_age_s: Some(0.004),
        saturated_axes: Vec::new(),
        actuator_fault: None,
    }
}

pub fn clock() -> Clock {
    Clock {
        tick: 42,
        t_s: 7.56,
        dt_s: 0.18,
        lockstep: true,
    }
}

/// The paper's depth and yaw sines (§5), starting at t = 10 s for 60 s.
pub fn path_assignment() -> PathAssignment {
    PathAssignment {
        mission_id: mission_id(),
        start_epoch_s: 10.0,
        duration_s: 60.0,
        axes: PathAxes {
            z: Some(Reference::Sine {
                offset: 2.0,
                amplitude: 0.5,
                period_s: 20.0,
                phase_rad: 0.0,
            }),
            yaw: Some(Reference::Sine {
                offset: 100f64.to_radians(),
                amplitude: 50f64.to_radians(),
                period_s: 20.0,
                phase_rad: 0.0,
            }),
            ..PathAxes::default()
        },
    }
}

/// The paper's depth profile (eq. 59) as a piecewise-linear path.
pub fn depth_profile_assignment() -> PathAssignment {
    PathAssignment {
        mission_id: MissionId::new("depth-profile-1").expect("valid id"),
        start_epoch_s: 10.0,
        duration_s: 160.0,
        axes: PathAxes {
            z: Some(Reference::PiecewiseLinear {
                knots: vec![
                    [0.0, 0.0],
                    [60.0, 4.0],
                    [70.0, 4.0],
                    [90.0, 2.5],
                    [100.0, 2.5],
                    [120.0, 1.0],
                    [130.0, 1.0],
                    [150.0, 0.0],
                ],
            }),
            yaw: Some(Reference::Constant { value: 1.2 }),
            ..PathAxes::default()
        },
    }
}

pub fn ack() -> Ack {
    Ack {
        request_kind: Kind::PathAssignment,
        request_seq: 3,
        mission_id: Some(mission_id()),
        accepted: true,
        reason: None,
        detail: String::new(),
    }
}

pub fn nack() -> Ack {
    Ack {
        request_kind: Kind::PathAssignment,
        request_seq: 4,
        mission_id: Some(mission_id()),
        accepted: false,
        reason: Some(NackReason::DepthLimit),
        detail: "axis `z` spans [1.5, 12.5] m, outside the allowed depth [0, 10]".into(),
    }
}

pub fn command() -> Command {
    Command {
        command: CommandKind::Hold,
    }
}

pub fn heartbeat() -> Heartbeat {
    Heartbeat {
        role: Role::Shore,
        period_s: 1.0,
    }
}

pub fn failsafe_transition() -> FailsafeTransition {
    FailsafeTransition {
        from: FailsafeMode::Nominal,
        to: FailsafeMode::Hold,
        cause: FailsafeCause::ShoreLinkLost,
        alarm: false,
        active: vec![FailsafeCause::ShoreLinkLost],
        detail: "no shore heartbeat for more than 5 s".into(),
    }
}

/// A named example: its kind, its key and its encoded bytes.
#[derive(Debug, Clone)]
pub struct Example {
    pub name: &'static str,
    pub kind: Kind,
    pub key: Key,
    pub bytes: Vec<u8>,
}

fn example<M: Message>(name: &'static str, key: Key, header: Header, body: M) -> Example {
    Example {
        name,
        kind: M::KIND,
        key,
        bytes: encode(&header, &body).expect("examples are valid"),
    }
}

/// Every example, encoded, in the order of `docs/protocol.md`.
pub fn all() -> Vec<Example> {
    let (f, v) = (fleet(), vehicle());
    let veh = || NodeId::from(&v);
    let vk = |t| Key::vehicle(&f, &v, t);
    let tk = |t| Key::tank(&f, &v, t);
    let shore = NodeId::shore;
    vec![
        example(
            "vehicle_state",
            vk(VehicleTopic::State),
            header(veh(), 1201, 7.56),
            vehicle_state(),
        ),
        example(
            "telemetry",
            vk(VehicleTopic::Telemetry),
            header(veh(), 121, 7.56),
            telemetry(),
        ),
        example(
            "failsafe_transition",
            vk(VehicleTopic::Failsafe),
            header(veh(), 2, 95.1),
            failsafe_transition(),
        ),
        example(
            "path_assignment",
            vk(VehicleTopic::Path),
            header(shore(), 3, 9.0),
            path_assignment(),
        ),
        example(
            "path_assignment_profile",
            vk(VehicleTopic::Path),
            header(shore(), 5, 9.0),
            depth_profile_assignment(),
        ),
        example(
            "ack",
            vk(VehicleTopic::Path),
            header(veh(), 1, 9.001),
            ack(),
        ),
        example(
            "nack",
            vk(VehicleTopic::Path),
            header(veh(), 2, 9.5),
            nack(),
        ),
        example(
            "command",
            vk(VehicleTopic::Cmd),
            header(shore(), 7, 12.5),
            command(),
        ),
        example(
            "sensor_sample",
            tk(TankTopic::Sensors),
            header(NodeId::tank(), 43, 7.56),
            sensor_sample(),
        ),
        example(
            "thrust_command",
            tk(TankTopic::Thrust),
            header(veh(), 43, 7.56),
            thrust_command(),
        ),
        example(
            "thrust_command_wrench",
            tk(TankTopic::Thrust),
            header(veh(), 44, 7.74),
            wrench_command(),
        ),
        example(
            "heartbeat",
            Key::shore(&f, ShoreTopic::Heartbeat),
            header(shore(), 88, 88.0),
            heartbeat(),
        ),
        example(
            "clock",
            Key::clock(&f),
            header(NodeId::tank(), 43, 7.56),
            clock(),
        ),
    ]
}

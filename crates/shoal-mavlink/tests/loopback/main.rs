//! The agent's backend against the tank's simulated ArduSub, both real, on a loopback UDP
//! port: handshake, telemetry in, thrust out, and what happens when the agent goes quiet or
//! away. Every wait is bounded.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use nalgebra::Vector6;
use shoal_agent::file::MavlinkSpec;
use shoal_agent::{Hardware, Output, Step};
use shoal_dynamics::VehicleParams;
use shoal_mavlink::vehicle::SimVehicleConfig;
use shoal_mavlink::{MavlinkHardware, SimVehicle};
use shoal_msgs::{Actuation, SensorSample, ThrustCommand, Wrench};

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("free udp port")
        .port()
}

fn heavy() -> VehicleParams {
    VehicleParams::builtin("bluerov2-heavy").expect("built-in")
}

/// A control step asking for the body wrench `w`.
fn step(w: Vector6<f64>) -> Step {
    Step {
        command: ThrustCommand {
            tick: 0,
            t_s: 0.0,
            actuation: Actuation::Wrench(Wrench {
                force_body_n: [w[0], w[1], w[2]],
                torque_body_n_m: [w[3], w[4], w[5]],
            }),
        },
        output: Output {
            thrust_n: Vec::new(),
            wrench_body: w,
            achieved_body: w,
            saturated: [false; 6],
            estimate: Vector6::zeros(),
            rate: Vector6::zeros(),
            fault: None,
        },
        transitions: Vec::new(),
    }
}

/// Polls `f` every 20 ms until it holds, at most `within`.
async fn eventually(what: &str, within: Duration, mut f: impl FnMut() -> bool) {
    let end = Instant::now() + within;
    while !f() {
        assert!(Instant::now() < end, "not within {within:?}: {what}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

async fn pair(pilot_timeout_s: f64, command_timeout_s: f64) -> (SimVehicle, MavlinkHardware) {
    let port = free_port();
    let sim = SimVehicle::open(
        SimVehicleConfig {
            pilot_timeout_s,
            ..SimVehicleConfig::new(format!("udpout:127.0.0.1:{port}"), 1)
        },
        &heavy(),
    )
    .await
    .expect("sim vehicle");
    let mut s = SensorSample::empty(0, 0.0);
    s.depth_m = Some(1.25);
    s.yaw_rad = Some(0.5);
    s.roll_rad = Some(0.0);
    s.pitch_rad = Some(0.0);
    sim.observe(&s);
    let spec = MavlinkSpec {
        url: format!("udpin:127.0.0.1:{port}"),
        connect_timeout_s: 10.0,
        command_timeout_s,
        ..MavlinkSpec::default()
    };
    let hw = MavlinkHardware::connect(&spec, &heavy())
        .await
        .expect("handshake with the simulated ArduSub");
    (sim, hw)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn handshake_telemetry_and_thrust_in_the_right_direction() {
    let (sim, mut hw) = pair(3.0, 5.0).await;
    let st = sim.stats();
    assert!(st.armed && st.custom_mode == 19, "{st:?}");
    assert_eq!(hw.status().system_id, 1);
    // Telemetry: depth (GLOBAL_POSITION_INT, mm) and heading (ATTITUDE) as the tank read them.
    let (mut depth, mut yaw) = (None, None);
    let end = Instant::now() + Duration::from_secs(10);
    while depth.is_none() || yaw.is_none() {
        let s = tokio::time::timeout_at(end.into(), hw.next_sample())
            .await
            .expect("telemetry within 10 s")
            .expect("no hardware error")
            .expect("link open");
        depth = depth.or(s.depth_m);
        yaw = yaw.or(s.yaw_rad);
    }
    assert!((depth.unwrap() - 1.25).abs() <= 1e-3, "{depth:?}");
    assert!((yaw.unwrap() - 0.5).abs() <= 1e-6, "{yaw:?}");
    // Down and clockwise: +Z force and +N moment come out of the simulated thrusters.
    hw.actuate(&step(Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 2.0)))
        .await
        .unwrap();
    eventually(
        "thrust after MANUAL_CONTROL",
        Duration::from_secs(5),
        || {
            let w = sim.wrench(&sim.thrust_n());
            w[2] > 10.0 && w[5] > 1.0
        },
    )
    .await;
    let w = sim.wrench(&sim.thrust_n());
    assert!((w[2] - 20.0).abs() < 1.0 && (w[5] - 2.0).abs() < 0.2, "{w}");
    // Stop: neutral, then disarmed.
    hw.stop().await.expect("neutral and disarm acknowledged");
    assert!(!sim.stats().armed);
    assert!(sim.thrust_n().iter().all(|&f| f == 0.0));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_control_loop_gets_neutral_and_a_vanished_agent_a_disarm() {
    // The backend's watchdog: commands stop for 0.3 s → neutral, still armed.
    let (sim, mut hw) = pair(1.0, 0.3).await;
    hw.actuate(&step(Vector6::new(0.0, 0.0, -30.0, 0.0, 0.0, 0.0)))
        .await
        .unwrap();
    eventually("thrust", Duration::from_secs(5), || {
        sim.wrench(&sim.thrust_n())[2] < -10.0
    })
    .await;
    eventually(
        "neutral from the backend's watchdog",
        Duration::from_secs(5),
        || sim.thrust_n().iter().all(|&f| f == 0.0),
    )
    .await;
    assert!(sim.stats().armed && sim.stats().failsafes.is_empty());
    // SIGKILL: the backend vanishes without a word; ArduSub's pilot-input failsafe (1 s
    // here) disarms the vehicle.
    hw.actuate(&step(Vector6::new(0.0, 0.0, -30.0, 0.0, 0.0, 0.0)))
        .await
        .unwrap();
    eventually("thrust again", Duration::from_secs(5), || {
        sim.wrench(&sim.thrust_n())[2] < -10.0
    })
    .await;
    drop(hw);
    eventually("the pilot-input failsafe", Duration::from_secs(10), || {
        sim.thrust_n().iter().all(|&f| f == 0.0) && !sim.stats().armed
    })
    .await;
    let st = sim.stats();
    assert!(
        st.failsafes.iter().any(|f| f.contains("pilot input")),
        "{st:?}"
    );
}

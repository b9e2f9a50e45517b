//! `shoal tank --mavlink ID=URL`: the tank's vehicles behind ArduSub-like MAVLink endpoints
//! ([`shoal_mavlink::SimVehicle`]), in real time.
//!
//! Each vehicle's agent (`shoal agent`, `[hardware] kind = "mavlink"`) connects as a ground
//! station, does the ArduSub handshake and flies it with MANUAL_CONTROL; paths still come over
//! Zenoh. The tank:
//! 1. opens every endpoint and sends telemetry of the vehicles' first readings;
//! 2. waits (bounded) for every agent's liveliness token;
//! 3. assigns the scenario paths (unless a shore does) to start one second later, on the
//!    Unix clock the agents run on;
//! 4. ticks the world every `tick_s` of wall time from then: newest readings out as
//!    telemetry, each vehicle's thrust from its newest MANUAL_CONTROL through ArduSub's mixer,
//!    physics on. A late tick is caught up at once, so tank time keeps to the wall clock.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use shoal_link::wait_alive;
use shoal_mavlink::SimVehicle;
use shoal_mavlink::ardusub::PilotGain;
use shoal_mavlink::vehicle::{SimVehicleConfig, SimVehicleStats};
use shoal_msgs::{Actuation, ControlReport, FleetId, ThrustCommand, VehicleId};
use shoal_scenario::Scenario;
use shoal_scenario::runner::Run;
use zenoh::Session;

use crate::fleet::assign_scenario_paths;

/// How the MAVLink tank runs.
#[derive(Debug, Clone, PartialEq)]
pub struct MavlinkTankOptions {
    /// One endpoint per vehicle: its id and the `mavlink` address the simulated ArduSub
    /// speaks on (e.g. `udpout:127.0.0.1:14550`, where the agent listens).
    pub endpoints: Vec<(VehicleId, String)>,
    /// Physics tick, s (ArduSub's telemetry and motor outputs are faster than any agent).
    pub tick_s: f64,
    /// ArduSub's `FS_PILOT_TIMEOUT`, s.
    pub pilot_timeout_s: f64,
    /// ArduSub's `JS_GAIN_DEFAULT` and `JS_THR_GAIN`.
    pub gain: PilotGain,
    pub startup_timeout: Duration,
    /// Assign the scenario's paths (off: a shore does).
    pub assign_paths: bool,
}

/// What a MAVLink tank run gives back.
pub struct MavlinkRun {
    pub run: Run,
    /// Per vehicle, in lane order.
    pub vehicles: Vec<(VehicleId, SimVehicleStats)>,
    /// Wall time of the loop (from the paths' start), s.
    pub loop_s: f64,
    /// Ticks that ran late and were caught up.
    pub late_ticks: u64,
}

fn unix_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Runs `scenario` (its worlds in `run`, built by [`Run::world`]) with every vehicle behind a
/// MAVLink endpoint; see the module docs.
pub async fn run_mavlink_tank(
    session: &Session,
    fleet: &FleetId,
    scenario: &Scenario,
    run: Run,
    options: &MavlinkTankOptions,
    mut progress: impl FnMut(u64, u64),
) -> Result<MavlinkRun, String> {
    let mut run = run.with_tick_s(options.tick_s);
    let lanes: Vec<_> = run.lanes().map(|l| l.lane.clone()).collect();
    for (id, _) in &options.endpoints {
        if !lanes.iter().any(|l| &l.id == id) {
            return Err(format!(
                "--mavlink names `{id}`, which is not a vehicle of scenario `{}` ({})",
                scenario.spec.name,
                lanes
                    .iter()
                    .map(|l| l.id.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    let mut vehicles = Vec::new();
    for (i, lane) in lanes.iter().enumerate() {
        let Some((_, url)) = options.endpoints.iter().find(|(id, _)| id == &lane.id) else {
            return Err(format!(
                "vehicle `{}` has no MAVLink endpoint: a MAVLink tank drives every vehicle over MAVLink (add --mavlink {}=URL)",
                lane.id, lane.id
            ));
        };
        let config = SimVehicleConfig {
            gain: options.gain,
            pilot_timeout_s: options.pilot_timeout_s,
            ..SimVehicleConfig::new(url.clone(), (i + 1).min(250) as u8)
        };
        let v = SimVehicle::open(config, &scenario.models[lane.vehicle])
            .await
            .map_err(|e| format!("`{}`: {e}", lane.id))?;
        vehicles.push(v);
    }
    // Telemetry from the first readings while the agents connect.
    for (v, s) in vehicles.iter().zip(run.sense()) {
        v.observe(&s);
    }
    let keys: Vec<String> = lanes
        .iter()
        .map(|l| format!("shoal/{fleet}/{}/alive", l.id))
        .collect();
    wait_alive(
        session,
        &format!("shoal/{fleet}/*/alive"),
        &keys,
        options.startup_timeout,
    )
    .await
    .map_err(|e| format!("waiting for the agents: {e}"))?;
    let lead = Duration::from_secs(1);
    let epoch_s = unix_s() + lead.as_secs_f64();
    let start = Instant::now() + lead;
    if options.assign_paths {
        assign_scenario_paths(
            session,
            fleet,
            scenario,
            &lanes,
            options.startup_timeout,
            (epoch_s, unix_s()),
        )
        .await?;
    }
    let tick = Duration::from_secs_f64(options.tick_s);
    let mut every = tokio::time::interval_at(start.max(Instant::now()).into(), tick);
    let mut late_ticks = 0;
    let loop_start = start.max(Instant::now());
    while !run.is_done() {
        let due = every.tick().await;
        if due.elapsed() > tick {
            late_ticks += 1;
        }
        let (k, t) = (run.tick(), run.time_s());
        for (v, s) in vehicles.iter().zip(run.sense()) {
            v.observe(&s);
        }
        let commands = vehicles
            .iter()
            .map(|v| {
                let thrust = v.thrust_n();
                let w = v.wrench(&thrust);
                let w: [f64; 6] = std::array::from_fn(|i| w[i]);
                let report = ControlReport {
                    wrench_body: w,
                    achieved_body: w,
                    saturated: [false; 6],
                    estimate: [0.0; 6],
                    rate: [0.0; 6],
                    fault: None,
                };
                let command = ThrustCommand {
                    tick: k,
                    t_s: t,
                    actuation: Actuation::ThrustN(thrust),
                };
                Some((command, Some(report)))
            })
            .collect();
        run.actuate(commands).map_err(|e| e.to_string())?;
        progress(run.tick(), run.n_ticks);
    }
    let loop_s = loop_start.elapsed().as_secs_f64();
    let stats = lanes
        .iter()
        .zip(&vehicles)
        .map(|(l, v)| (l.id.clone(), v.stats()))
        .collect();
    Ok(MavlinkRun {
        run,
        vehicles: stats,
        loop_s,
        late_ticks,
    })
}

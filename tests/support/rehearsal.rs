//! A fleet scenario of `scenarios/fleet/<name>/` run as a user runs it: `shoal shore
//! --mission --clock wall`, `shoal tank --realtime --no-assign-paths` and one `shoal agent` per
//! vehicle, separate processes on loopback around a router the test owns. One vehicle's shore
//! link may go through a [`Forwarder`] the test cuts, its tank link straight to the router
//! (`--tank-zenoh-config`: the vehicle's own bus), as a real vehicle loses its tether or
//! acoustic link but not its autopilot. `tests/fleet_scenarios.rs` and `tests/fleet_spare.rs`
//! use it.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde_json::Value;
use shoal_link::wait_alive;

use super::*;

/// Bound of one wait, wall clock (each scenario is one to two minutes of real time).
pub const WALL: Duration = Duration::from_secs(300);
const STARTUP: Duration = Duration::from_secs(60);

/// One scenario's processes and what the shore said.
pub struct Rehearsal {
    pub router: Router,
    /// In front of the router for the cut vehicle's shore link, if any.
    pub forwarder: Option<Forwarder>,
    pub shore: Proc,
    pub tank: Proc,
    pub agents: Vec<(String, Proc)>,
    /// Every JSON report of the shore read so far.
    pub reports: Vec<Value>,
    started: Instant,
}

/// Starts `scenarios/fleet/<name>/` on its `mission` file: the shore (waited for by its
/// token), the tank on `tank.toml` in real time, one agent per `(vehicle, agent file)`; the
/// shore link of `cut` (if any) through a forwarder. Returns once every agent's token is up.
pub async fn start(
    name: &str,
    mission: &str,
    vehicles: &[(&str, &str)],
    cut: Option<&str>,
) -> Rehearsal {
    let started = Instant::now();
    let stem = mission.trim_end_matches(".toml");
    let dir = scratch(&format!("fleet-scenario-{name}-{stem}"));
    let router = Router::open().await;
    let forwarder = cut.map(|_| Forwarder::start(router.port));
    let client = client_config(&dir, "client", router.port);
    let at = |f: &str| format!("scenarios/fleet/{name}/{f}");
    let arg = |p: &Path| p.to_str().unwrap().to_owned();
    let record = dir.join("shore.mcap");
    let shore = Proc::spawn(
        "shore",
        &dir,
        &[
            "shore",
            "--mission",
            &at(mission),
            "--zenoh-config",
            &arg(&client),
            "--record",
            &arg(&record),
            "--clock",
            "wall",
            "--table-every",
            "0",
            "--json",
        ],
    );
    router.wait_shore(&shore, STARTUP).await;
    let tank = Proc::spawn(
        "tank",
        &dir,
        &[
            "tank",
            "--scenario",
            &at("tank.toml"),
            "--zenoh-config",
            &arg(&client),
            "--fleet",
            "lab",
            "--no-assign-paths",
            "--realtime",
            "--startup-timeout-s",
            "60",
            "--json",
        ],
    );
    let agents: Vec<(String, Proc)> = vehicles
        .iter()
        .map(|&(v, file)| {
            let mut args: Vec<String> = ["agent", "--vehicle", v, "--config", &at(file)]
                .map(str::to_owned)
                .into();
            match (&forwarder, cut == Some(v)) {
                (Some(fw), true) => {
                    let through: PathBuf = reconnecting_client_config(&dir, v, fw.port);
                    args.extend(["--zenoh-config".to_owned(), arg(&through)]);
                    args.extend(["--tank-zenoh-config".to_owned(), arg(&client)]);
                }
                _ => args.extend(["--zenoh-config".to_owned(), arg(&client)]),
            }
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            (v.to_owned(), Proc::spawn(v, &dir, &args))
        })
        .collect();
    let tokens: Vec<String> = vehicles
        .iter()
        .map(|(v, _)| format!("shoal/lab/{v}/alive"))
        .collect();
    if let Err(e) = wait_alive(&router.session, "shoal/lab/*/alive", &tokens, STARTUP).await {
        let tails: Vec<String> = agents.iter().map(|(_, p)| p.tail()).collect();
        panic!("{e}\n{}\n{}", tank.tail(), tails.join("\n"));
    }
    Rehearsal {
        router,
        forwarder,
        shore,
        tank,
        agents,
        reports: Vec::new(),
        started,
    }
}

impl Rehearsal {
    /// The forwarder of the cut vehicle's shore link.
    pub fn forwarder(&self) -> &Forwarder {
        self.forwarder
            .as_ref()
            .expect("a vehicle whose link is cut")
    }

    /// The shore's `event` report about `vehicle`: the first one read so far, else the next.
    pub fn wait_report(&mut self, event: &str, vehicle: &str) -> Value {
        if let Some(r) =
            (self.reports.iter()).find(|r| r["event"] == event && r["vehicle"] == vehicle)
        {
            return r.clone();
        }
        let what = format!("the shore's `{event}` report of {vehicle}");
        self.shore
            .wait_json_logged(&mut self.reports, &what, WALL, |v| {
                v["event"] == event && v["vehicle"] == vehicle
            })
    }

    /// Every vehicle acknowledged its path; returns the common start epoch.
    pub fn wait_acked(&mut self, vehicles: &[&str]) -> f64 {
        let planned =
            self.shore
                .wait_json_logged(&mut self.reports, "the mission plan", WALL, |v| {
                    v["event"] == "mission_planned"
                });
        for v in vehicles {
            self.wait_report("acked", v);
        }
        planned["start_epoch_s"].as_f64().unwrap()
    }

    /// The shore's summary and the tank's run summary (its `collisions` included), once both
    /// stopped by themselves (the tank runs its scenario's `duration_s`).
    pub fn finish(&mut self) -> (Value, Value) {
        let summary =
            self.shore
                .wait_json_logged(&mut self.reports, "the shore's summary", WALL, |v| {
                    v["event"] == "summary"
                });
        self.shore.wait_exit(Duration::from_secs(30));
        let tank = self.tank.wait_json("the tank's run summary", WALL, |v| {
            v.get("collisions").is_some()
        });
        let status = self.tank.wait_exit(Duration::from_secs(30));
        assert!(status.success(), "tank: {status}\n{}", self.tank.tail());
        (summary, tank)
    }

    /// The shore's `event` reports about `vehicle` (any vehicle: `None`) read so far, in order.
    pub fn reports(&self, event: &str, vehicle: Option<&str>) -> Vec<&Value> {
        self.reports
            .iter()
            .filter(|r| r["event"] == event)
            .filter(|r| vehicle.is_none_or(|v| r["vehicle"] == v))
            .collect()
    }

    pub fn agent(&self, v: &str) -> &Proc {
        &self.agents.iter().find(|(id, _)| id == v).unwrap().1
    }

    /// The failsafe transitions `v`'s agent logged, in order (`from -> to (cause)`).
    pub fn transitions(&self, v: &str) -> Vec<String> {
        self.agent(v)
            .stderr()
            .lines()
            .filter_map(|l| l.split_once(&format!("{v}: failsafe ")).map(|(_, t)| t))
            .map(|t| t.split(": ").next().unwrap_or(t).to_owned())
            .collect()
    }

    /// Prints the actuator faults the shore raised and the wall time, and stops everything.
    pub async fn close(self, name: &str) {
        let planned_t = self
            .reports("mission_planned", None)
            .first()
            .and_then(|r| r["t_s"].as_f64())
            .unwrap_or(f64::NAN);
        let alarms: Vec<String> = self
            .reports("actuator_fault", None)
            .iter()
            .map(|r| {
                format!(
                    "{} {:.2} s after the plan: {}",
                    r["vehicle"],
                    r["t_s"].as_f64().unwrap_or(f64::NAN) - planned_t,
                    r["detail"]
                )
            })
            .collect();
        eprintln!("{name}: actuator faults flagged {alarms:?}");
        drop(self.agents);
        drop(self.tank);
        drop(self.forwarder);
        self.router.close().await;
        eprintln!(
            "{name}: wall time {:.1} s",
            self.started.elapsed().as_secs_f64()
        );
    }
}

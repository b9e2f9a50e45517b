//! # shoal-sim
//!
//! A tank scenario as a distributed system: the pieces of `shoal-scenario` (the tank world and
//! the agents' settings), `shoal-link` (the Zenoh tank link and agent node) and `shoal-shore`
//! (the shore station) wired together, so that the `shoal` binary only parses arguments and
//! prints.
//!
//! - [`world`]: [`ScenarioWorld`], a scenario's [`shoal_scenario::runner::Run`] as the tank
//!   link's [`shoal_link::World`] (`shoal tank`).
//! - [`fleet`]: [`fleet::run_in_process`], the whole fleet of `shoal run --transport zenoh` in
//!   one process (tank, one agent per lane, a shore, over loopback sessions: the agents' shared or
//!   one each, [`fleet::AgentSessions`]);
//!   [`fleet::scenario_mission`], the shore mission a scenario implies; and
//!   [`fleet::assign_scenario_paths`], `shoal tank` assigning the paths itself.
//! - [`mavlink`]: [`mavlink::run_mavlink_tank`], `shoal tank --mavlink`: every vehicle behind
//!   an ArduSub-like MAVLink endpoint, in real time.
//!
//! The agents here are the same core as in `--transport direct` (built by
//! `Scenario::agent_setup`, assigned `Scenario::path_assignment`); only the transport differs,
//! which is why the two give bit-identical metrics.

pub mod fleet;
pub mod mavlink;
pub mod world;

pub use fleet::{
    AgentSessions, ZenohRun, assign_scenario_paths, query_ack, run_in_process, scenario_mission,
};
pub use mavlink::{MavlinkRun, MavlinkTankOptions, run_mavlink_tank};
pub use world::ScenarioWorld;

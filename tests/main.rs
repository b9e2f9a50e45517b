//! Whole-system tests of the `shoal` binary, in one test binary (each test file used to link
//! zenoh, rapier and the rest once more): processes on loopback, the CLI's output contracts,
//! and interop with independent Python peers.
//!
//! - [`fleet`]: tank, four agents and a shore as separate processes.
//! - [`fleet_spare`]: one vehicle's shore link cut alone: it holds and surfaces; a spare
//!   takes over its lanes.
//! - [`python_interop`]: a Python eclipse-zenoh client follows and commands a fleet.
//! - [`console`]: the shore's web console in headless Chromium: hold a vehicle, replay.
//! - [`zenoh_transport`]: `--transport zenoh` and separate processes against `--transport direct`.
//! - [`run_cli`], [`gains_cli`]: `shoal run` and `shoal gains` as a user calls them.
//! - [`plan_cli`]: `shoal plan`: missions planned, refused with their reasons, the contract.
//! - [`sweep_cli`]: `shoal sweep`: a tiny grid's files, the same on any number of threads.
//! - [`security`]: the mTLS layout of `shoal certs init` attacked, on loopback and across
//!   network namespaces.
//! - [`shore_restart`]: a SIGKILLed shore started again resumes from its journal.
//! - [`faults`]: a router restart, a vehicle cut off and an agent frozen, survived by the fleet.
//! - [`fleet_scenarios`]: the scenarios of `scenarios/fleet/` (a survey, crossing paths with
//!   and without deconfliction, a dead thruster, a depth-sensor dropout, a cross current).
//! - [`watchdog`]: a killed agent's vehicle stops thrusting (the tank's command watchdog).
//! - [`mavlink`]: the agent on ArduSub over MAVLink: a pymavlink stand-in, and a BlueROV2 in
//!   the tank behind a simulated ArduSub.
//!
//! They run as tests of `shoal-cli`, the package that builds the binary they start.

mod support;

mod console;
mod faults;
mod fleet;
mod fleet_scenarios;
mod fleet_spare;
mod gains_cli;
mod mavlink;
mod plan_cli;
mod python_interop;
mod run_cli;
mod security;
mod shore_restart;
mod sweep_cli;
mod watchdog;
mod zenoh_transport;

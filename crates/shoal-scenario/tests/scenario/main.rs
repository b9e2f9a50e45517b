//! The integration tests of `shoal-scenario`, in one binary (one link of its dependencies instead of
//! one per file).

mod collisions_and_open_loop;
mod delays;
mod paper_scenarios;
mod summary_schema;
mod timed_commands;
mod validation;

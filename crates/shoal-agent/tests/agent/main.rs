//! The integration tests of `shoal-agent`, in one binary (one link of its dependencies instead of
//! one per file).

mod agent_core;

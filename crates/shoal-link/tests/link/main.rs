//! The integration tests of `shoal-link`, in one binary (one link of its dependencies instead of
//! one per file).

mod agent_node;
mod lockstep;
mod one_thread;

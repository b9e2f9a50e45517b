//! The integration tests of `shoal-control`, in one binary (one link of its dependencies instead of
//! one per file).

mod common;
mod convergence;
mod estimator;

mod robustness;
mod tracking;

//! objnav's integration tests: one binary over the real iTHOR data.
#![allow(
    clippy::unwrap_used,
    reason = "test helpers may panic: a failed setup is a failed test"
)]

mod baselines;
#[cfg(feature = "wgpu")]
mod devices;
mod golden;
mod pipeline;
mod scenes;
mod selection;
mod training;

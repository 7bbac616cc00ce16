//! The native part of objnav's Python package (`objnav._objnav`); the Python part
//! (`crates/objnav-py/python/objnav/`) wraps it in Gymnasium's `VectorEnv` interface and the
//! evaluation protocol. Users import `objnav`, not this module.
//!
//! - `VecCore` (`vector.rs`): `B` environments with auto-reset that write observations into
//!   NumPy arrays in place (their checked views: `arrays.rs`), stepped without the GIL;
//! - `RandomCore` (`baselines.rs`): nav-env's seeded random policy (the stream of `objnav eval --policy random`);
//! - `RewardCore` (`reward.rs`): one reward of reward-shaping on the caller's own data;
//! - `native_baseline` (`baselines.rs`): nav-env's own evaluation loop with a baseline, for the tests.
//!
//! Errors reach Python as `ValueError` (bad input: file, field and reason) or `RuntimeError`.

use pyo3::prelude::*;

mod arrays;
mod baselines;
mod reward;
mod vector;
mod world;

/// The action names in index order (`objnav.ACTIONS`).
fn action_names() -> Vec<&'static str> {
    scene_core::Action::ALL.iter().map(|a| a.name()).collect()
}

#[pymodule]
fn _objnav(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<vector::VecCore>()?;
    m.add_class::<baselines::RandomCore>()?;
    m.add_class::<reward::RewardCore>()?;
    m.add_function(wrap_pyfunction!(baselines::native_baseline, m)?)?;
    m.add("ACTIONS", action_names())?;
    m.add("TERMS", vector::TERM_NAMES.to_vec())?;
    m.add("GLOVE_DIM", world::GLOVE_DIM)?;
    m.add("REWARD_KINDS", reward_shaping::kind_names().to_vec())?;
    Ok(())
}

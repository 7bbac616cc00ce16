//! The baselines as the native module offers them: nav-env's random policy stream, and
//! nav-env's own evaluation loop with a baseline (what the Python tests compare with).

use std::path::PathBuf;

use nav_env::metrics::{PathMetric, Summary};
use nav_env::{OraclePolicy, RandomPolicy, StepLimits};
use numpy::PyReadwriteArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use scene_core::Action;

use crate::vector::{Source, VecCore};

/// nav-env's seeded random policy: the same action stream as `objnav eval --policy random`
/// (one action per slot and step, idle slots included).
#[pyclass(module = "objnav._objnav")]
pub(crate) struct RandomCore {
    policy: RandomPolicy,
    buf: Vec<Action>,
}

#[pymethods]
impl RandomCore {
    #[new]
    fn new(seed: u64) -> Self {
        RandomCore {
            policy: RandomPolicy::new(seed),
            buf: Vec::new(),
        }
    }

    /// Draws one action per entry of `actions`, in order.
    fn fill(&mut self, mut actions: PyReadwriteArray1<'_, i64>) -> PyResult<()> {
        let a = actions
            .as_slice_mut()
            .map_err(|_| PyValueError::new_err("the actions are not a contiguous array"))?;
        self.buf.resize(a.len(), Action::Done);
        self.policy.fill(&mut self.buf);
        for (o, x) in a.iter_mut().zip(&self.buf) {
            *o = x.index() as i64;
        }
        Ok(())
    }
}

/// Plays `episodes` (or a generated set) with nav-env's own evaluation loop and a baseline
/// (`random` with `seed`, or `oracle`), as `objnav eval --policy` does; the summary as JSON.
/// The Python tests compare Python-driven evaluations with it.
#[pyfunction]
#[pyo3(signature = (policy, *, num_envs=8, seed=1, split="paper", part="test", scenes=None,
    episodes=None, generate=None, resolution=300, data_dir=None, prepared_dir=None))]
#[expect(clippy::too_many_arguments, reason = "Python keyword arguments")]
pub(crate) fn native_baseline(
    py: Python<'_>,
    policy: &str,
    num_envs: usize,
    seed: u64,
    split: &str,
    part: &str,
    scenes: Option<Vec<String>>,
    episodes: Option<PathBuf>,
    generate: Option<(usize, u64)>,
    resolution: u32,
    data_dir: Option<PathBuf>,
    prepared_dir: Option<PathBuf>,
) -> PyResult<String> {
    let core = VecCore::new(
        py,
        num_envs,
        split,
        part,
        scenes,
        episodes,
        generate,
        false,
        resolution,
        "{\"kind\":\"binary\"}",
        None,
        "paper",
        None,
        0,
        0,
        data_dir,
        prepared_dir,
        false,
    )?;
    let Source::List { episodes, .. } = &core.source else {
        return Err(PyValueError::new_err(
            "a baseline evaluation needs `episodes` or `generate`",
        ));
    };
    let opts = nav_env::PlayOptions {
        envs: num_envs,
        limits: StepLimits::default(),
    };
    let w = &core.world;
    let results = py
        .detach(|| match policy {
            "random" => nav_env::play(
                &mut RandomPolicy::new(seed),
                &w.set,
                &w.reward,
                episodes,
                &opts,
                &scene_core::Silent,
            )
            .map_err(|e| e.to_string()),
            "oracle" => nav_env::play(
                &mut OraclePolicy,
                &w.set,
                &w.reward,
                episodes,
                &opts,
                &scene_core::Silent,
            )
            .map_err(|e| e.to_string()),
            other => Err(format!("unknown baseline `{other}` (random or oracle)")),
        })
        .map_err(PyValueError::new_err)?;
    serde_json::to_string(&Summary::of(&results, PathMetric::Actions))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

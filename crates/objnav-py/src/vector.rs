//! `VecCore`: `B` navigation environments stepped in lockstep with auto-reset, writing
//! observations and per-step information straight into NumPy arrays the Python side allocated
//! once. Python's `objnav.VectorEnv` wraps it in Gymnasium's `VectorEnv` interface.
//!
//! The stepping rule is `nav_env::VecEnv`'s, slot for slot (actions applied in slot order, a
//! slot whose episode ended takes the next episode of the source at once), so that a seeded
//! random policy driven from Python scores exactly what `objnav eval --policy random` scores on
//! the same episodes: the Python tests check it against `nav_env::play`. It is a separate type
//! because `VecEnv` borrows its scenes and reward, which a Python object cannot.

use std::path::PathBuf;
use std::sync::Arc;

use nav_env::episodes::{Episode, EpisodeSet, SceneTask, TrainSampler};
use nav_env::metrics::{EpisodeResult, PathMetric, Summary};
use nav_env::{EpisodeSource, EpisodeStart, NavEnv, OraclePolicy, RandomPolicy, StepLimits};
use numpy::{PyReadonlyArray1, PyReadwriteArray1};
use perception::{CELLS, CONTEXT_COLS};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use reward_shaping::{PriorConfig, RewardConfig, RewardTerms, TargetSet};
use scene_core::{Action, NUM_ACTIONS, SceneId, Split, SplitPart};

use crate::arrays::{NativeBufs, NativeOut, Obs, ObsArrays, Out, OutArrays, Sizes, slice};
use crate::world::{GLOVE_DIM, Result, World, WorldSpec, parse};

/// Names of the reward terms, in the column order of the `terms` arrays.
pub(crate) const TERM_NAMES: [&str; 5] = [
    "step_penalty",
    "success",
    "partial_target",
    "partial_parents",
    "shaping",
];

pub(crate) fn term_row(t: &RewardTerms) -> [f32; 5] {
    [
        t.step_penalty,
        t.success,
        t.partial_target,
        t.partial_parents,
        t.shaping,
    ]
}

/// Where the episodes come from.
pub(crate) enum Source {
    /// The reference's training sampler over the loaded scenes: endless.
    Sampler {
        sampler: Box<TrainSampler>,
        targets: TargetSet,
        /// A fixed step limit, else the limits by part and room type.
        max_steps: Option<u32>,
        limits: StepLimits,
        train: bool,
        count: u64,
    },
    /// A fixed list, in order; once through (evaluation) or round and round.
    List {
        episodes: Vec<Episode>,
        limits: StepLimits,
        max_steps: Option<u32>,
        next: u64,
        cycle: bool,
    },
}

/// The targets of a target set, as nav-env's sampler wants them.
fn targets_of(set: TargetSet) -> impl Fn(scene_core::RoomType) -> &'static [scene_core::Target] {
    move |room| set.targets(room)
}

impl Source {
    fn new_sampler(
        tasks: &[SceneTask],
        targets: TargetSet,
        seed: u64,
        max_steps: Option<u32>,
        train: bool,
    ) -> Result<Source> {
        let sampler =
            TrainSampler::new(tasks, &targets_of(targets), seed).map_err(|e| e.to_string())?;
        Ok(Source::Sampler {
            sampler: Box::new(sampler),
            targets,
            max_steps,
            limits: StepLimits::default(),
            train,
            count: 0,
        })
    }
}

impl EpisodeSource for Source {
    fn next_episode(&mut self, set: &nav_env::SceneSet) -> nav_env::Result<Option<EpisodeStart>> {
        match self {
            Source::Sampler {
                sampler,
                targets,
                max_steps,
                limits,
                train,
                count,
            } => {
                let (scene, start, target) = sampler.sample(set.tasks(), &targets_of(*targets));
                *count += 1;
                let room = set.tasks()[scene].room();
                let cap = max_steps.unwrap_or(if *train {
                    limits.train
                } else {
                    limits.eval_for(room)
                });
                Ok(Some(EpisodeStart {
                    id: *count - 1,
                    scene,
                    start,
                    target,
                    max_steps: cap,
                }))
            }
            Source::List {
                episodes,
                limits,
                max_steps,
                next,
                cycle,
            } => {
                let n = episodes.len() as u64;
                if n == 0 || (!*cycle && *next >= n) {
                    return Ok(None);
                }
                let id = *next;
                let e = &episodes[(id % n) as usize];
                let scene = set.index_of(e.scene).ok_or_else(|| {
                    nav_env::Error::Episodes(format!(
                        "episode {id}: scene {} is not loaded",
                        e.scene
                    ))
                })?;
                *next += 1;
                Ok(Some(EpisodeStart {
                    id,
                    scene,
                    start: e.start.state()?,
                    target: e.target,
                    max_steps: max_steps.unwrap_or(limits.eval_for(e.scene.room_type())),
                }))
            }
        }
    }
}

fn value_error(e: String) -> PyErr {
    PyValueError::new_err(e)
}

/// `B` environments with auto-reset over one world (see the module docs).
#[pyclass(module = "objnav._objnav")]
pub(crate) struct VecCore {
    pub(crate) world: World,
    pub(crate) envs: Vec<NavEnv>,
    pub(crate) playing: Vec<Option<u64>>,
    pub(crate) starts: Vec<bool>,
    pub(crate) glove: Vec<Arc<[f32]>>,
    pub(crate) source: Source,
    /// Kept to rebuild the source on `reset(seed)`.
    pub(crate) targets: TargetSet,
    pub(crate) train: bool,
    pub(crate) max_steps: Option<u32>,
    /// Results of a once-through list, by episode.
    pub(crate) results: Vec<Option<EpisodeResult>>,
    /// Each slot's result of its last finished episode, while it is collected.
    pub(crate) record: bool,
    pub(crate) scratch: Vec<Action>,
}

fn json<T: serde::de::DeserializeOwned>(what: &str, text: &str) -> PyResult<T> {
    serde_json::from_str(text).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

#[pymethods]
impl VecCore {
    /// Loads the world and builds `num_envs` environments; see `objnav.make_vec`.
    #[new]
    #[pyo3(signature = (
        *, num_envs, split="paper", part="train", scenes=None, episodes=None, generate=None,
        cycle=true, resolution=300, reward="{\"kind\":\"binary\"}", prior=None, targets="paper",
        max_steps=None, seed=0, frames=0, data_dir=None, prepared_dir=None, verbose=true,
    ))]
    #[expect(clippy::too_many_arguments, reason = "Python keyword arguments")]
    pub(crate) fn new(
        py: Python<'_>,
        num_envs: usize,
        split: &str,
        part: &str,
        scenes: Option<Vec<String>>,
        episodes: Option<PathBuf>,
        generate: Option<(usize, u64)>,
        cycle: bool,
        resolution: u32,
        reward: &str,
        prior: Option<&str>,
        targets: &str,
        max_steps: Option<u32>,
        seed: u64,
        frames: u32,
        data_dir: Option<PathBuf>,
        prepared_dir: Option<PathBuf>,
        verbose: bool,
    ) -> PyResult<VecCore> {
        if !(1..=nav_env::episodes::MAX_PER_ROOM).contains(&num_envs) {
            return Err(PyValueError::new_err(format!(
                "num_envs {num_envs}: expected 1..={}",
                nav_env::episodes::MAX_PER_ROOM
            )));
        }
        if max_steps == Some(0) {
            return Err(PyValueError::new_err("max_steps 0: expected at least 1"));
        }
        let split: Split = parse("split", split)?;
        let part: SplitPart = parse("part", part)?;
        let target_set: TargetSet = json("targets", &format!("\"{targets}\""))?;
        let reward: RewardConfig = json("reward", reward)?;
        let prior: PriorConfig = prior.map_or(Ok(PriorConfig::default()), |p| json("prior", p))?;
        let file = episodes
            .as_ref()
            .map(|p| {
                EpisodeSet::load(p)
                    .map_err(|e| PyValueError::new_err(format!("{}: {e}", p.display())))
            })
            .transpose()?;
        let scene_ids: Vec<SceneId> = match (&scenes, &file) {
            (Some(names), _) => names
                .iter()
                .map(|n| parse("scene", n))
                .collect::<PyResult<_>>()?,
            (None, Some(f)) => {
                let mut ids: Vec<SceneId> = f.episodes.iter().map(|e| e.scene).collect();
                ids.sort_unstable();
                ids.dedup();
                ids
            }
            (None, None) => split.scenes(part, None),
        };
        let spec = WorldSpec {
            data_dir,
            prepared_dir,
            scenes: scene_ids,
            resolution,
            reward,
            prior,
            split,
            frames,
            verbose,
        };
        let world = py.detach(|| World::load(spec)).map_err(value_error)?;
        let train = part == SplitPart::Train;
        let list = match (file, generate) {
            (Some(f), _) => Some(f.episodes),
            (None, Some((per_room, eseed))) => {
                let set = nav_env::episodes::generate(
                    world.set.tasks(),
                    &targets_of(target_set),
                    split,
                    part,
                    per_room,
                    eseed,
                )
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
                Some(set.episodes)
            }
            (None, None) => None,
        };
        let source = match list {
            Some(episodes) => {
                world
                    .set
                    .check(&episodes)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
                Source::List {
                    episodes,
                    limits: StepLimits::default(),
                    max_steps,
                    next: 0,
                    cycle,
                }
            }
            None => Source::new_sampler(world.set.tasks(), target_set, seed, max_steps, train)
                .map_err(value_error)?,
        };
        let envs = (0..num_envs)
            .map(|_| NavEnv::new(&world.set, &world.reward))
            .collect();
        let zero: Arc<[f32]> = vec![0.0; GLOVE_DIM].into();
        Ok(VecCore {
            world,
            envs,
            playing: vec![None; num_envs],
            starts: vec![true; num_envs],
            glove: vec![zero; num_envs],
            source,
            targets: target_set,
            train,
            max_steps,
            results: Vec::new(),
            record: false,
            scratch: vec![Action::Done; num_envs],
        })
    }

    /// Number of environments `B`.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Number of vocabulary nodes `N` (the semantic map has `N + 1` channels: the nodes, then
    /// "other").
    #[getter]
    fn nodes(&self) -> usize {
        self.world.nodes()
    }

    /// The node names (MJOLNIR's iTHOR-v1 vocabulary), in channel order.
    #[getter]
    fn node_names(&self) -> Vec<String> {
        self.world.vocab.names().to_vec()
    }

    /// Side of the rendered frames (0: none).
    #[getter]
    fn frames(&self) -> u32 {
        self.world.frames()
    }

    /// The loaded scenes' names, in index order.
    #[getter]
    fn scenes(&self) -> Vec<String> {
        self.world
            .set
            .tasks()
            .iter()
            .map(|t| t.id.to_string())
            .collect()
    }

    /// Number of episodes of a fixed list (`None` for the sampler).
    #[getter]
    fn episode_count(&self) -> Option<usize> {
        match &self.source {
            Source::List { episodes, .. } => Some(episodes.len()),
            Source::Sampler { .. } => None,
        }
    }

    /// The data folder in use.
    #[getter]
    fn data_dir(&self) -> PathBuf {
        self.world.data().root().to_owned()
    }

    /// Starts over: with `seed`, the sampler is reseeded (a list restarts at its first
    /// episode); every slot starts its next episode. Fills `obs` and `out`.
    #[pyo3(signature = (obs, out, seed=None, collect=false))]
    fn reset(
        &mut self,
        py: Python<'_>,
        mut obs: ObsArrays<'_>,
        mut out: OutArrays<'_>,
        seed: Option<u64>,
        collect: bool,
    ) -> PyResult<()> {
        let z = self.sizes();
        let mut o = obs.views(z)?;
        let mut w = out.views(z.b)?;
        py.detach(|| self.reset_inner(seed, collect, &mut o, &mut w))
            .map_err(PyRuntimeError::new_err)
    }

    /// Applies `actions[i]` (an index of `objnav.ACTIONS`) in every active slot; fills `obs`
    /// with the next observations (a new episode's first where one ended), `final_obs` with
    /// the last observation of each episode that ended (other rows untouched), and `out`.
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray1<'_, i64>,
        mut obs: ObsArrays<'_>,
        mut final_obs: ObsArrays<'_>,
        mut out: OutArrays<'_>,
    ) -> PyResult<()> {
        let z = self.sizes();
        let actions = actions
            .as_slice()
            .map_err(|_| PyValueError::new_err("the actions are not a contiguous array"))?;
        if actions.len() != z.b {
            return Err(PyValueError::new_err(format!(
                "{} actions for {} environments",
                actions.len(),
                z.b
            )));
        }
        for (i, a) in actions.iter().enumerate() {
            let ok = usize::try_from(*a).ok().and_then(Action::from_index);
            let Some(a) = ok else {
                return Err(PyValueError::new_err(format!(
                    "action {a} of environment {i} is not in 0..{NUM_ACTIONS}"
                )));
            };
            self.scratch[i] = a;
        }
        let mut o = obs.views(z)?;
        let mut f = final_obs.views(z)?;
        let mut w = out.views(z.b)?;
        py.detach(|| self.step_inner(&mut o, &mut f, &mut w))
            .map_err(PyRuntimeError::new_err)
    }

    /// The oracle's action of every slot (a shortest path to a state seeing the target, then
    /// Done; Done in idle slots) into `actions`.
    fn oracle_actions(&self, mut actions: PyReadwriteArray1<'_, i64>) -> PyResult<()> {
        let a = slice(&mut actions, "actions", self.envs.len())?;
        for (i, a) in a.iter_mut().enumerate() {
            *a = if self.playing[i].is_some() {
                OraclePolicy::action_for(&self.world.set, &self.envs[i]).index() as i64
            } else {
                Action::Done.index() as i64
            };
        }
        Ok(())
    }

    /// Whether any slot plays an episode (false once a once-through list is exhausted).
    fn any_active(&self) -> bool {
        self.playing.iter().any(Option::is_some)
    }

    /// What slot `i` plays: scene, target, state, steps taken, step limit, optimal length.
    fn describe(&self, py: Python<'_>, i: usize) -> PyResult<Py<PyAny>> {
        let env = self
            .envs
            .get(i)
            .ok_or_else(|| PyValueError::new_err(format!("no environment {i}")))?;
        let task = &self.world.set.tasks()[env.scene()];
        let s = task.graph.state(env.state());
        let d = pyo3::types::PyDict::new(py);
        d.set_item("active", self.playing[i].is_some())?;
        d.set_item("episode_id", self.playing[i])?;
        d.set_item("scene", task.id.to_string())?;
        d.set_item("room", task.room().name())?;
        d.set_item("target", env.target().name())?;
        d.set_item("x", s.x)?;
        d.set_item("z", s.z)?;
        d.set_item("rotation", s.rotation.degrees())?;
        d.set_item("horizon", s.horizon)?;
        d.set_item("steps", env.steps())?;
        d.set_item("max_steps", env.max_steps())?;
        d.set_item("optimal_length", env.optimal())?;
        Ok(d.into_any().unbind())
    }

    /// Steps every slot `steps` times with nav-env's random policy (seeded by `seed`) from Rust
    /// alone, into buffers of its own, and returns the seconds it took: the Rust side of the
    /// throughput table in docs/PERFORMANCE.md (`scripts/py_throughput.py`), measured in the
    /// same process as the Python figures.
    fn time_native(&mut self, py: Python<'_>, steps: u64, seed: u64) -> PyResult<f64> {
        let z = self.sizes();
        let b = z.b;
        let mut bufs = NativeBufs::new(z);
        let mut fin = NativeBufs::new(z);
        let mut out = NativeOut::new(b);
        py.detach(|| {
            let mut policy = RandomPolicy::new(seed);
            let mut o = bufs.views();
            let mut out = out.views();
            self.reset_inner(None, false, &mut o, &mut out)?;
            let t0 = std::time::Instant::now();
            for _ in 0..steps {
                policy.fill(&mut self.scratch);
                let mut f = fin.views();
                self.step_inner(&mut o, &mut f, &mut out)?;
            }
            Ok::<f64, String>(t0.elapsed().as_secs_f64())
        })
        .map_err(PyRuntimeError::new_err)
    }

    /// The results collected since `reset(collect=True)`, one JSON object per episode of the
    /// list, in order (`null` for an episode that has not ended).
    fn results_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.results).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// The evaluation protocol's summary (SR, SPL; `L ≥ 1` and `L ≥ 5`; per room type) of the
    /// collected results, as JSON; `metric` is `actions` (the reference's) or `metres`.
    #[pyo3(signature = (metric="actions"))]
    fn summary_json(&self, metric: &str) -> PyResult<String> {
        let metric: PathMetric = json("metric", &format!("\"{metric}\""))?;
        let done: Vec<EpisodeResult> = self.results.iter().flatten().cloned().collect();
        if done.len() != self.results.len() {
            return Err(PyRuntimeError::new_err(format!(
                "{} of {} episodes have not ended",
                self.results.len() - done.len(),
                self.results.len()
            )));
        }
        serde_json::to_string(&Summary::of(&done, metric))
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
}

impl VecCore {
    fn sizes(&self) -> Sizes {
        let n = self.world.nodes();
        let f = self.world.frames() as usize;
        Sizes {
            b: self.envs.len(),
            semantic: (n + 1) * CELLS,
            context: n * CONTEXT_COLS,
            frame: f * f,
        }
    }

    fn reset_inner(
        &mut self,
        seed: Option<u64>,
        collect: bool,
        obs: &mut Obs<'_>,
        out: &mut Out<'_>,
    ) -> Result<()> {
        if let Some(seed) = seed {
            match &mut self.source {
                Source::Sampler { .. } => {
                    self.source = Source::new_sampler(
                        self.world.set.tasks(),
                        self.targets,
                        seed,
                        self.max_steps,
                        self.train,
                    )?;
                }
                Source::List { next, .. } => *next = 0,
            }
        }
        self.record = collect;
        self.results = match (&self.source, collect) {
            (Source::List { episodes, .. }, true) => vec![None; episodes.len()],
            _ => Vec::new(),
        };
        for e in &mut self.envs {
            e.record_trajectory(false);
        }
        for i in 0..self.envs.len() {
            self.start(i)?;
            self.write_obs(i, obs)?;
            self.write_current(i, out);
            out.reward[i] = 0.0;
            out.terminated[i] = false;
            out.truncated[i] = false;
            out.terms[i * 5..(i + 1) * 5].fill(0.0);
        }
        Ok(())
    }

    fn step_inner(
        &mut self,
        obs: &mut Obs<'_>,
        final_obs: &mut Obs<'_>,
        out: &mut Out<'_>,
    ) -> Result<()> {
        for i in 0..self.envs.len() {
            self.starts[i] = false;
            let Some(id) = self.playing[i] else {
                out.reward[i] = 0.0;
                out.terminated[i] = false;
                out.truncated[i] = false;
                out.terms[i * 5..(i + 1) * 5].fill(0.0);
                self.write_current(i, out);
                continue;
            };
            let action = self.scratch[i];
            let o = self.envs[i].step(&self.world.set, &self.world.reward, action);
            out.reward[i] = o.terms.total();
            out.terms[i * 5..(i + 1) * 5].copy_from_slice(&term_row(&o.terms));
            out.terminated[i] = o.done && action == Action::Done;
            out.truncated[i] = o.done && action != Action::Done;
            if o.done {
                self.write_obs(i, final_obs)?;
                let r = self.envs[i].result(&self.world.set);
                out.final_episode_id[i] = id as i64;
                out.final_success[i] = r.success;
                out.final_length[i] = i64::from(r.length);
                out.final_optimal_length[i] = r.optimal.map_or(-1, i64::from);
                out.final_spl[i] = r.spl(PathMetric::Actions) as f32;
                out.final_return[i] = r.reward;
                out.final_optimal_metres[i] = r.optimal_m.unwrap_or(f32::NAN);
                out.final_travelled_metres[i] = r.travelled_m;
                if self.record
                    && let Some(slot) = self.results.get_mut(id as usize)
                {
                    *slot = Some(r);
                }
                self.start(i)?;
            }
            self.write_obs(i, obs)?;
            self.write_current(i, out);
        }
        Ok(())
    }

    /// Slot `i` takes the source's next episode (or idles).
    fn start(&mut self, i: usize) -> Result<()> {
        self.starts[i] = true;
        self.playing[i] = None;
        let next = self
            .source
            .next_episode(&self.world.set)
            .map_err(|e| e.to_string())?;
        if let Some(e) = next {
            e.check(&self.world.set).map_err(|e| e.to_string())?;
            self.glove[i] = self.world.glove(e.target)?;
            self.envs[i].reset(
                &self.world.set,
                &self.world.reward,
                e.scene,
                e.start,
                e.target,
                e.max_steps,
            );
            self.playing[i] = Some(e.id);
        }
        Ok(())
    }

    fn write_current(&self, i: usize, out: &mut Out<'_>) {
        let env = &self.envs[i];
        out.active[i] = self.playing[i].is_some();
        out.starts[i] = self.starts[i];
        out.episode_id[i] = self.playing[i].map_or(-1, |id| id as i64);
        out.optimal_length[i] = env.optimal().map_or(-1, i64::from);
        out.steps[i] = i64::from(env.steps());
    }

    /// Writes slot `i`'s current observation into row `i` of `obs`.
    fn write_obs(&self, i: usize, obs: &mut Obs<'_>) -> Result<()> {
        let z = self.sizes();
        let env = &self.envs[i];
        let v = env.observation(&self.world.set);
        obs.semantic[i * z.semantic..(i + 1) * z.semantic].copy_from_slice(v.semantic);
        obs.depth[i * CELLS..(i + 1) * CELLS].copy_from_slice(v.cell_depth);
        obs.context[i * z.context..(i + 1) * z.context].copy_from_slice(v.context);
        obs.target[i * GLOVE_DIM..(i + 1) * GLOVE_DIM].copy_from_slice(&self.glove[i]);
        obs.target_id[i] = env.target().index() as i64;
        if let (Some(d), Some(inst)) = (
            obs.depth_frame.as_deref_mut(),
            obs.instance_frame.as_deref_mut(),
        ) {
            let r = i * z.frame..(i + 1) * z.frame;
            self.world
                .render(env.scene(), env.state(), &mut d[r.clone()], &mut inst[r])?;
        }
        Ok(())
    }
}

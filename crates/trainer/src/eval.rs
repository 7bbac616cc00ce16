//! Evaluation of trained models: a model as a [`Policy`] ([`ModelPolicy`]), and the scoring of
//! a run folder's latest checkpoint (or of a baseline policy) on a fixed episode set with
//! nav-env's protocol (docs/PROTOCOL.md §5).

use std::path::{Path, PathBuf};

use agents::burn::prelude::*;
use agents::burn::tensor::activation::softmax;
use agents::{
    ActorCritic, AnyModel, Encoder, Inputs, Priors, RecurrentState, TargetCode, sample_actions,
};
use nav_env::episodes::{Episode, EpisodeSet, generate};
use nav_env::metrics::{EpisodeResult, PathMetric, Summary};
use nav_env::{OraclePolicy, PlayOptions, Policy, RandomPolicy, SceneSet, StepLimits, VecEnv};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use reward_shaping::AnyReward;
use scene_core::{Action, DataDir, Progress};
use serde::{Deserialize, Serialize};

use crate::checkpoint;
use crate::config::RunConfig;
use crate::io::write_atomic;
use crate::setup::{load_scenes, reward_for};
use crate::{Error, Result};

/// How a model acts during evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalOptions {
    /// Most likely action instead of a sample.
    pub greedy: bool,
    /// Seed of the action sampling.
    pub seed: u64,
    /// Environments stepped in lockstep.
    pub envs: usize,
    /// Step limits.
    pub limits: StepLimits,
}

/// A trained model as a [`Policy`]: encodes each slot's observation and target, runs one
/// batched forward with the recurrent state (reset in the rows that start an episode), and
/// samples (or, greedy, takes the most likely) actions.
pub struct ModelPolicy<'m> {
    model: &'m AnyModel,
    encoder: &'m Encoder,
    greedy: bool,
    rng: ChaCha8Rng,
    inputs: Option<Inputs>,
    state: Option<RecurrentState>,
    codes: Vec<Option<TargetCode>>,
}

impl<'m> ModelPolicy<'m> {
    /// `model` acting through `encoder`; `seed` fixes the sampled actions' stream.
    pub fn new(model: &'m AnyModel, encoder: &'m Encoder, greedy: bool, seed: u64) -> Self {
        ModelPolicy {
            model,
            encoder,
            greedy,
            rng: ChaCha8Rng::seed_from_u64(seed),
            inputs: None,
            state: None,
            codes: Vec::new(),
        }
    }
}

impl Policy for ModelPolicy<'_> {
    fn begin(&mut self, num_envs: usize) -> nav_env::Result<()> {
        self.inputs = Some(Inputs::zeros(self.model.info().layout, num_envs));
        self.state = Some(self.model.initial_state(num_envs));
        self.codes = vec![None; num_envs];
        Ok(())
    }

    fn act(&mut self, envs: &VecEnv<'_>, actions: &mut [Action]) -> nav_env::Result<()> {
        let b = envs.num_envs();
        if self.codes.len() != b {
            self.begin(b)?;
        }
        let (Some(inputs), Some(mut state)) = (self.inputs.as_mut(), self.state.take()) else {
            unreachable!("begin() set both");
        };
        for i in 0..b {
            if !envs.is_active(i) {
                continue;
            }
            if envs.starts()[i] || self.codes[i].is_none() {
                let code = self
                    .encoder
                    .target(envs.env(i).target())
                    .map_err(nav_env::Error::policy)?;
                self.codes[i] = Some(code);
            }
            let code = self.codes[i].as_ref().expect("set above");
            self.encoder.write(inputs, i, &envs.observation(i), code);
        }
        state.reset_rows(envs.starts());
        let out = self.model.forward(inputs, state);
        let chosen: Vec<usize> = if self.greedy {
            let p = agents::to_vec(softmax(out.logits.clone(), 1));
            p.chunks_exact(Action::ALL.len())
                .map(|row| {
                    row.iter()
                        .enumerate()
                        .max_by(|a, b| a.1.total_cmp(b.1))
                        .map_or(0, |(i, _)| i)
                })
                .collect()
        } else {
            sample_actions(&out.logits, &mut self.rng)
        };
        self.state = Some(out.state);
        for (a, c) in actions.iter_mut().zip(chosen) {
            *a = Action::ALL[c];
        }
        Ok(())
    }
}

/// Plays every episode of `episodes` with `model` and returns one result per episode, in order.
///
/// Episodes run in lockstep batches of `opts.envs`; each environment takes the next episode
/// when its own ends, so results do not depend on the batch size except through the sampled
/// actions' random stream.
///
/// # Errors
/// [`nav_env::Error::Episodes`] when an episode does not fit the scene set, and agents' errors
/// for targets without an embedding (checked before the first step).
pub fn play(
    model: &AnyModel,
    encoder: &Encoder,
    set: &SceneSet,
    reward: &AnyReward,
    episodes: &[Episode],
    opts: &EvalOptions,
    progress: &dyn Progress,
) -> Result<Vec<EpisodeResult>> {
    // Every target must have an embedding before the first episode starts.
    for e in episodes {
        encoder.target(e.target)?;
    }
    let mut policy = ModelPolicy::new(model, encoder, opts.greedy, opts.seed);
    let play_opts = PlayOptions {
        envs: opts.envs,
        limits: opts.limits,
    };
    Ok(nav_env::play(
        &mut policy,
        set,
        reward,
        episodes,
        &play_opts,
        progress,
    )?)
}

/// The result file of `objnav eval`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// The run evaluated.
    pub run: PathBuf,
    /// The checkpoint evaluated.
    pub checkpoint: PathBuf,
    /// Episodes trained when it was written.
    pub trained_episodes: u64,
    /// The episode file, or `generated` with its split and seed.
    pub episodes: String,
    /// Whether actions were greedy.
    pub greedy: bool,
    /// The baseline policy evaluated instead of a checkpoint (absent for a trained model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<Baseline>,
    /// The SPL path metric of the headline numbers ([`EvalReport::headline`]): the run's
    /// `eval.path_metric` or the command line's choice.
    #[serde(default)]
    pub metric: PathMetric,
    /// The scores, with path lengths in actions.
    pub summary: Summary,
    /// The scores with SPL in metres.
    pub summary_metres: Summary,
    /// One result per episode.
    pub results: Vec<EpisodeResult>,
}

impl EvalReport {
    /// The scores under the report's [`metric`](EvalReport::metric).
    pub fn headline(&self) -> &Summary {
        match self.metric {
            PathMetric::Actions => &self.summary,
            PathMetric::Metres => &self.summary_metres,
        }
    }
}

/// The baseline policies `objnav eval --policy` offers besides a trained model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Baseline {
    /// [`RandomPolicy`], seeded with `eval.seed`.
    Random,
    /// [`OraclePolicy`].
    Oracle,
}

impl Baseline {
    /// Both, in the order of [`nav_env::policy::BASELINES`].
    pub const ALL: [Baseline; 2] = [Baseline::Random, Baseline::Oracle];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Baseline::Random => nav_env::policy::BASELINES[0].0,
            Baseline::Oracle => nav_env::policy::BASELINES[1].0,
        }
    }
}

impl std::str::FromStr for Baseline {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Baseline::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Baseline::ALL.iter().map(|b| b.name()).collect();
                format!("unknown policy `{s}`; expected one of {}", names.join(", "))
            })
    }
}

/// Applies `overrides` to the run's `[eval]` section and validates the result.
fn with_overrides(mut cfg: RunConfig, overrides: &EvalOverrides) -> Result<RunConfig> {
    if let Some(g) = overrides.greedy {
        cfg.eval.greedy = g;
    }
    if let Some(n) = overrides.per_room {
        cfg.eval.per_room = n;
    }
    if let Some(s) = overrides.seed {
        cfg.eval.seed = s;
    }
    if let Some(m) = overrides.path_metric {
        cfg.eval.path_metric = m;
    }
    cfg.validate()?;
    Ok(cfg)
}

/// The episode set to evaluate on: `file`, else the configuration's `eval.episodes`, else a set
/// generated from the configuration (saved as `save_dir/episodes-….json` when `save_dir` is
/// given). Returns the set and its label for the report.
fn episode_set(
    cfg: &RunConfig,
    data: &DataDir,
    file: Option<&Path>,
    save_dir: Option<&Path>,
    progress: &dyn Progress,
) -> Result<(EpisodeSet, String)> {
    let (set, label) = match file.or(cfg.eval.episodes.as_deref()) {
        Some(p) => (EpisodeSet::load(p)?, p.display().to_string()),
        None => {
            let scenes = load_scenes(cfg, data, &cfg.scenes.eval_scenes(), progress)?;
            let targets = |room| cfg.scenes.targets.targets(room);
            let set = generate(
                scenes.tasks(),
                &targets,
                cfg.scenes.split,
                cfg.scenes.eval_part,
                cfg.eval.per_room,
                cfg.eval.episode_seed,
            )?;
            let name = format!(
                "episodes-{}-{}-{}.json",
                cfg.scenes.split, cfg.scenes.eval_part, cfg.eval.episode_seed
            );
            match save_dir {
                Some(dir) => {
                    let path = dir.join(name);
                    set.save(&path)?;
                    (set, path.display().to_string())
                }
                None => (set, format!("generated ({name})")),
            }
        }
    };
    if set.episodes.is_empty() {
        return Err(nav_env::Error::Episodes(format!("{label}: the episode set is empty")).into());
    }
    Ok((set, label))
}

/// The scenes `episodes` play in, loaded as `cfg` says.
fn scenes_of(
    cfg: &RunConfig,
    data: &DataDir,
    episodes: &[Episode],
    progress: &dyn Progress,
) -> Result<SceneSet> {
    let mut scenes: Vec<_> = episodes.iter().map(|e| e.scene).collect();
    scenes.sort_unstable();
    scenes.dedup();
    load_scenes(cfg, data, &scenes, progress)
}

/// Evaluates the latest checkpoint of run `run` on `episodes_file` (or on the run's generated
/// evaluation set) and writes `run/eval/<name>.json`.
///
/// # Errors
/// [`Error::NotARun`] when `run` holds no run; checkpoint, data and episode errors (an empty
/// episode set is one).
pub fn evaluate_run(
    run: &Path,
    data: &DataDir,
    episodes_file: Option<&Path>,
    overrides: &EvalOverrides,
    progress: &dyn Progress,
) -> Result<(EvalReport, PathBuf)> {
    let cfg = with_overrides(RunConfig::load_run(run)?, overrides)?;
    let found = checkpoint::latest(run)?
        .ok_or_else(|| Error::Checkpoint(format!("{}: no checkpoint", run.display())))?;
    let device = Device::flex();
    let (model, _) = agents::checkpoint::load_kind(&found.model(), cfg.model.kind, &device)?;
    let priors = std::sync::Arc::new(Priors::load(data)?);
    let encoder = Encoder::for_config(priors, &model.config());
    let reward = reward_for(&cfg, data)?;
    let eval_dir = run.join("eval");
    let (set, label) = episode_set(&cfg, data, episodes_file, Some(&eval_dir), progress)?;
    let scenes = scenes_of(&cfg, data, &set.episodes, progress)?;
    let opts = EvalOptions {
        greedy: cfg.eval.greedy,
        seed: cfg.eval.seed,
        envs: cfg.eval.envs,
        limits: cfg.train.limits,
    };
    let results = play(
        &model,
        &encoder,
        &scenes,
        &reward,
        &set.episodes,
        &opts,
        progress,
    )?;
    let report = EvalReport {
        run: run.to_owned(),
        checkpoint: found.dir.clone(),
        trained_episodes: found.state.episodes,
        episodes: label,
        greedy: cfg.eval.greedy,
        policy: None,
        metric: cfg.eval.path_metric,
        summary: Summary::of(&results, PathMetric::Actions),
        summary_metres: Summary::of(&results, PathMetric::Metres),
        results,
    };
    let name = overrides
        .name
        .clone()
        .unwrap_or_else(|| format!("eval-ep{:09}", found.state.episodes));
    let out = eval_dir.join(format!("{name}.json"));
    write_atomic(
        &out,
        serde_json::to_string_pretty(&report)
            .expect("serialises")
            .as_bytes(),
    )?;
    Ok((report, out))
}

/// Scores a baseline policy on `episodes_file` (or on the set `cfg` generates) with the
/// scenes, perception and reward of `cfg`; writes nothing.
///
/// # Errors
/// Data, preparation and episode errors (an empty episode set is one).
pub fn evaluate_baseline(
    cfg: &RunConfig,
    data: &DataDir,
    episodes_file: Option<&Path>,
    baseline: Baseline,
    overrides: &EvalOverrides,
    progress: &dyn Progress,
) -> Result<EvalReport> {
    let cfg = with_overrides(cfg.clone(), overrides)?;
    let reward = reward_for(&cfg, data)?;
    let (set, label) = episode_set(&cfg, data, episodes_file, None, progress)?;
    let scenes = scenes_of(&cfg, data, &set.episodes, progress)?;
    let opts = PlayOptions {
        envs: cfg.eval.envs,
        limits: cfg.train.limits,
    };
    let results = match baseline {
        Baseline::Random => {
            let mut p = RandomPolicy::new(cfg.eval.seed);
            nav_env::play(&mut p, &scenes, &reward, &set.episodes, &opts, progress)?
        }
        Baseline::Oracle => nav_env::play(
            &mut OraclePolicy,
            &scenes,
            &reward,
            &set.episodes,
            &opts,
            progress,
        )?,
    };
    Ok(EvalReport {
        run: PathBuf::new(),
        checkpoint: PathBuf::new(),
        trained_episodes: 0,
        episodes: label,
        greedy: false,
        policy: Some(baseline),
        metric: cfg.eval.path_metric,
        summary: Summary::of(&results, PathMetric::Actions),
        summary_metres: Summary::of(&results, PathMetric::Metres),
        results,
    })
}

/// Command-line overrides of the run's `[eval]` section.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EvalOverrides {
    /// Greedy actions.
    pub greedy: Option<bool>,
    /// Episodes per room type of the generated set.
    pub per_room: Option<usize>,
    /// Sampling seed.
    pub seed: Option<u64>,
    /// SPL path metric of the headline numbers.
    pub path_metric: Option<PathMetric>,
    /// Name of the result file (without `.json`).
    pub name: Option<String>,
}

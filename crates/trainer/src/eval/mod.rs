//! Evaluation of trained models: a model as a [`Policy`] ([`ModelPolicy`]), and the scoring of
//! a run folder's latest checkpoint (or of a baseline policy) on a fixed episode set with
//! nav-env's protocol (docs/PROTOCOL.md §5).
//!
//! Results are written as `RUN/eval/<checkpoint>-set<hash>-<mode>.json` ([`result_name`]): one
//! file per checkpoint, episode set (a hash of its episodes, [`set_hash`]) and policy mode
//! (`sample-s<seed>` or `greedy`), so no evaluation overwrites another. [`list_run`] lists a
//! run folder's checkpoints and results.

use std::path::{Path, PathBuf};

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
use scene_core::{Action, DataDir, Progress, SplitPart};
use serde::{Deserialize, Serialize};

use crate::checkpoint::{self, TrainState};
use crate::config::RunConfig;
use crate::manifest::fnv1a64;
use crate::setup::{load_scenes, reward_for};
use crate::{Error, Result};

mod listing;

pub use listing::{CheckpointEntry, ResultEntry, RunListing, list_run};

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
    /// The seed of the sampled actions (absent when greedy, for the oracle, and in files of
    /// older versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The episode set's short label: its file's stem, e.g. `episodes-paper-test-1` (empty in
    /// files of older versions).
    #[serde(default)]
    pub set_label: String,
    /// [`set_hash`] of the episode set (empty in files of older versions).
    #[serde(default)]
    pub set_hash: String,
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

    /// The policy mode: `greedy`, `sample-s<seed>` (`sample` when the file predates the seed),
    /// or a baseline's name (`random-s<seed>`, `oracle`).
    pub fn mode(&self) -> String {
        let seeded = |name: &str| match self.seed {
            Some(s) => format!("{name}-s{s}"),
            None => name.to_owned(),
        };
        match self.policy {
            Some(Baseline::Oracle) => "oracle".to_owned(),
            Some(Baseline::Random) => seeded("random"),
            None if self.greedy => "greedy".to_owned(),
            None => seeded("sample"),
        }
    }
}

/// A short, stable hash of an episode set's content: the first 8 hex digits of the 64-bit
/// FNV-1a of its episodes' JSON (the provenance fields do not count, so the same episodes saved
/// twice hash alike).
pub fn set_hash(set: &EpisodeSet) -> String {
    let json = serde_json::to_vec(&set.episodes).expect("episodes serialise");
    format!("{:016x}", fnv1a64(&json))[..8].to_owned()
}

/// The default name (without `.json`) of an evaluation result: the checkpoint (its folder name
/// without the dash, `ep000008003`), the episode set's hash and the policy mode:
/// `ep000008003-set1a2b3c4d-sample-s1` or `ep000008003-set1a2b3c4d-greedy`.
pub fn result_name(checkpoint_dir: &str, set_hash: &str, greedy: bool, seed: u64) -> String {
    let ckpt = checkpoint_dir
        .strip_prefix("ep-")
        .map_or_else(|| checkpoint_dir.to_owned(), |rest| format!("ep{rest}"));
    let mode = if greedy {
        "greedy".to_owned()
    } else {
        format!("sample-s{seed}")
    };
    format!("{ckpt}-set{set_hash}-{mode}")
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
    if let Some(s) = overrides.select {
        cfg.eval.select = s;
    }
    cfg.validate()?;
    Ok(cfg)
}

/// Which of a run's episode sets: the test set it reports, or the validation set of model
/// selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetPart {
    /// The test set: `eval.episodes`, else generated from [`RunConfig::eval_scenes`].
    Test,
    /// The validation set, generated from [`RunConfig::val_scenes`] with `eval.val_per_room`
    /// episodes per room type.
    Val,
}

/// The episode set to evaluate on: `file`, else (for the test set) the configuration's
/// `eval.episodes`, else a set generated from the configuration (saved as
/// `save_dir/episodes-<split>-<part>-<seed>.json` when `save_dir` is given). Returns the set,
/// its label for the report (a path) and its short label (a file stem).
fn episode_set(
    cfg: &RunConfig,
    data: &DataDir,
    file: Option<&Path>,
    which: SetPart,
    save_dir: Option<&Path>,
    progress: &dyn Progress,
) -> Result<(EpisodeSet, String, String)> {
    let stem = |p: &Path| {
        p.file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned())
    };
    let given = match which {
        SetPart::Test => file.or(cfg.eval.episodes.as_deref()),
        SetPart::Val => file,
    };
    let (set, label, short) = match given {
        Some(p) => (EpisodeSet::load(p)?, p.display().to_string(), stem(p)),
        None => {
            let (scenes, part, per_room) = match which {
                SetPart::Test => (cfg.eval_scenes(), cfg.scenes.eval_part, cfg.eval.per_room),
                SetPart::Val => (cfg.val_scenes(), SplitPart::Val, cfg.eval.val_per_room),
            };
            let split = cfg.eval_split();
            let scenes = load_scenes(cfg, data, &scenes, progress)?;
            let targets = |room| cfg.scenes.targets.targets(room);
            let set = generate(
                scenes.tasks(),
                &targets,
                split,
                part,
                per_room,
                cfg.eval.episode_seed,
            )?;
            let name = format!("episodes-{split}-{part}-{}.json", cfg.eval.episode_seed);
            let short = stem(Path::new(&name));
            // The saved set is a copy for the reader; where it cannot be written (a read-only
            // run folder) the evaluation goes on and its label says so.
            match save_dir.map(|dir| dir.join(&name)) {
                Some(path) => match set.save(&path) {
                    Ok(()) => (set, path.display().to_string(), short),
                    Err(e) => (set, format!("generated ({name}; not saved: {e})"), short),
                },
                None => (set, format!("generated ({name})"), short),
            }
        }
    };
    if set.episodes.is_empty() {
        return Err(nav_env::Error::Episodes(format!("{label}: the episode set is empty")).into());
    }
    Ok((set, label, short))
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

/// One episode set of one run, with its scenes, reward and priors loaded, to score any number
/// of the run's checkpoints on ([`RunEvaluator::evaluate`]).
pub struct RunEvaluator {
    run: PathBuf,
    cfg: RunConfig,
    device: burn::tensor::Device,
    priors: std::sync::Arc<Priors>,
    reward: AnyReward,
    scenes: SceneSet,
    set: EpisodeSet,
    label: String,
    set_label: String,
    hash: String,
}

impl RunEvaluator {
    /// The `which` set of run `run` (its configuration with `overrides` applied), `file` if
    /// given; a generated set is saved in `run/eval/`.
    ///
    /// # Errors
    /// [`Error::NotARun`], configuration, device, data and episode errors (an empty episode
    /// set is one).
    pub fn open(
        run: &Path,
        data: &DataDir,
        file: Option<&Path>,
        which: SetPart,
        overrides: &EvalOverrides,
        progress: &dyn Progress,
    ) -> Result<RunEvaluator> {
        let cfg = with_overrides(RunConfig::load_run(run)?, overrides)?;
        let device = overrides.device.device()?;
        let priors = std::sync::Arc::new(Priors::load(data)?);
        let reward = reward_for(&cfg, data)?;
        let eval_dir = run.join("eval");
        let (set, label, set_label) =
            episode_set(&cfg, data, file, which, Some(&eval_dir), progress)?;
        let scenes = scenes_of(&cfg, data, &set.episodes, progress)?;
        Ok(RunEvaluator {
            run: run.to_owned(),
            hash: set_hash(&set),
            cfg,
            device,
            priors,
            reward,
            scenes,
            set,
            label,
            set_label,
        })
    }

    /// The run's configuration, overrides applied.
    pub fn config(&self) -> &RunConfig {
        &self.cfg
    }

    /// The episode set's short label (its file stem).
    pub fn set_label(&self) -> &str {
        &self.set_label
    }

    /// The name [`RunEvaluator::evaluate`] gives the result of checkpoint `found` unless told
    /// another ([`result_name`]).
    pub fn result_name(&self, found: &checkpoint::Found) -> String {
        let ckpt_name = found
            .dir
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        result_name(
            &ckpt_name,
            &self.hash,
            self.cfg.eval.greedy,
            self.cfg.eval.seed,
        )
    }

    /// Scores checkpoint `found` on the set and writes `run/eval/<name>.json` (`name`, else
    /// [`RunEvaluator::result_name`]).
    ///
    /// # Errors
    /// Checkpoint errors (a model of another kind is one), episode errors, and
    /// [`Error::Unsaved`] (holding the finished result) when the result file cannot be
    /// written.
    pub fn evaluate(
        &self,
        found: &checkpoint::Found,
        name: Option<&str>,
        progress: &dyn Progress,
    ) -> Result<(EvalReport, PathBuf)> {
        let cfg = &self.cfg;
        let (model, _) =
            agents::checkpoint::load_kind(&found.model(), cfg.model.kind, &self.device)?;
        let encoder = Encoder::for_config(self.priors.clone(), &model.config());
        let opts = EvalOptions {
            greedy: cfg.eval.greedy,
            seed: cfg.eval.seed,
            envs: cfg.eval.envs,
            limits: cfg.train.limits,
        };
        let results = play(
            &model,
            &encoder,
            &self.scenes,
            &self.reward,
            &self.set.episodes,
            &opts,
            progress,
        )?;
        let report = EvalReport {
            run: self.run.clone(),
            checkpoint: found.dir.clone(),
            trained_episodes: found.state.episodes,
            episodes: self.label.clone(),
            greedy: cfg.eval.greedy,
            seed: (!cfg.eval.greedy).then_some(cfg.eval.seed),
            set_label: self.set_label.clone(),
            set_hash: self.hash.clone(),
            policy: None,
            metric: cfg.eval.path_metric,
            summary: Summary::of(&results, PathMetric::Actions),
            summary_metres: Summary::of(&results, PathMetric::Metres),
            results,
        };
        let name = name.map_or_else(|| self.result_name(found), str::to_owned);
        let out = self.run.join("eval").join(format!("{name}.json"));
        let text = serde_json::to_string_pretty(&report).expect("serialises");
        if let Err(source) = scene_core::temp::write_atomic(&out, text.as_bytes()) {
            return Err(Error::Unsaved {
                path: out,
                report: Box::new(report),
                source,
            });
        }
        Ok((report, out))
    }
}

/// Evaluates the latest checkpoint of run `run` on `episodes_file` (or on the run's generated
/// test set) and writes `run/eval/<name>.json`: [`result_name`] of the checkpoint, the set and
/// the policy mode, unless `overrides.name` names it.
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
    RunConfig::load_run(run)?;
    let found = checkpoint::latest(run)?
        .ok_or_else(|| Error::Checkpoint(format!("{}: no checkpoint", run.display())))?;
    let ev = RunEvaluator::open(run, data, episodes_file, SetPart::Test, overrides, progress)?;
    ev.evaluate(&found, overrides.name.as_deref(), progress)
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
    let (set, label, set_label) =
        episode_set(&cfg, data, episodes_file, SetPart::Test, None, progress)?;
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
        seed: (baseline == Baseline::Random).then_some(cfg.eval.seed),
        set_hash: set_hash(&set),
        set_label,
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
    /// Where the network runs (`--device`); the checkpoint loads on any device.
    pub device: crate::compute::Compute,
    /// Model selection rule (`eval.select`).
    pub select: Option<crate::config::Select>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(greedy: bool, seed: Option<u64>, set_label: &str, hash: &str) -> EvalReport {
        EvalReport {
            run: PathBuf::from("run"),
            checkpoint: PathBuf::from("run/checkpoints/ep-000000008"),
            trained_episodes: 8,
            episodes: "eps.json".into(),
            greedy,
            seed,
            set_label: set_label.into(),
            set_hash: hash.into(),
            policy: None,
            metric: PathMetric::Actions,
            summary: Summary::of(&[], PathMetric::Actions),
            summary_metres: Summary::of(&[], PathMetric::Metres),
            results: Vec::new(),
        }
    }

    #[test]
    fn result_names_differ_by_checkpoint_set_and_mode() {
        assert_eq!(
            result_name("ep-000008003", "1a2b3c4d", false, 1),
            "ep000008003-set1a2b3c4d-sample-s1"
        );
        assert_eq!(
            result_name("ep-000008003", "1a2b3c4d", true, 1),
            "ep000008003-set1a2b3c4d-greedy"
        );
        assert_eq!(
            result_name("ep-000008003-001", "1a2b3c4d", false, 2),
            "ep000008003-001-set1a2b3c4d-sample-s2"
        );
        let names = [
            result_name("ep-000008003", "00000000", false, 1),
            result_name("ep-000008003", "11111111", false, 1),
            result_name("ep-000008003", "00000000", true, 1),
            result_name("ep-000008003", "00000000", false, 2),
            result_name("ep-000009000", "00000000", false, 1),
        ];
        let unique: std::collections::BTreeSet<_> = names.iter().collect();
        assert_eq!(unique.len(), names.len());
    }

    #[test]
    fn the_set_hash_follows_the_episodes_only() {
        let text = r#"{"format": "objnav-episodes", "version": 1, "episodes": [{"scene": "FloorPlan405",
            "start": {"x": 0.0, "z": 0.25, "rotation": 90, "horizon": 0}, "target": "Towel"}]}"#;
        let mut set: EpisodeSet = serde_json::from_str(text).unwrap();
        let h = set_hash(&set);
        assert_eq!(h.len(), 8);
        assert!(h.chars().all(|c| c.is_ascii_hexdigit()));
        set.seed = Some(9);
        assert_eq!(set_hash(&set), h, "provenance does not count");
        set.episodes.push(set.episodes[0].clone());
        assert_ne!(set_hash(&set), h);
    }

    #[test]
    fn modes_name_the_policy() {
        assert_eq!(report(false, Some(1), "", "").mode(), "sample-s1");
        assert_eq!(report(true, None, "", "").mode(), "greedy");
        assert_eq!(report(false, None, "", "").mode(), "sample");
        let mut r = report(false, Some(3), "", "");
        r.policy = Some(Baseline::Random);
        assert_eq!(r.mode(), "random-s3");
    }

    #[test]
    fn old_reports_read_with_defaults() {
        let mut v = serde_json::to_value(report(false, Some(1), "x", "y")).unwrap();
        let o = v.as_object_mut().unwrap();
        o.remove("seed");
        o.remove("set_label");
        o.remove("set_hash");
        let r: EvalReport = serde_json::from_value(v).unwrap();
        assert_eq!(
            (r.seed, r.set_label.as_str(), r.set_hash.as_str()),
            (None, "", "")
        );
    }

    #[test]
    fn a_run_listing_shows_checkpoints_and_results() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path();
        assert!(matches!(list_run(run), Err(Error::NotARun(_))));
        std::fs::write(run.join("config.toml"), RunConfig::default().to_toml()).unwrap();
        let empty = list_run(run).unwrap();
        assert!(empty.checkpoints.is_empty() && empty.results.is_empty());
        let ckpts = run.join("checkpoints");
        for (name, episodes) in [("ep-000000004", 4), ("ep-000000008", 8)] {
            std::fs::create_dir_all(ckpts.join(name)).unwrap();
            let state = TrainState {
                episodes,
                ..TrainState::default()
            };
            std::fs::write(
                ckpts.join(name).join("state.json"),
                serde_json::to_string(&state).unwrap(),
            )
            .unwrap();
        }
        std::fs::create_dir_all(ckpts.join(".ep-000000012.tmp")).unwrap();
        let latest = serde_json::json!({"dir": "ep-000000008", "state": TrainState { episodes: 8, ..TrainState::default() }});
        std::fs::write(ckpts.join("latest.json"), latest.to_string()).unwrap();
        let eval = run.join("eval");
        std::fs::create_dir_all(&eval).unwrap();
        let put = |name: &str, r: &EvalReport| {
            std::fs::write(eval.join(name), serde_json::to_string(r).unwrap()).unwrap();
        };
        put(
            "ep000000008-setaaaaaaaa-greedy.json",
            &report(true, None, "eps", "aaaaaaaa"),
        );
        put(
            "ep000000008-setaaaaaaaa-sample-s1.json",
            &report(false, Some(1), "eps", "aaaaaaaa"),
        );
        // A result of an older version: no set hash, label or seed.
        put("eval-ep000000008.json", &report(false, None, "", ""));
        // An episode set and a stray file.
        std::fs::write(eval.join("episodes-paper-test-1.json"), "[]").unwrap();
        std::fs::write(eval.join("notes.json"), "{").unwrap();
        let l = list_run(run).unwrap();
        let names: Vec<_> = l.checkpoints.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["ep-000000004", "ep-000000008"]);
        assert_eq!(
            l.checkpoints.iter().map(|c| c.latest).collect::<Vec<_>>(),
            [false, true]
        );
        let modes: Vec<_> = l.results.iter().map(|r| r.mode.as_str()).collect();
        assert_eq!(modes, ["greedy", "sample-s1", "sample"]);
        assert_eq!(l.results[0].set_hash, "aaaaaaaa");
        assert_eq!(
            l.results[2].set_label, "eps",
            "from the recorded episode file"
        );
        assert!(l.results.iter().all(|r| r.trained_episodes == 8));
        assert_eq!(l.unreadable.len(), 1);
        assert!(l.unreadable[0].0.ends_with("notes.json"));
    }
}

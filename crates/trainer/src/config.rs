//! The run configuration: one TOML file, every field defaulted, saved (resolved) with each run.
//!
//! ```toml
//! [model]
//! kind = "mjolnir-o"     # a3c, gcn, savn, mjolnir-o, mjolnir-r
//! preset = "compact"     # or "paper"
//!
//! [reward]
//! kind = "depth"         # see docs/REWARDS.md
//!
//! [train]
//! episodes = 200000
//! seed = 1
//! ```

use std::path::PathBuf;

use agents::{AnyConfig, ModelKind, Preset};
use perception::PerceptionConfig;
use reward_shaping::{PriorConfig, RewardConfig, TargetSet};
use scene_core::{SceneId, Split, SplitPart};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};
use nav_env::StepLimits;
use nav_env::metrics::PathMetric;

/// Everything a run needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// The policy network.
    pub model: ModelSection,
    /// The reward (see `reward_shaping::RewardConfig`).
    pub reward: RewardConfig,
    /// Where Pr(target | parent) comes from.
    pub prior: PriorConfig,
    /// Scenes, split and targets.
    pub scenes: SceneSection,
    /// Rendering of the prepared observations.
    pub perception: PerceptionConfig,
    /// The A3C algorithm.
    pub a3c: A3cSection,
    /// The training run.
    pub train: TrainSection,
    /// Evaluation.
    pub eval: EvalSection,
}

/// Which network, at which size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelSection {
    /// The model (`a3c`, `gcn`, `savn`, `mjolnir-o`, `mjolnir-r`).
    pub kind: ModelKind,
    /// `compact` (CPU sizes) or `paper` (the reference sizes).
    pub preset: Preset,
}

impl Default for ModelSection {
    fn default() -> Self {
        ModelSection {
            kind: ModelKind::MjolnirO,
            preset: Preset::Compact,
        }
    }
}

/// Scenes, split and targets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneSection {
    /// The named split (`paper`: 1–20 train, 21–30 test).
    pub split: Split,
    /// Target types per room (`paper`: the paper code's 22; `savn`).
    pub targets: TargetSet,
    /// Training scenes; empty means every training scene of the split.
    pub train: Vec<SceneId>,
    /// The split part evaluated by default.
    pub eval_part: SplitPart,
    /// Evaluation scenes; empty means every scene of `eval_part`.
    pub eval: Vec<SceneId>,
    /// Folder of the prepared-scene files (built on first use).
    pub prepared_dir: PathBuf,
}

impl Default for SceneSection {
    fn default() -> Self {
        SceneSection {
            split: Split::Paper,
            targets: TargetSet::Paper,
            train: Vec::new(),
            eval_part: SplitPart::Test,
            eval: Vec::new(),
            prepared_dir: PathBuf::from("prepared"),
        }
    }
}

impl SceneSection {
    /// The training scenes.
    pub fn train_scenes(&self) -> Vec<SceneId> {
        if self.train.is_empty() {
            self.split.scenes(SplitPart::Train, None)
        } else {
            self.train.clone()
        }
    }

    /// The evaluation scenes.
    pub fn eval_scenes(&self) -> Vec<SceneId> {
        if self.eval.is_empty() {
            self.split.scenes(self.eval_part, None)
        } else {
            self.eval.clone()
        }
    }
}

/// The A3C algorithm, defaults as the reference (docs/PROTOCOL.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct A3cSection {
    /// Worker threads; 0 means one per core.
    pub workers: usize,
    /// Environments each worker steps in lockstep (1 reproduces the reference exactly).
    pub envs_per_worker: usize,
    /// Steps per update (the reference's `num_steps` 50; with one environment a rollout also
    /// ends with its episode, so each update covers one whole training episode).
    pub rollout: usize,
    /// Discount.
    pub gamma: f32,
    /// GAE τ.
    pub tau: f32,
    /// Entropy coefficient β.
    pub entropy: f32,
    /// Weight of the value loss `Σ ½(R − V)²`.
    pub value: f32,
    /// Global gradient-norm clip (`clip_grad_norm_`); 0 turns it off.
    pub max_grad_norm: f32,
    /// Clip SAVN's gradients too (the reference does not).
    pub clip_savn: bool,
    /// Adam learning rate.
    pub lr: f64,
    /// Adam ε.
    pub adam_eps: f32,
    /// Adam β₁.
    pub beta1: f32,
    /// Adam β₂.
    pub beta2: f32,
    /// AMSGrad.
    pub amsgrad: bool,
    /// How an update gets its gradients: `graph` (act with the autodiff graph kept and
    /// back-propagate through the acting pass, as the reference's PyTorch loop does),
    /// `reforward` (act with an inference copy, then re-run the rollout with autodiff in one
    /// batched pass), or `auto`: `graph` for the compact preset, `reforward` for the paper
    /// preset, the faster of the two for each as measured (docs/PERFORMANCE.md, "Training
    /// throughput"). The two give the same gradients up to float rounding.
    pub update: UpdateMode,
}

/// How an A3C update gets its gradients ([`A3cSection::update`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum UpdateMode {
    /// `Graph` for the compact preset, `Reforward` for the paper preset.
    #[default]
    Auto,
    /// Act with the autodiff graph kept; the loss back-propagates through the acting pass.
    Graph,
    /// Act without autodiff, then re-forward the rollout with it (inputs, dropout masks and
    /// starts replayed), its state-independent layers over all `T·B` rows at once. At paper
    /// size its deferred weight gradients (docs/MODELS.md) make it the faster.
    Reforward,
}

impl UpdateMode {
    /// The mode an update of a model of `preset` uses: `Auto` resolved, the others as they are.
    pub fn resolve(self, preset: Preset) -> UpdateMode {
        match (self, preset) {
            (UpdateMode::Auto, Preset::Compact) => UpdateMode::Graph,
            (UpdateMode::Auto, _) => UpdateMode::Reforward,
            (mode, _) => mode,
        }
    }

    /// Whether an update of a model of `preset` back-propagates through the acting pass.
    pub fn keeps_graph(self, preset: Preset) -> bool {
        self.resolve(preset) == UpdateMode::Graph
    }
}

impl Default for A3cSection {
    fn default() -> Self {
        A3cSection {
            workers: 0,
            envs_per_worker: 1,
            rollout: 50,
            gamma: 0.99,
            tau: 1.0,
            entropy: 0.01,
            value: 0.5,
            max_grad_norm: 100.0,
            clip_savn: false,
            lr: 1e-4,
            adam_eps: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            amsgrad: true,
            update: UpdateMode::Auto,
        }
    }
}

/// The training run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainSection {
    /// Training episodes in all (the paper: 3 × 10⁶; the RS code 1.5 × 10⁶).
    pub episodes: u64,
    /// Seed of the model's initialisation and of worker `r`'s stream (`seed + r`).
    pub seed: u64,
    /// Step limits.
    pub limits: StepLimits,
    /// Write a log line every this many episodes.
    pub log_every: u64,
    /// Write a checkpoint every this many episodes (and at the end).
    pub checkpoint_every: u64,
    /// Draw a progress bar (on a terminal).
    pub progress: bool,
}

impl Default for TrainSection {
    fn default() -> Self {
        TrainSection {
            episodes: 200_000,
            seed: 1,
            limits: StepLimits::default(),
            log_every: 1_000,
            checkpoint_every: 20_000,
            progress: true,
        }
    }
}

/// Evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalSection {
    /// Episodes per room type in the generated evaluation set (the reference replays 250).
    pub per_room: usize,
    /// Seed of the generated evaluation set.
    pub episode_seed: u64,
    /// Seed of the action sampling.
    pub seed: u64,
    /// Take the most likely action instead of sampling (the reference samples).
    pub greedy: bool,
    /// How SPL measures path length.
    pub path_metric: PathMetric,
    /// Environments stepped in lockstep.
    pub envs: usize,
    /// An episode file to evaluate instead of the generated set.
    pub episodes: Option<PathBuf>,
}

impl Default for EvalSection {
    fn default() -> Self {
        EvalSection {
            per_room: 250,
            episode_seed: 10,
            seed: 1,
            greedy: false,
            path_metric: PathMetric::Actions,
            envs: 8,
            episodes: None,
        }
    }
}

impl RunConfig {
    /// Reads a TOML configuration.
    ///
    /// # Errors
    /// [`Error::Io`] or [`Error::Config`] naming the file and the bad field.
    pub fn load(path: &std::path::Path) -> Result<RunConfig> {
        let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
        let cfg: RunConfig =
            toml::from_str(&text).map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads the resolved configuration a run folder holds (`RUN/config.toml`).
    ///
    /// # Errors
    /// [`Error::NotARun`] when `run` has no `config.toml`; otherwise as [`RunConfig::load`].
    pub fn load_run(run: &std::path::Path) -> Result<RunConfig> {
        let path = run.join("config.toml");
        if !path.is_file() {
            return Err(Error::NotARun(run.to_owned()));
        }
        Self::load(&path)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("the configuration serialises")
    }

    /// Checks every section.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.reward
            .validate()
            .map_err(|e| Error::Config(format!("reward: {e}")))?;
        self.prior
            .validate()
            .map_err(|e| Error::Config(format!("prior: {e}")))?;
        self.perception
            .validate()
            .map_err(|e| Error::Config(format!("perception: {e}")))?;
        let a = &self.a3c;
        let bad = |field: &str, why: &str| Err(Error::Config(format!("a3c.{field}: {why}")));
        if a.envs_per_worker == 0 {
            return bad("envs_per_worker", "must be at least 1");
        }
        if a.rollout == 0 {
            return bad("rollout", "must be at least 1");
        }
        if !(0.0..=1.0).contains(&a.gamma) || !(0.0..=1.0).contains(&a.tau) {
            return bad("gamma/tau", "must lie in [0, 1]");
        }
        if a.lr.is_nan() || a.lr <= 0.0 || a.lr.is_infinite() {
            return bad("lr", "must be positive");
        }
        if !a.adam_eps.is_finite()
            || a.adam_eps <= 0.0
            || !(0.0..1.0).contains(&a.beta1)
            || !(0.0..1.0).contains(&a.beta2)
        {
            return bad("adam_eps/beta1/beta2", "need ε > 0 and β in [0, 1)");
        }
        if [a.entropy, a.value, a.max_grad_norm]
            .iter()
            .any(|x| x.is_nan() || *x < 0.0)
        {
            return bad("entropy/value/max_grad_norm", "must be non-negative");
        }
        let t = &self.train;
        if t.limits.train == 0 || t.limits.eval == 0 || t.limits.eval_living_room == 0 {
            return Err(Error::Config(
                "train.limits: every limit must be at least 1".into(),
            ));
        }
        if t.log_every == 0 || t.checkpoint_every == 0 {
            return Err(Error::Config(
                "train.log_every and train.checkpoint_every must be at least 1".into(),
            ));
        }
        if self.eval.envs == 0 {
            return Err(Error::Config("eval.envs must be at least 1".into()));
        }
        if self.eval.per_room == 0 {
            return Err(Error::Config("eval.per_room must be at least 1".into()));
        }
        for s in &self.scenes.train {
            if self.scenes.split.part_of(*s) != SplitPart::Train {
                return Err(Error::Config(format!(
                    "scenes.train: {s} is not a training scene of the {} split",
                    self.scenes.split
                )));
            }
        }
        for s in &self.scenes.eval {
            if self.scenes.split.part_of(*s) != self.scenes.eval_part {
                return Err(Error::Config(format!(
                    "scenes.eval: {s} is not a {} scene of the {} split (scenes.eval_part)",
                    self.scenes.eval_part, self.scenes.split
                )));
            }
        }
        Ok(())
    }

    /// The model configuration (preset sizes, the run's seed).
    pub fn model_config(&self) -> AnyConfig {
        AnyConfig::preset(self.model.kind, self.model.preset).with_seed(self.train.seed)
    }

    /// Worker threads, resolving 0 to the number of cores.
    pub fn workers(&self) -> usize {
        if self.a3c.workers == 0 {
            std::thread::available_parallelism().map_or(1, usize::from)
        } else {
            self.a3c.workers
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn auto_update_mode_is_graph_for_compact_and_reforward_for_paper() {
        use agents::Preset;
        assert_eq!(UpdateMode::Auto.resolve(Preset::Compact), UpdateMode::Graph);
        assert_eq!(
            UpdateMode::Auto.resolve(Preset::Paper),
            UpdateMode::Reforward
        );
        for p in [Preset::Compact, Preset::Paper] {
            assert_eq!(UpdateMode::Graph.resolve(p), UpdateMode::Graph);
            assert_eq!(UpdateMode::Reforward.resolve(p), UpdateMode::Reforward);
        }
        let cfg: RunConfig = toml::from_str("[a3c]\nupdate = \"reforward\"").unwrap();
        assert_eq!(cfg.a3c.update, UpdateMode::Reforward);
        assert!(toml::from_str::<RunConfig>("[a3c]\nupdate = \"fast\"").is_err());
    }

    use super::*;

    #[test]
    fn defaults_follow_the_reference_and_round_trip() {
        let c = RunConfig::default();
        assert_eq!(c.a3c.rollout, 50);
        assert!(c.a3c.amsgrad);
        assert_eq!(c.train.limits.train, 30);
        assert_eq!(c.eval.per_room, 250);
        assert_eq!(c.scenes.train_scenes().len(), 80);
        assert_eq!(c.scenes.eval_scenes().len(), 40);
        c.validate().unwrap();
        let back: RunConfig = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
    }

    /// The documented configurations in `configs/` stay valid, and `reference.toml` lists
    /// exactly the defaults (regenerate it with `objnav train --print-config`).
    #[test]
    fn the_shipped_configurations_parse() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let reference = RunConfig::load(&dir.join("reference.toml")).unwrap();
        assert_eq!(reference, RunConfig::default());
        let quick = RunConfig::load(&dir.join("quick.toml")).unwrap();
        assert_eq!(quick.model.kind, ModelKind::A3c);
        assert_eq!(quick.scenes.train_scenes().len(), 1);
    }

    #[test]
    fn partial_files_fill_defaults_and_unknown_fields_fail() {
        let c: RunConfig = toml::from_str(
            "[model]\nkind = \"a3c\"\n[reward]\nkind = \"area\"\n[train]\nepisodes = 10\n",
        )
        .unwrap();
        assert_eq!(c.model.kind, ModelKind::A3c);
        assert_eq!(c.model.preset, Preset::Compact);
        assert_eq!(c.reward.kind(), "area");
        assert_eq!(c.train.episodes, 10);
        assert!(toml::from_str::<RunConfig>("[train]\nepisodez = 1\n").is_err());
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.toml");
        std::fs::write(&p, "[a3c]\nrollout = 0\n").unwrap();
        let err = RunConfig::load(&p).unwrap_err().to_string();
        assert!(err.contains("a3c.rollout"), "{err}");
        std::fs::write(&p, "[scenes]\ntrain = [\"FloorPlan25\"]\n").unwrap();
        assert!(
            RunConfig::load(&p)
                .unwrap_err()
                .to_string()
                .contains("FloorPlan25")
        );
        std::fs::write(&p, "[scenes]\neval = [\"FloorPlan5\"]\n").unwrap();
        let err = RunConfig::load(&p).unwrap_err().to_string();
        assert!(
            err.contains("scenes.eval") && err.contains("FloorPlan5"),
            "{err}"
        );
        std::fs::write(&p, "[eval]\nper_room = 0\n").unwrap();
        let err = RunConfig::load(&p).unwrap_err().to_string();
        assert!(err.contains("eval.per_room"), "{err}");
        std::fs::write(&p, "[a3c]\nadam_eps = inf\n").unwrap();
        assert!(RunConfig::load(&p).is_err());
        let err = RunConfig::load_run(dir.path()).unwrap_err();
        assert!(matches!(err, Error::NotARun(_)), "{err}");
        assert!(err.to_string().contains("not a run folder"), "{err}");
    }
}

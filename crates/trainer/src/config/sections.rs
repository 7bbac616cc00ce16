//! The sections of a run configuration ([`super::RunConfig`]): model, scenes, A3C, training
//! and evaluation, each with its defaults.

use super::*;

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
    /// Evaluation (test) scenes; empty means every scene of `eval_part` of the evaluation split
    /// ([`RunConfig::eval_split`]).
    pub eval: Vec<SceneId>,
    /// Validation scenes of model selection (`eval.select = "val"`); empty means every
    /// validation scene of the evaluation split.
    pub val: Vec<SceneId>,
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
            val: Vec::new(),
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
    /// Where Adam adds ε: `corrected` (after the bias correction, burn's and PyTorch's Adam)
    /// or `reference` (before it, the reference's `SharedAdam`; a larger effective ε for the
    /// first few thousand updates, see [`crate::optim`]).
    pub adam_eps_placement: crate::optim::EpsPlacement,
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
            adam_eps_placement: crate::optim::EpsPlacement::Corrected,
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
    /// How many checkpoints to keep, the newest; 0 (the default) keeps every one, as model
    /// selection over checkpoints needs and as the reference does (it keeps each checkpoint
    /// for its `full_eval.py` to choose among).
    pub keep_checkpoints: usize,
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
            keep_checkpoints: 0,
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
    /// Which checkpoint a run reports ([`Select`]): `val` (the best on the validation scenes,
    /// then one test evaluation), `test` (the best on the test set, the reference's way) or
    /// `last` (the latest checkpoint).
    pub select: Select,
    /// Episodes per room type of the generated validation set (`select = "val"`).
    pub val_per_room: usize,
}

/// How the checkpoint a run reports is chosen (`eval.select`; docs/EXPERIMENTS.md, "Model
/// selection"). Selection ranks the run's kept checkpoints by success rate, then SPL, then
/// training episodes (the later wins a tie).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Select {
    /// Score every kept checkpoint on the validation scenes, keep the best, and evaluate it
    /// once on the test set. On the paper split, which has no validation part, the evaluation
    /// split becomes the iTHOR one ([`RunConfig::eval_split`]).
    #[default]
    Val,
    /// Score every kept checkpoint on the test set and report the best: the reference's
    /// `main_eval.py`, which picks on the test set itself (an optimistic estimate).
    Test,
    /// The latest checkpoint, no selection.
    Last,
}

impl Select {
    /// Every choice.
    pub const ALL: [Select; 3] = [Select::Val, Select::Test, Select::Last];

    /// The name in the configuration (`val`, `test`, `last`).
    pub const fn name(self) -> &'static str {
        match self {
            Select::Val => "val",
            Select::Test => "test",
            Select::Last => "last",
        }
    }
}

impl std::fmt::Display for Select {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Select {
    type Err = Error;
    fn from_str(s: &str) -> Result<Select> {
        Select::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| {
                Error::Config(format!(
                    "eval.select: unknown rule `{s}` (val, test or last)"
                ))
            })
    }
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
            select: Select::Val,
            val_per_room: 100,
        }
    }
}

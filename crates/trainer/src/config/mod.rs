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

mod overrides;
mod sections;

pub use overrides::Override;
use overrides::field_list;
pub use sections::{
    A3cSection, EvalSection, ModelSection, SceneSection, Select, TrainSection, UpdateMode,
};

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

impl RunConfig {
    /// Reads a TOML configuration.
    ///
    /// # Errors
    /// [`Error::Io`] or [`Error::Config`] naming the file and the bad field.
    pub fn load(path: &std::path::Path) -> Result<RunConfig> {
        let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
        Self::parse(&text, path)
    }

    /// Parses and validates the text of a configuration file; `path` names it in errors.
    ///
    /// # Errors
    /// [`Error::Config`] naming the file and field.
    pub fn parse(text: &str, path: &std::path::Path) -> Result<RunConfig> {
        let cfg: RunConfig =
            toml::from_str(text).map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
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

    /// The configuration with `sets` applied (every `….kind` first, then the rest in order) and
    /// validated.
    ///
    /// # Errors
    /// [`Error::Config`] naming the key: an unknown field (with the section's fields listed), a
    /// value of the wrong type, an unknown reward kind, or a configuration that fails
    /// [`RunConfig::validate`].
    pub fn apply(mut self, sets: &[Override]) -> Result<RunConfig> {
        let (kinds, rest): (Vec<&Override>, Vec<&Override>) =
            sets.iter().partition(|o| o.sets_kind());
        for o in kinds.into_iter().chain(rest) {
            self.set(o)?;
        }
        self.validate()?;
        Ok(self)
    }

    /// Applies one override (not validated: see [`RunConfig::apply`]).
    ///
    /// # Errors
    /// As [`RunConfig::apply`].
    pub fn set(&mut self, o: &Override) -> Result<()> {
        let bad = |why: String| Error::Config(format!("{}: {why}", o.key));
        if o.key == "reward.kind" {
            let kind = o
                .value
                .as_str()
                .ok_or_else(|| bad("a reward kind is a name, such as depth".into()))?;
            self.reward = reward_shaping::reward_kind(kind)
                .ok_or_else(|| {
                    bad(format!(
                        "unknown reward kind `{kind}` ({})",
                        reward_shaping::kind_names().join(", ")
                    ))
                })?
                .default_config();
            return Ok(());
        }
        let mut root = toml::Value::try_from(&*self).map_err(|e| bad(e.to_string()))?;
        let segments: Vec<&str> = o.key.split('.').collect();
        let (last, parents) = segments
            .split_last()
            .ok_or_else(|| bad("empty key".into()))?;
        let mut table = root
            .as_table_mut()
            .ok_or_else(|| bad("the configuration is no table".into()))?;
        let mut path = String::new();
        for seg in parents {
            let fields = field_list(table);
            let at = if path.is_empty() {
                "the configuration".to_owned()
            } else {
                format!("[{path}]")
            };
            let next = table
                .get_mut(*seg)
                .ok_or_else(|| bad(format!("{at} has no section `{seg}` (it has {fields})")))?;
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(seg);
            table = next
                .as_table_mut()
                .ok_or_else(|| bad(format!("`{path}` is a value, not a section")))?;
        }
        let at = if path.is_empty() {
            "the configuration".to_owned()
        } else {
            format!("[{path}]")
        };
        let old = table.get(*last).ok_or_else(|| {
            bad(format!(
                "{at} has no field `{last}` (it has {})",
                field_list(table)
            ))
        })?;
        if old.is_table() {
            return Err(bad(format!(
                "`{}` is a section; set one of its fields ({})",
                o.key,
                old.as_table().map(field_list).unwrap_or_default()
            )));
        }
        // A whole number where the field holds a float.
        let value = match (old, &o.value) {
            (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
            _ => o.value.clone(),
        };
        table.insert((*last).to_owned(), value);
        *self = root
            .try_into()
            .map_err(|e: toml::de::Error| bad(format!("{} ({})", e.message(), o.value)))?;
        Ok(())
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
        crate::bounds::check(self)?;
        let a = &self.a3c;
        let bad = |field: &str, why: &str| Err(Error::Config(format!("a3c.{field}: {why}")));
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
        if self.eval.select == Select::Val && self.scenes.eval_part != SplitPart::Test {
            return Err(Error::Config(format!(
                "scenes.eval_part = \"{}\" with eval.select = \"val\": selection on the \
                 validation scenes reports a test evaluation (set eval_part = \"test\", or \
                 select = \"test\" or \"last\")",
                self.scenes.eval_part
            )));
        }
        for s in &self.scenes.train {
            if self.scenes.split.part_of(*s) != SplitPart::Train {
                return Err(Error::Config(format!(
                    "scenes.train: {s} is not a training scene of the {} split",
                    self.scenes.split
                )));
            }
        }
        let split = self.eval_split();
        let under = if split == self.scenes.split {
            String::new()
        } else {
            format!(
                ", which eval.select = \"val\" uses for the {} split",
                self.scenes.split
            )
        };
        for s in &self.scenes.eval {
            if split.part_of(*s) != self.scenes.eval_part {
                return Err(Error::Config(format!(
                    "scenes.eval: {s} is not a {} scene of the {split} split (scenes.eval_part{under})",
                    self.scenes.eval_part
                )));
            }
        }
        // Validation scenes only matter to `select = "val"` (other rules keep the list unused).
        let val = if self.eval.select == Select::Val {
            self.scenes.val.as_slice()
        } else {
            &[]
        };
        for s in val {
            if split.part_of(*s) != SplitPart::Val {
                return Err(Error::Config(format!(
                    "scenes.val: {s} is not a validation scene of the {split} split{under}"
                )));
            }
        }
        Ok(())
    }

    /// The split whose parts evaluation and selection use: the configured split, except that
    /// `eval.select = "val"` on the paper split (1–20 train, 21–30 test, no validation part)
    /// uses the iTHOR split's parts: 21–25 of each room type validate, 26–30 test. The
    /// training scenes (1–20) are the same in both.
    pub fn eval_split(&self) -> Split {
        match (self.eval.select, self.scenes.split) {
            (Select::Val, Split::Paper) => Split::Ithor,
            (_, split) => split,
        }
    }

    /// The test scenes: `scenes.eval`, else every `eval_part` scene of [`Self::eval_split`].
    pub fn eval_scenes(&self) -> Vec<SceneId> {
        if self.scenes.eval.is_empty() {
            self.eval_split().scenes(self.scenes.eval_part, None)
        } else {
            self.scenes.eval.clone()
        }
    }

    /// The validation scenes: `scenes.val`, else every validation scene of
    /// [`Self::eval_split`].
    pub fn val_scenes(&self) -> Vec<SceneId> {
        if self.scenes.val.is_empty() {
            self.eval_split().scenes(SplitPart::Val, None)
        } else {
            self.scenes.val.clone()
        }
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
        // Selection on validation (the default) tests on 26–30 of each room type, as iTHOR.
        assert_eq!(c.eval.select, Select::Val);
        assert_eq!(c.eval_scenes().len(), 20);
        assert_eq!(c.val_scenes().len(), 20);
        let mut reference = c.clone();
        reference.eval.select = Select::Test;
        assert_eq!(reference.eval_scenes().len(), 40, "the paper's 21–30");
        c.validate().unwrap();
        let back: RunConfig = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
    }

    /// Every hyper-parameter of the reference's A3C (SAVN / MJOLNIR / RS `main.py`,
    /// `utils/flag_parser.py`, `optimizers/shared_adam.py`, `runners/*_val.py`; docs/PROTOCOL.md
    /// §3) against the value written here from those sources, not from the defaults, so a
    /// changed default fails by name.
    #[test]
    fn defaults_are_the_reference_hyper_parameters() {
        let c = RunConfig::default();
        let a = c.a3c;
        let floats: [(&str, f64, f64); 9] = [
            ("gamma", f64::from(a.gamma), 0.99),
            ("tau (GAE)", f64::from(a.tau), 1.0),
            ("beta (entropy)", f64::from(a.entropy), 0.01),
            ("value-loss coefficient", f64::from(a.value), 0.5),
            ("lr", a.lr, 1e-4),
            ("Adam eps", f64::from(a.adam_eps), 1e-3),
            ("Adam beta1", f64::from(a.beta1), 0.9),
            ("Adam beta2", f64::from(a.beta2), 0.999),
            ("clip_grad_norm", f64::from(a.max_grad_norm), 100.0),
        ];
        for (name, ours, reference) in floats {
            assert!(
                (ours - reference).abs() <= 1e-6 * reference.abs().max(1e-3),
                "{name}: default {ours}, the reference's {reference}"
            );
        }
        assert!(a.amsgrad, "the reference's SharedAdam uses AMSGrad");
        assert!(!a.clip_savn, "the reference does not clip SAVN's gradients");
        assert_eq!(a.rollout, 50, "num_steps");
        assert_eq!(a.envs_per_worker, 1, "one environment per worker");
        let l = c.train.limits;
        assert_eq!(
            (l.train, l.eval, l.eval_living_room),
            (30, 100, 200),
            "step caps: training, evaluation, living-room evaluation"
        );
        assert_eq!(c.eval.per_room, 250, "episodes replayed per room type");
    }

    #[test]
    fn dotted_overrides_set_fields_and_name_what_is_wrong() {
        let set = |items: &[&str]| {
            let sets: Vec<Override> = items.iter().map(|s| s.parse().unwrap()).collect();
            RunConfig::default().apply(&sets)
        };
        let c = set(&[
            "model.kind=gcn",
            "train.seed=7",
            "a3c.max_grad_norm=40",
            "scenes.train=[\"FloorPlan2\", \"FloorPlan3\"]",
            "eval.greedy=true",
        ])
        .unwrap();
        assert_eq!(c.model.kind, ModelKind::Gcn);
        assert_eq!(c.train.seed, 7);
        assert!(
            (c.a3c.max_grad_norm - 40.0).abs() < 1e-6,
            "an integer for a float"
        );
        assert_eq!(c.scenes.train.len(), 2);
        assert!(c.eval.greedy);
        // The reward kind goes first, whatever the order, and resets the section.
        let c = set(&["reward.k=0.3", "reward.kind=area"]).unwrap();
        assert!(c.to_toml().contains("kind = \"area\"") && c.to_toml().contains("k = 0.3"));
        for (items, needle) in [
            (&["a3c.lrr=1"][..], "[a3c] has no field `lrr`"),
            (&["a3cc.lr=1"][..], "has no section `a3cc`"),
            (&["a3c.lr.x=1"][..], "`a3c.lr` is a value"),
            (&["a3c=1"][..], "`a3c` is a section"),
            (&["model.kind=gnc"][..], "model.kind"),
            (&["reward.kind=shiny"][..], "unknown reward kind `shiny`"),
            (&["a3c.rollout=0"][..], "a3c.rollout"),
            (&["a3c.workers=\"two\""][..], "a3c.workers"),
        ] {
            let e = set(items).expect_err(items[0]).to_string();
            assert!(e.contains(needle), "{items:?}: {e}");
        }
        for bad in ["a3c.lr", "=1", "a..b=1"] {
            assert!(bad.parse::<Override>().is_err(), "{bad}");
        }
        let o: Override = "reward.kind=depth".parse().unwrap();
        assert_eq!(o.value_text(), "depth");
        assert_eq!(o.to_string(), "reward.kind=\"depth\"");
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

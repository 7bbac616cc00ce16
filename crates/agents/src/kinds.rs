//! Choosing a model by name at run time: [`ModelKind`], [`Preset`], [`AnyConfig`] and
//! [`AnyModel`].

use std::fmt;
use std::str::FromStr;

use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::inputs::{InputLayout, Inputs, Rollout};
use crate::model::{ActorCritic, Adaptation, ModelInfo, PolicyOutput, RecurrentState, Unrolled};
use crate::models::{
    A3c, A3cConfig, Gcn, GcnConfig, MjolnirO, MjolnirOConfig, MjolnirR, MjolnirRConfig, Savn,
    SavnConfig,
};
use crate::priors::Priors;
use crate::{Error, Result};

/// The five models of the paper's lineage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Non-adaptive A3C (SAVN's `BaseModel`).
    A3c,
    /// GCN "scene priors" (SAVN's `gcn.py`).
    Gcn,
    /// Self-adaptive visual navigation.
    Savn,
    /// MJOLNIR-O (object context only).
    MjolnirO,
    /// MJOLNIR-R (visual branch + object graph).
    MjolnirR,
}

impl ModelKind {
    /// Every kind, in the order of the paper's lineage.
    pub const ALL: [ModelKind; 5] = [
        ModelKind::A3c,
        ModelKind::Gcn,
        ModelKind::Savn,
        ModelKind::MjolnirO,
        ModelKind::MjolnirR,
    ];

    /// The name used on command lines and in checkpoints.
    pub const fn name(self) -> &'static str {
        match self {
            ModelKind::A3c => "a3c",
            ModelKind::Gcn => "gcn",
            ModelKind::Savn => "savn",
            ModelKind::MjolnirO => "mjolnir-o",
            ModelKind::MjolnirR => "mjolnir-r",
        }
    }

    /// Whether the model needs the priors (object graphs) to be built.
    pub const fn needs_priors(self) -> bool {
        matches!(
            self,
            ModelKind::Gcn | ModelKind::MjolnirO | ModelKind::MjolnirR
        )
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ModelKind {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        ModelKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| Error::UnknownKind(s.to_owned()))
    }
}

/// Size presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// The reference sizes (LSTM 512, 1024-wide GCN layers, ...).
    Paper,
    /// The same architectures at CPU sizes (see `docs/MODELS.md`).
    Compact,
}

impl Preset {
    /// Both presets.
    pub const ALL: [Preset; 2] = [Preset::Paper, Preset::Compact];

    /// The preset's name.
    pub const fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Compact => "compact",
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| Error::UnknownPreset(s.to_owned()))
    }
}

/// The configuration of any model (serialised with its kind in checkpoint sidecars).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "config", rename_all = "kebab-case")]
pub enum AnyConfig {
    /// See [`A3cConfig`].
    A3c(A3cConfig),
    /// See [`GcnConfig`].
    Gcn(GcnConfig),
    /// See [`SavnConfig`].
    Savn(SavnConfig),
    /// See [`MjolnirOConfig`].
    MjolnirO(MjolnirOConfig),
    /// See [`MjolnirRConfig`].
    MjolnirR(MjolnirRConfig),
}

impl AnyConfig {
    /// The configuration of a kind at a preset (seed 1, the reference's).
    pub fn preset(kind: ModelKind, preset: Preset) -> Self {
        let paper = preset == Preset::Paper;
        match kind {
            ModelKind::A3c => AnyConfig::A3c(if paper {
                A3cConfig::paper()
            } else {
                A3cConfig::compact()
            }),
            ModelKind::Gcn => AnyConfig::Gcn(if paper {
                GcnConfig::paper()
            } else {
                GcnConfig::compact()
            }),
            ModelKind::Savn => AnyConfig::Savn(if paper {
                SavnConfig::paper()
            } else {
                SavnConfig::compact()
            }),
            ModelKind::MjolnirO => AnyConfig::MjolnirO(if paper {
                MjolnirOConfig::paper()
            } else {
                MjolnirOConfig::compact()
            }),
            ModelKind::MjolnirR => AnyConfig::MjolnirR(if paper {
                MjolnirRConfig::paper()
            } else {
                MjolnirRConfig::compact()
            }),
        }
    }

    /// The model kind.
    pub fn kind(&self) -> ModelKind {
        match self {
            AnyConfig::A3c(_) => ModelKind::A3c,
            AnyConfig::Gcn(_) => ModelKind::Gcn,
            AnyConfig::Savn(_) => ModelKind::Savn,
            AnyConfig::MjolnirO(_) => ModelKind::MjolnirO,
            AnyConfig::MjolnirR(_) => ModelKind::MjolnirR,
        }
    }

    /// The seed of the weight initialisation.
    pub fn seed(&self) -> u64 {
        match self {
            AnyConfig::A3c(c) => c.seed,
            AnyConfig::Gcn(c) => c.seed,
            AnyConfig::Savn(c) => c.base.seed,
            AnyConfig::MjolnirO(c) => c.seed,
            AnyConfig::MjolnirR(c) => c.seed,
        }
    }

    /// The same configuration with another initialisation seed.
    pub fn with_seed(self, seed: u64) -> Self {
        match self {
            AnyConfig::A3c(c) => AnyConfig::A3c(c.with_seed(seed)),
            AnyConfig::Gcn(c) => AnyConfig::Gcn(c.with_seed(seed)),
            AnyConfig::Savn(c) => {
                let base = c.base.clone().with_seed(seed);
                AnyConfig::Savn(c.with_base(base))
            }
            AnyConfig::MjolnirO(c) => AnyConfig::MjolnirO(c.with_seed(seed)),
            AnyConfig::MjolnirR(c) => AnyConfig::MjolnirR(c.with_seed(seed)),
        }
    }

    /// The preset this configuration equals, seed aside (`None` for custom sizes).
    pub fn matching_preset(&self) -> Option<Preset> {
        Preset::ALL
            .into_iter()
            .find(|p| AnyConfig::preset(self.kind(), *p).with_seed(self.seed()) == *self)
    }

    /// Builds the model. The priors are read only by the graph models
    /// ([`ModelKind::needs_priors`]).
    ///
    /// # Errors
    /// [`Error::Config`] when a graph model's node count does not match the priors.
    pub fn init(&self, priors: &Priors, device: &Device) -> Result<AnyModel> {
        Ok(match self {
            AnyConfig::A3c(c) => AnyModel::A3c(c.init(device)),
            AnyConfig::Gcn(c) => AnyModel::Gcn(c.init(priors, device)?),
            AnyConfig::Savn(c) => AnyModel::Savn(c.init(device)),
            AnyConfig::MjolnirO(c) => AnyModel::MjolnirO(c.init(priors, device)?),
            AnyConfig::MjolnirR(c) => AnyModel::MjolnirR(c.init(priors, device)?),
        })
    }

    /// Builds a model that needs no priors: A3C and SAVN as [`init`](Self::init); the graph
    /// models with zero adjacency and node vectors, to be overwritten from a checkpoint.
    pub fn init_without_priors(&self, device: &Device) -> AnyModel {
        match self {
            AnyConfig::A3c(c) => AnyModel::A3c(c.init(device)),
            AnyConfig::Gcn(c) => AnyModel::Gcn(c.build(None, device)),
            AnyConfig::Savn(c) => AnyModel::Savn(c.init(device)),
            AnyConfig::MjolnirO(c) => AnyModel::MjolnirO(c.build(None, device)),
            AnyConfig::MjolnirR(c) => AnyModel::MjolnirR(c.build(None, device)),
        }
    }

    /// The inputs the model reads.
    pub fn layout(&self) -> InputLayout {
        match self {
            AnyConfig::A3c(c) => c.visual.layout(),
            AnyConfig::Gcn(c) => c.visual.layout(),
            AnyConfig::Savn(c) => c.base.visual.layout(),
            AnyConfig::MjolnirO(c) => c.layout(),
            AnyConfig::MjolnirR(c) => c.layout(),
        }
    }

    /// The depth scale the encoder must use for this model (the visual models' configured
    /// value; the default for MJOLNIR-O, which reads no map).
    pub fn depth_scale(&self) -> f32 {
        match self {
            AnyConfig::A3c(c) => c.visual.depth_scale,
            AnyConfig::Gcn(c) => c.visual.depth_scale,
            AnyConfig::Savn(c) => c.base.visual.depth_scale,
            AnyConfig::MjolnirO(_) => crate::Encoder::DEFAULT_DEPTH_SCALE,
            AnyConfig::MjolnirR(c) => c.visual.depth_scale,
        }
    }
}

/// Any of the five models, chosen at run time.
#[derive(Module, Debug)]
pub enum AnyModel {
    /// See [`A3c`].
    A3c(A3c),
    /// See [`Gcn`].
    Gcn(Gcn),
    /// See [`Savn`].
    Savn(Savn),
    /// See [`MjolnirO`].
    MjolnirO(MjolnirO),
    /// See [`MjolnirR`].
    MjolnirR(MjolnirR),
}

macro_rules! dispatch {
    ($self:expr, $m:ident => $e:expr) => {
        match $self {
            AnyModel::A3c($m) => $e,
            AnyModel::Gcn($m) => $e,
            AnyModel::Savn($m) => $e,
            AnyModel::MjolnirO($m) => $e,
            AnyModel::MjolnirR($m) => $e,
        }
    };
}

impl AnyModel {
    /// The model's kind.
    pub fn kind(&self) -> ModelKind {
        match self {
            AnyModel::A3c(_) => ModelKind::A3c,
            AnyModel::Gcn(_) => ModelKind::Gcn,
            AnyModel::Savn(_) => ModelKind::Savn,
            AnyModel::MjolnirO(_) => ModelKind::MjolnirO,
            AnyModel::MjolnirR(_) => ModelKind::MjolnirR,
        }
    }

    /// The configuration the model was built from.
    pub fn config(&self) -> AnyConfig {
        match self {
            AnyModel::A3c(m) => AnyConfig::A3c(m.config().clone()),
            AnyModel::Gcn(m) => AnyConfig::Gcn(m.config().clone()),
            AnyModel::Savn(m) => AnyConfig::Savn(m.config().clone()),
            AnyModel::MjolnirO(m) => AnyConfig::MjolnirO(m.config().clone()),
            AnyModel::MjolnirR(m) => AnyConfig::MjolnirR(m.config().clone()),
        }
    }

    /// The SAVN model, if this is one (for its diagnostics).
    pub fn as_savn(&self) -> Option<&Savn> {
        match self {
            AnyModel::Savn(m) => Some(m),
            _ => None,
        }
    }
}

impl ActorCritic for AnyModel {
    fn forward(&self, inputs: &Inputs, state: RecurrentState) -> PolicyOutput {
        dispatch!(self, m => m.forward(inputs, state))
    }

    fn info(&self) -> ModelInfo {
        dispatch!(self, m => m.info())
    }

    fn unroll(&self, rollout: &Rollout, state: RecurrentState) -> Unrolled {
        dispatch!(self, m => m.unroll(rollout, state))
    }

    fn adapt(&self, state: &mut RecurrentState) -> Adaptation {
        dispatch!(self, m => m.adapt(state))
    }

    fn initial_state(&self, batch: usize) -> RecurrentState {
        dispatch!(self, m => m.initial_state(batch))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_and_presets_parse_their_names() {
        for k in ModelKind::ALL {
            assert_eq!(k.name().parse::<ModelKind>().unwrap(), k);
            assert_eq!(k.to_string(), k.name());
        }
        assert!(matches!(
            "mjolnir".parse::<ModelKind>(),
            Err(Error::UnknownKind(_))
        ));
        assert_eq!("compact".parse::<Preset>().unwrap(), Preset::Compact);
        assert!(matches!(
            "big".parse::<Preset>(),
            Err(Error::UnknownPreset(_))
        ));
    }

    #[test]
    fn configs_round_trip_through_json_and_know_their_preset() {
        for k in ModelKind::ALL {
            for p in Preset::ALL {
                let c = AnyConfig::preset(k, p).with_seed(7);
                let json = serde_json::to_string(&c).unwrap();
                let back: AnyConfig = serde_json::from_str(&json).unwrap();
                assert_eq!(back, c);
                assert_eq!(back.kind(), k);
                assert_eq!(back.seed(), 7);
                assert_eq!(back.matching_preset(), Some(p));
            }
        }
        let custom = AnyConfig::A3c(A3cConfig::compact().with_hidden(96));
        assert_eq!(custom.matching_preset(), None);
    }
}

//! Choosing a model by name at run time: the table of models ([`MODELS`]), [`ModelKind`],
//! [`Preset`], [`AnyConfig`] and [`AnyModel`].
//!
//! Every model is registered once, in the [`register_models!`] list below: its variant, its
//! name, its help, its configuration type and its model type. The kind enum, the table, the
//! run-time configuration and model enums, their serde names and all their dispatch are
//! generated from that list.

mod register;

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
use register::register_models;

register_models! {
    A3c {
        name: "a3c",
        help: "Non-adaptive A3C baseline (SAVN's BaseModel).",
        config: A3cConfig,
        model: A3c,
    },
    Gcn {
        name: "gcn",
        help: "GCN scene priors: A3C plus an object-graph embedding (SAVN's gcn.py).",
        config: GcnConfig,
        model: Gcn,
    },
    Savn {
        name: "savn",
        help: "Self-adaptive visual navigation: A3C adapted by a learned loss in each episode.",
        config: SavnConfig,
        model: Savn,
    },
    MjolnirO {
        name: "mjolnir-o",
        help: "MJOLNIR-O: object context through the object graph, no visual branch.",
        config: MjolnirOConfig,
        model: MjolnirO,
    },
    MjolnirR {
        name: "mjolnir-r",
        help: "MJOLNIR-R: A3C's visual branch plus the object graph embedding.",
        config: MjolnirRConfig,
        model: MjolnirR,
    },
}

/// One row of [`MODELS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelSpec {
    /// The kind.
    pub kind: ModelKind,
    /// Its name in TOML, on command lines and in checkpoints.
    pub name: &'static str,
    /// One line of help (for `--model`).
    pub help: &'static str,
    /// Whether building it reads the priors (object graphs).
    pub needs_priors: bool,
}

/// What the table needs of a model's configuration type; implemented beside each model.
pub(crate) trait ModelConfig: Clone {
    /// The model it builds.
    type Model: ActorCritic;
    /// Whether [`build_model`](Self::build_model) reads the priors.
    const NEEDS_PRIORS: bool;
    /// The configuration at a preset (seed 1, the reference's).
    fn for_preset(preset: Preset) -> Self;
    /// The seed of the weight initialisation.
    fn init_seed(&self) -> u64;
    /// The same configuration with another initialisation seed.
    fn reseed(self, seed: u64) -> Self;
    /// The inputs the model reads.
    fn input_layout(&self) -> InputLayout;
    /// The depth scale the encoder must use for this model.
    fn depth_scale(&self) -> f32;
    /// Builds the model.
    fn build_model(&self, priors: &Priors, device: &Device) -> Result<Self::Model>;
    /// Builds the model without priors (graph constants zero), for a checkpoint to overwrite.
    fn build_shell(&self, device: &Device) -> Self::Model;
    /// The configuration a model was built from.
    fn config_of(model: &Self::Model) -> &Self;
}

/// `a, b or c`.
fn or_list(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [one] => (*one).to_owned(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

impl ModelKind {
    /// This kind's row of [`MODELS`].
    pub fn spec(self) -> &'static ModelSpec {
        &MODELS[self as usize]
    }

    /// The name used in TOML, on command lines and in checkpoints.
    pub const fn name(self) -> &'static str {
        MODELS[self as usize].name
    }

    /// One line of help (for `--model`).
    pub const fn help(self) -> &'static str {
        MODELS[self as usize].help
    }

    /// Whether the model needs the priors (object graphs) to be built.
    pub const fn needs_priors(self) -> bool {
        MODELS[self as usize].needs_priors
    }

    /// The names the parser accepts, as the unknown-name error lists them
    /// (`a3c, gcn, … or mjolnir-r`).
    pub fn expected() -> String {
        or_list(&Self::NAMES)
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
        MODELS
            .iter()
            .find(|m| m.name == s)
            .map(|m| m.kind)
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

    /// The names the parser accepts, as the unknown-name error lists them.
    pub fn expected() -> String {
        or_list(&Self::ALL.map(Preset::name))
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

impl AnyConfig {
    /// The preset this configuration equals, seed aside (`None` for custom sizes).
    pub fn matching_preset(&self) -> Option<Preset> {
        Preset::ALL
            .into_iter()
            .find(|p| AnyConfig::preset(self.kind(), *p).with_seed(self.seed()) == *self)
    }
}

impl AnyModel {
    /// The SAVN model, if this is one (for its diagnostics).
    pub fn as_savn(&self) -> Option<&Savn> {
        match self {
            AnyModel::Savn(m) => Some(m),
            _ => None,
        }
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
    fn the_error_lists_read_the_table() {
        assert_eq!(
            ModelKind::expected(),
            "a3c, gcn, savn, mjolnir-o or mjolnir-r"
        );
        assert_eq!(
            Error::UnknownKind("x".into()).to_string(),
            "unknown model kind `x` (expected a3c, gcn, savn, mjolnir-o or mjolnir-r)"
        );
        assert_eq!(
            Error::UnknownPreset("big".into()).to_string(),
            "unknown preset `big` (expected paper or compact)"
        );
        for (i, m) in MODELS.iter().enumerate() {
            assert_eq!(m.kind as usize, i);
            assert_eq!(m.kind.spec(), m);
            assert_eq!(ModelKind::NAMES[i], m.name);
        }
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

    #[test]
    fn serde_names_are_the_table_names() {
        for k in ModelKind::ALL {
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{k}\""));
            let c = serde_json::to_value(AnyConfig::preset(k, Preset::Compact)).unwrap();
            assert_eq!(c["kind"], k.name());
        }
    }
}

//! [`PriorConfig`]: where the relation prior comes from (`[prior]` in a run's TOML).

use std::collections::BTreeMap;
use std::path::PathBuf;

use scene_core::{DataDir, ObjectType, Split};
use serde::{Deserialize, Serialize};

use crate::{DeriveOptions, Error, JsonOptions, RelationPrior, Result, UnknownNames};

/// Where the relation prior comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PriorSource {
    /// Derived from the training scenes of the run's split (see [`crate::prior`]).
    #[default]
    TrainScenes,
    /// Read from a `{room: {target: {parent: p}}}` JSON table at `path`.
    Json,
}

/// Configuration of the relation prior (`[prior]` in a run's TOML).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PriorConfig {
    /// The source (`train-scenes`).
    pub source: PriorSource,
    /// The table for `source = "json"`; a relative path is relative to the data directory
    /// (the folder holding `ithor/` and `priors/`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<PathBuf>,
    /// For `train-scenes`: types that are never parents (unset: `["Floor"]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exclude_parents: Option<Vec<ObjectType>>,
    /// For `json`: what to do with unknown names (`reject`).
    pub unknown_names: UnknownNames,
    /// For `json`: renames applied before lookup.
    pub aliases: BTreeMap<String, ObjectType>,
}

impl PriorConfig {
    /// Checks that the fields fit the source.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] when `json` has no `path`, or a field of one source is set
    /// for the other.
    pub fn validate(&self) -> Result<()> {
        match self.source {
            PriorSource::TrainScenes => {
                if self.path.is_some() {
                    return Err(Error::config(
                        "prior.path",
                        "is only read with source = \"json\"",
                    ));
                }
                if self.unknown_names != UnknownNames::Reject || !self.aliases.is_empty() {
                    return Err(Error::config(
                        "prior.unknown_names/aliases",
                        "are only read with source = \"json\"",
                    ));
                }
            }
            PriorSource::Json => {
                if self.path.is_none() {
                    return Err(Error::config(
                        "prior.path",
                        "is required with source = \"json\"",
                    ));
                }
                if self.exclude_parents.is_some() {
                    return Err(Error::config(
                        "prior.exclude_parents",
                        "is only read with source = \"train-scenes\"",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Loads the prior: derives it from the training scenes of `split` in `data`, or reads
    /// the table.
    ///
    /// # Errors
    /// As [`PriorConfig::validate`], [`RelationPrior::load_train_split`] and
    /// [`RelationPrior::load_json`].
    pub fn load(&self, data: &DataDir, split: Split) -> Result<RelationPrior> {
        self.validate()?;
        match self.source {
            PriorSource::TrainScenes => {
                let opts = match &self.exclude_parents {
                    Some(e) => DeriveOptions {
                        exclude_parents: e.clone(),
                    },
                    None => DeriveOptions::default(),
                };
                RelationPrior::load_train_split(data, split, &opts)
            }
            PriorSource::Json => {
                let path = self.path.clone().unwrap_or_default();
                let path = if path.is_relative() {
                    data.root().join(path)
                } else {
                    path
                };
                let opts = JsonOptions {
                    unknown_names: self.unknown_names,
                    aliases: self.aliases.clone(),
                };
                RelationPrior::load_json(&path, &opts)
            }
        }
    }
}

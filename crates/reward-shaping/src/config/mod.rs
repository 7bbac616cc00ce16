//! Runtime configuration: [`RewardConfig`] (TOML-friendly, every field defaulted), built into
//! an [`AnyReward`] the trainer can hold without generics, and [`PriorConfig`] for the
//! relation prior.
//!
//! Files: `kinds.rs` (the table of reward kinds, which everything here reads), `any.rs`
//! ([`AnyReward`], [`AnyMemory`]), `prior_config.rs` ([`PriorConfig`]), `tests.rs`.
//!
//! ```toml
//! [reward]
//! kind = "depth"          # one of reward_kinds() (default binary)
//! payout = "new-best"
//! k = 0.1
//!
//! [prior]
//! source = "train-scenes" # or "json" with path = "priors/c2p_....json"
//! ```

use std::sync::Arc;

use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::Value;

use crate::{
    AreaConfig, BinaryConfig, DepthConfig, GeodesicConfig, ParentConfig, PotentialConfig,
    ReferenceConfig, RelationPrior, Result,
};

mod any;
mod kinds;
mod prior_config;
#[cfg(test)]
mod tests;

pub use any::{AnyMemory, AnyReward};
pub use kinds::{REWARD_KINDS, RewardKindInfo, kind_names, reward_kind, reward_kinds};
pub use prior_config::{PriorConfig, PriorSource};

/// Which reward to use, with its settings; `kind` selects the variant (default `binary`).
///
/// Deserializes from a table whose `kind` field names the variant and whose other fields are
/// that variant's (unknown fields are errors); serializes back to the same form. The names
/// and what each kind does are in [`reward_kinds`].
///
/// Serialization is serde's derive, whose tag is the variant name in kebab-case: it must be
/// the kind's name in the table (as the tests check), so that TOML files keep serde's layout
/// (`[[reward.terms]]` tables for a sum).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum RewardConfig {
    /// Pays nothing.
    None,
    /// r_bin.
    Binary(BinaryConfig),
    /// r_base.
    Parent(ParentConfig),
    /// r_depth.
    Depth(DepthConfig),
    /// r_area.
    Area(AreaConfig),
    /// The reference code's rewards.
    ReferenceCode(ReferenceConfig),
    /// Geodesic-distance shaping.
    Geodesic(GeodesicConfig),
    /// Potential-based shaping.
    Potential(PotentialConfig),
    /// A sum of rewards.
    Sum(SumConfig),
    /// A scaled reward.
    Scaled(ScaledConfig),
}

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig::Binary(BinaryConfig::default())
    }
}

/// `kind = "sum"`: the terms' rewards added term by term.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SumConfig {
    /// The rewards to add; each includes its own base reward, so zero the base of all but
    /// one (`step_penalty = 0`, `success = 0`, and `r_t = 5` for a partial reward, whose
    /// `R_t` is otherwise `success`).
    pub terms: Vec<RewardConfig>,
}

/// `kind = "scaled"`: a reward with every term multiplied by `factor`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScaledConfig {
    /// The factor (1).
    pub factor: f32,
    /// The scaled reward (binary).
    pub reward: Box<RewardConfig>,
}

impl Default for ScaledConfig {
    fn default() -> Self {
        ScaledConfig {
            factor: 1.0,
            reward: Box::default(),
        }
    }
}

impl<'de> Deserialize<'de> for RewardConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let mut fields = serde_json::Map::<String, Value>::deserialize(d)?;
        let kind = match fields.remove("kind") {
            None => return Ok(RewardConfig::default()),
            Some(Value::String(s)) => s,
            Some(v) => {
                return Err(D::Error::custom(format!(
                    "reward `kind` must be a string, got {v}"
                )));
            }
        };
        let Some(info) = reward_kind(&kind) else {
            return Err(D::Error::custom(format!(
                "unknown reward kind `{kind}` (expected one of {})",
                kind_names().join(", ")
            )));
        };
        info.parse(fields).map_err(D::Error::custom)
    }
}

impl RewardConfig {
    /// The kind's entry in [`reward_kinds`].
    pub fn info(&self) -> &'static RewardKindInfo {
        reward_kinds()
            .iter()
            .find(|k| k.is(self))
            .expect("every reward kind is in the table")
    }

    /// The `kind` name.
    pub fn kind(&self) -> &'static str {
        self.info().name
    }

    /// Whether the reward reads Pr(t | p), so the trainer must provide a real prior.
    pub fn needs_prior(&self) -> bool {
        self.info().needs_prior(self)
    }

    /// Whether the reward reads [`crate::Privileged`] knowledge.
    pub fn needs_privileged(&self) -> bool {
        self.info().needs_privileged(self)
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`crate::Error::InvalidConfig`] naming the field (dotted for nested rewards, e.g.
    /// `terms[1].k`).
    pub fn validate(&self) -> Result<()> {
        self.build(&Arc::new(RelationPrior::empty())).map(|_| ())
    }

    /// Builds the runtime reward, reading Pr(t | p) from `prior`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidConfig`] as [`RewardConfig::validate`].
    pub fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        self.info().build(self, prior)
    }
}

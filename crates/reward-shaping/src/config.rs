//! Runtime configuration: [`RewardConfig`] (TOML-friendly, every field defaulted), built into
//! an [`AnyReward`] the trainer can hold without generics, and [`PriorConfig`] for the
//! relation prior.
//!
//! ```toml
//! [reward]
//! kind = "depth"          # none, binary, parent, depth, area, reference-code, geodesic,
//!                         # potential, sum, scaled (default binary)
//! payout = "new-best"
//! k = 0.1
//!
//! [prior]
//! source = "train-scenes" # or "json" with path = "priors/c2p_....json"
//! ```

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use scene_core::{DataDir, ObjectType, Split};
use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::Value;

use crate::error::finite;
use crate::{
    AreaConfig, AreaReward, Binary, BinaryConfig, DepthConfig, DepthReward, DeriveOptions, Error,
    GeodesicConfig, GeodesicMemory, GeodesicReward, JsonOptions, NoReward, ObjectMemory,
    ParentConfig, ParentReward, PotentialConfig, PotentialMemory, PotentialReward, ReferenceConfig,
    ReferenceMemory, ReferenceReward, RelationPrior, Result, Reward, RewardTerms, StepContext,
    UnknownNames,
};

/// Which reward to use, with its settings; `kind` selects the variant (default `binary`).
///
/// Deserializes from a table whose `kind` field names the variant and whose other fields are
/// that variant's (unknown fields are errors); serializes back to the same form.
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

/// The names of `kind`.
pub const REWARD_KINDS: [&str; 10] = [
    "none",
    "binary",
    "parent",
    "depth",
    "area",
    "reference-code",
    "geodesic",
    "potential",
    "sum",
    "scaled",
];

impl<'de> Deserialize<'de> for RewardConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let mut map = serde_json::Map::<String, Value>::deserialize(d)?;
        let kind = match map.remove("kind") {
            None => "binary".to_owned(),
            Some(Value::String(s)) => s,
            Some(v) => {
                return Err(D::Error::custom(format!(
                    "reward `kind` must be a string, got {v}"
                )));
            }
        };
        fn parse<T: DeserializeOwned, E: serde::de::Error>(
            kind: &str,
            map: serde_json::Map<String, Value>,
        ) -> Result<T, E> {
            serde_json::from_value(Value::Object(map))
                .map_err(|e| E::custom(format!("reward kind `{kind}`: {e}")))
        }
        Ok(match kind.as_str() {
            "none" => {
                if let Some(field) = map.keys().next() {
                    return Err(D::Error::custom(format!(
                        "reward kind `none` has no field `{field}`"
                    )));
                }
                RewardConfig::None
            }
            "binary" => RewardConfig::Binary(parse(&kind, map)?),
            "parent" => RewardConfig::Parent(parse(&kind, map)?),
            "depth" => RewardConfig::Depth(parse(&kind, map)?),
            "area" => RewardConfig::Area(parse(&kind, map)?),
            "reference-code" => RewardConfig::ReferenceCode(parse(&kind, map)?),
            "geodesic" => RewardConfig::Geodesic(parse(&kind, map)?),
            "potential" => RewardConfig::Potential(parse(&kind, map)?),
            "sum" => RewardConfig::Sum(parse(&kind, map)?),
            "scaled" => RewardConfig::Scaled(parse(&kind, map)?),
            other => {
                return Err(D::Error::custom(format!(
                    "unknown reward kind `{other}` (expected one of {})",
                    REWARD_KINDS.join(", ")
                )));
            }
        })
    }
}

impl RewardConfig {
    /// The `kind` name.
    pub fn kind(&self) -> &'static str {
        match self {
            RewardConfig::None => "none",
            RewardConfig::Binary(_) => "binary",
            RewardConfig::Parent(_) => "parent",
            RewardConfig::Depth(_) => "depth",
            RewardConfig::Area(_) => "area",
            RewardConfig::ReferenceCode(_) => "reference-code",
            RewardConfig::Geodesic(_) => "geodesic",
            RewardConfig::Potential(_) => "potential",
            RewardConfig::Sum(_) => "sum",
            RewardConfig::Scaled(_) => "scaled",
        }
    }

    /// Whether the reward reads Pr(t | p), so the trainer must provide a real prior.
    pub fn needs_prior(&self) -> bool {
        match self {
            RewardConfig::None | RewardConfig::Binary(_) | RewardConfig::Geodesic(_) => false,
            RewardConfig::Parent(_)
            | RewardConfig::Depth(_)
            | RewardConfig::Area(_)
            | RewardConfig::ReferenceCode(_) => true,
            RewardConfig::Potential(p) => p.parents,
            RewardConfig::Sum(s) => s.terms.iter().any(RewardConfig::needs_prior),
            RewardConfig::Scaled(s) => s.reward.needs_prior(),
        }
    }

    /// Whether the reward reads [`crate::Privileged`] knowledge.
    pub fn needs_privileged(&self) -> bool {
        match self {
            RewardConfig::Geodesic(_) => true,
            RewardConfig::Sum(s) => s.terms.iter().any(RewardConfig::needs_privileged),
            RewardConfig::Scaled(s) => s.reward.needs_privileged(),
            _ => false,
        }
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the field (dotted for nested rewards, e.g.
    /// `terms[1].k`).
    pub fn validate(&self) -> Result<()> {
        self.build(&Arc::new(RelationPrior::empty())).map(|_| ())
    }

    /// Builds the runtime reward, reading Pr(t | p) from `prior`.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] as [`RewardConfig::validate`].
    pub fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        Ok(match self {
            RewardConfig::None => AnyReward::None(NoReward),
            RewardConfig::Binary(c) => AnyReward::Binary(Binary::new(*c)?),
            RewardConfig::Parent(c) => AnyReward::Parent(ParentReward::new(*c, prior.clone())?),
            RewardConfig::Depth(c) => AnyReward::Depth(DepthReward::new(*c, prior.clone())?),
            RewardConfig::Area(c) => AnyReward::Area(AreaReward::new(*c, prior.clone())?),
            RewardConfig::ReferenceCode(c) => {
                AnyReward::Reference(ReferenceReward::new(*c, prior.clone())?)
            }
            RewardConfig::Geodesic(c) => AnyReward::Geodesic(GeodesicReward::new(*c)?),
            RewardConfig::Potential(c) => {
                AnyReward::Potential(PotentialReward::new(*c, prior.clone())?)
            }
            RewardConfig::Sum(s) => {
                if s.terms.is_empty() {
                    return Err(Error::config("terms", "must hold at least one reward"));
                }
                let terms = s
                    .terms
                    .iter()
                    .enumerate()
                    .map(|(i, t)| {
                        t.build(prior)
                            .map_err(|e| e.in_field(&format!("terms[{i}]")))
                    })
                    .collect::<Result<Vec<_>>>()?;
                AnyReward::Sum(terms)
            }
            RewardConfig::Scaled(s) => {
                finite("factor", s.factor)?;
                let inner = s.reward.build(prior).map_err(|e| e.in_field("reward"))?;
                AnyReward::Scaled {
                    factor: s.factor,
                    inner: Box::new(inner),
                }
            }
        })
    }
}

/// A reward of any configured kind, for holding without generics.
#[derive(Debug, Clone)]
pub enum AnyReward {
    /// [`NoReward`].
    None(NoReward),
    /// [`Binary`].
    Binary(Binary),
    /// [`ParentReward`].
    Parent(ParentReward),
    /// [`DepthReward`].
    Depth(DepthReward),
    /// [`AreaReward`].
    Area(AreaReward),
    /// [`ReferenceReward`].
    Reference(ReferenceReward),
    /// [`GeodesicReward`].
    Geodesic(GeodesicReward),
    /// [`PotentialReward`].
    Potential(PotentialReward),
    /// A sum, term by term.
    Sum(Vec<AnyReward>),
    /// A scaled reward.
    Scaled {
        /// The factor.
        factor: f32,
        /// The scaled reward.
        inner: Box<AnyReward>,
    },
}

/// The memory of an [`AnyReward`]. [`Reward::reset`] (or [`Reward::new_memory`]) gives it the
/// right shape; a step with a memory of the wrong shape replaces it first (allocating once).
#[derive(Debug, Clone, Default)]
pub enum AnyMemory {
    /// For the memoryless rewards (and the not-yet-reset memory).
    #[default]
    Empty,
    /// For `parent`, `depth` and `area`.
    Objects(ObjectMemory),
    /// For `reference-code`.
    Reference(ReferenceMemory),
    /// For `geodesic`.
    Geodesic(GeodesicMemory),
    /// For `potential`.
    Potential(PotentialMemory),
    /// One memory per term of a sum.
    Sum(Vec<AnyMemory>),
}

impl AnyReward {
    /// The `kind` name of the reward.
    pub fn kind(&self) -> &'static str {
        match self {
            AnyReward::None(_) => "none",
            AnyReward::Binary(_) => "binary",
            AnyReward::Parent(_) => "parent",
            AnyReward::Depth(_) => "depth",
            AnyReward::Area(_) => "area",
            AnyReward::Reference(_) => "reference-code",
            AnyReward::Geodesic(_) => "geodesic",
            AnyReward::Potential(_) => "potential",
            AnyReward::Sum(_) => "sum",
            AnyReward::Scaled { .. } => "scaled",
        }
    }

    /// [`Reward::step`] for sums, scaled rewards and memories of the wrong shape; kept out of
    /// line so the common, flat case stays small enough to inline.
    #[inline(never)]
    fn step_nested(&self, memory: &mut AnyMemory, ctx: &StepContext<'_>) -> RewardTerms {
        match (self, &mut *memory) {
            (AnyReward::Sum(rs), AnyMemory::Sum(ms)) if rs.len() == ms.len() => rs
                .iter()
                .zip(ms.iter_mut())
                .fold(RewardTerms::ZERO, |acc, (r, m)| acc + r.step(m, ctx)),
            // A wrong-shaped memory is replaced by the inner reward's own fallback.
            (AnyReward::Scaled { factor, inner }, m) => inner.step(m, ctx).scaled(*factor),
            _ => {
                *memory = self.new_memory();
                self.step(memory, ctx)
            }
        }
    }

    /// A default memory of the right shape.
    fn blank(&self) -> AnyMemory {
        match self {
            AnyReward::None(_) | AnyReward::Binary(_) => AnyMemory::Empty,
            AnyReward::Parent(_) | AnyReward::Depth(_) | AnyReward::Area(_) => {
                AnyMemory::Objects(ObjectMemory::default())
            }
            AnyReward::Reference(_) => AnyMemory::Reference(ReferenceMemory::default()),
            AnyReward::Geodesic(_) => AnyMemory::Geodesic(GeodesicMemory::default()),
            AnyReward::Potential(_) => AnyMemory::Potential(PotentialMemory::default()),
            AnyReward::Sum(rs) => AnyMemory::Sum(rs.iter().map(AnyReward::blank).collect()),
            AnyReward::Scaled { inner, .. } => inner.blank(),
        }
    }

    /// Whether `m` has the right shape.
    fn fits(&self, m: &AnyMemory) -> bool {
        match (self, m) {
            (AnyReward::None(_) | AnyReward::Binary(_), _) => true,
            (
                AnyReward::Parent(_) | AnyReward::Depth(_) | AnyReward::Area(_),
                AnyMemory::Objects(_),
            )
            | (AnyReward::Reference(_), AnyMemory::Reference(_))
            | (AnyReward::Geodesic(_), AnyMemory::Geodesic(_))
            | (AnyReward::Potential(_), AnyMemory::Potential(_)) => true,
            (AnyReward::Sum(rs), AnyMemory::Sum(ms)) => {
                rs.len() == ms.len() && rs.iter().zip(ms).all(|(r, m)| r.fits(m))
            }
            (AnyReward::Scaled { inner, .. }, m) => inner.fits(m),
            _ => false,
        }
    }
}

impl Reward for AnyReward {
    type Memory = AnyMemory;

    #[inline]
    fn step(&self, memory: &mut AnyMemory, ctx: &StepContext<'_>) -> RewardTerms {
        match (self, &mut *memory) {
            (AnyReward::None(r), _) => r.step(&mut (), ctx),
            (AnyReward::Binary(r), _) => r.step(&mut (), ctx),
            (AnyReward::Parent(r), AnyMemory::Objects(m)) => r.step(m, ctx),
            (AnyReward::Depth(r), AnyMemory::Objects(m)) => r.step(m, ctx),
            (AnyReward::Area(r), AnyMemory::Objects(m)) => r.step(m, ctx),
            (AnyReward::Reference(r), AnyMemory::Reference(m)) => r.step(m, ctx),
            (AnyReward::Geodesic(r), AnyMemory::Geodesic(m)) => r.step(m, ctx),
            (AnyReward::Potential(r), AnyMemory::Potential(m)) => r.step(m, ctx),
            _ => self.step_nested(memory, ctx),
        }
    }

    fn reset(&self, memory: &mut AnyMemory) {
        if !self.fits(memory) {
            *memory = self.blank();
        }
        match (self, memory) {
            (AnyReward::Parent(r), AnyMemory::Objects(m)) => r.reset(m),
            (AnyReward::Depth(r), AnyMemory::Objects(m)) => r.reset(m),
            (AnyReward::Area(r), AnyMemory::Objects(m)) => r.reset(m),
            (AnyReward::Reference(r), AnyMemory::Reference(m)) => r.reset(m),
            (AnyReward::Geodesic(r), AnyMemory::Geodesic(m)) => r.reset(m),
            (AnyReward::Potential(r), AnyMemory::Potential(m)) => r.reset(m),
            (AnyReward::Sum(rs), AnyMemory::Sum(ms)) => {
                for (r, m) in rs.iter().zip(ms.iter_mut()) {
                    r.reset(m);
                }
            }
            (AnyReward::Scaled { inner, .. }, m) => inner.reset(m),
            _ => {}
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partial::test_util::*;
    use crate::{Payout, ReferenceVariant};
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use scene_core::ObjectType::{CounterTop, DiningTable, Toaster};
    use scene_core::{Action, RoomType};

    fn from_toml(text: &str) -> Result<RewardConfig, toml::de::Error> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            reward: RewardConfig,
        }
        toml::from_str::<File>(text).map(|f| f.reward)
    }

    #[test]
    fn toml_configs_with_defaults() {
        let c = from_toml("[reward]\nkind = \"depth\"\npayout = \"increment\"\nk = 0.2\n").unwrap();
        assert_eq!(
            c,
            RewardConfig::Depth(DepthConfig {
                payout: Payout::Increment,
                k: 0.2,
                ..DepthConfig::default()
            })
        );
        assert_eq!(from_toml("[reward]\n").unwrap(), RewardConfig::default());
        // Integers are accepted where floats are expected.
        let c = from_toml("[reward]\nkind = \"binary\"\nsuccess = 10\n").unwrap();
        assert_eq!(
            c,
            RewardConfig::Binary(BinaryConfig {
                success: 10.0,
                ..BinaryConfig::default()
            })
        );
        let c = from_toml(
            "[reward]\nkind = \"reference-code\"\nvariant = \"dense-bbox\"\nsuccess_bonus = \"branch\"\n",
        )
        .unwrap();
        let RewardConfig::ReferenceCode(r) = c else {
            panic!("{c:?}")
        };
        assert_eq!(r.variant, ReferenceVariant::DenseBbox);
        let c = from_toml(
            "[reward]\nkind = \"sum\"\n[[reward.terms]]\nkind = \"depth\"\n[[reward.terms]]\nkind = \"geodesic\"\nstep_penalty = 0\nsuccess = 0\n",
        )
        .unwrap();
        assert!(c.needs_prior() && c.needs_privileged());
        let RewardConfig::Sum(s) = &c else {
            panic!("{c:?}")
        };
        assert_eq!(s.terms.len(), 2);
        assert_eq!(
            from_toml("[reward]\nkind = \"none\"\n").unwrap(),
            RewardConfig::None
        );
    }

    #[test]
    fn toml_errors_name_the_problem() {
        let e = from_toml("[reward]\nkind = \"depth\"\npayot = \"new-best\"\n").unwrap_err();
        assert!(e.to_string().contains("unknown field `payot`"), "{e}");
        let e = from_toml("[reward]\nkind = \"dpeth\"\n").unwrap_err();
        assert!(e.to_string().contains("unknown reward kind `dpeth`"), "{e}");
        let e = from_toml("[reward]\nkind = \"none\"\nk = 1\n").unwrap_err();
        assert!(e.to_string().contains("no field `k`"), "{e}");
        let e = from_toml("[reward]\nkind = 3\n").unwrap_err();
        assert!(e.to_string().contains("must be a string"), "{e}");
        let e = from_toml("[reward]\nkind = \"area\"\npayout = \"sometimes\"\n").unwrap_err();
        assert!(e.to_string().contains("sometimes"), "{e}");
    }

    #[test]
    fn every_kind_round_trips_through_toml_and_json() {
        let all = [
            RewardConfig::None,
            RewardConfig::default(),
            RewardConfig::Parent(ParentConfig {
                max_distance: Some(1.0),
                ..ParentConfig::default()
            }),
            RewardConfig::Parent(ParentConfig::default()),
            RewardConfig::Depth(DepthConfig::default()),
            RewardConfig::Area(AreaConfig::default()),
            RewardConfig::Area(AreaConfig {
                success: 0.0,
                r_t: Some(5.0),
                ..AreaConfig::default()
            }),
            RewardConfig::ReferenceCode(ReferenceConfig::default()),
            RewardConfig::Geodesic(GeodesicConfig::default()),
            RewardConfig::Potential(PotentialConfig::default()),
            RewardConfig::Sum(SumConfig {
                terms: vec![RewardConfig::default(), RewardConfig::None],
            }),
            RewardConfig::Scaled(ScaledConfig::default()),
        ];
        for c in all {
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(
                serde_json::from_str::<RewardConfig>(&json).unwrap(),
                c,
                "{json}"
            );
            #[derive(Serialize, Deserialize)]
            struct File {
                reward: RewardConfig,
            }
            let text = toml::to_string(&File { reward: c.clone() }).unwrap();
            assert_eq!(toml::from_str::<File>(&text).unwrap().reward, c, "{text}");
            assert!(c.validate().is_ok());
            assert_eq!(c.build(&kitchen_prior()).unwrap().kind(), c.kind());
        }
    }

    #[test]
    fn validation_errors_name_nested_fields() {
        let c = RewardConfig::Sum(SumConfig {
            terms: vec![
                RewardConfig::default(),
                RewardConfig::Depth(DepthConfig {
                    k: -1.0,
                    ..DepthConfig::default()
                }),
            ],
        });
        let e = c.validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid reward configuration: `terms[1].k` must be >= 0, got -1"
        );
        assert!(RewardConfig::Sum(SumConfig::default()).validate().is_err());
        let c = RewardConfig::Scaled(ScaledConfig {
            factor: f32::INFINITY,
            ..ScaledConfig::default()
        });
        assert!(c.validate().is_err());
    }

    #[test]
    fn any_reward_matches_the_typed_rewards() {
        let prior = kitchen_prior();
        let frame = [
            see(0, Toaster, false, 0.04, 2.0),
            see(1, CounterTop, true, 0.3, 1.0),
        ];
        let ctx = toaster_step(&frame);
        let typed = DepthReward::new(DepthConfig::default(), prior.clone()).unwrap();
        let any = RewardConfig::Depth(DepthConfig::default())
            .build(&prior)
            .unwrap();
        let (mut tm, mut am) = (typed.new_memory(), AnyMemory::default());
        for _ in 0..3 {
            let (a, b) = (typed.step(&mut tm, &ctx), any.step(&mut am, &ctx));
            assert_relative_eq!(a.total(), b.total());
        }
        // A sum of a scaled depth and a base-less binary, stepped with a wrong-shaped memory.
        let sum = RewardConfig::Sum(SumConfig {
            terms: vec![
                RewardConfig::Scaled(ScaledConfig {
                    factor: 2.0,
                    reward: Box::new(RewardConfig::Depth(DepthConfig::default())),
                }),
                RewardConfig::Binary(BinaryConfig::default()),
            ],
        })
        .build(&prior)
        .unwrap();
        let mut m = AnyMemory::Geodesic(GeodesicMemory::default());
        let t = sum.step(&mut m, &ctx);
        let depth_first = 0.5 * 0.7 + 0.45 * 0.85;
        assert_relative_eq!(t.partial(), 2.0 * depth_first, epsilon = 1e-6);
        assert_relative_eq!(t.step_penalty, -0.03, epsilon = 1e-7);
        assert_relative_eq!(sum.step(&mut m, &ctx).partial(), 0.0);
        sum.reset(&mut m);
        assert_relative_eq!(
            sum.step(&mut m, &ctx).partial(),
            2.0 * depth_first,
            epsilon = 1e-6
        );
        let done =
            StepContext::new(Action::Done, Toaster, RoomType::Kitchen, &frame).with_success(true);
        assert_relative_eq!(sum.step(&mut m, &done).total(), 15.0);
    }

    #[test]
    fn prior_configs() {
        let data = DataDir::discover(None).unwrap();
        let json = PriorConfig {
            source: PriorSource::Json,
            path: Some("priors/c2p_prob_ithor_v3_objectgoalnav_abc023b.json".into()),
            ..PriorConfig::default()
        };
        let prior = json.load(&data, Split::Paper).unwrap();
        assert_relative_eq!(
            prior.probability(RoomType::Kitchen, Toaster, CounterTop),
            0.9
        );
        let text = "source = \"json\"\npath = \"priors/x.json\"\naliases = { TableTop = \"DiningTable\" }\n";
        let c: PriorConfig = toml::from_str(text).unwrap();
        assert_eq!(c.aliases.get("TableTop"), Some(&DiningTable));
        assert!(matches!(c.load(&data, Split::Paper), Err(Error::Io { .. })));
        for bad in [
            PriorConfig {
                source: PriorSource::Json,
                ..PriorConfig::default()
            },
            PriorConfig {
                path: Some("x.json".into()),
                ..PriorConfig::default()
            },
            PriorConfig {
                source: PriorSource::Json,
                path: Some("x.json".into()),
                exclude_parents: Some(vec![]),
                ..PriorConfig::default()
            },
            PriorConfig {
                unknown_names: UnknownNames::Skip,
                ..PriorConfig::default()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
        assert!(toml::from_str::<PriorConfig>("sorce = \"json\"").is_err());
        assert!(PriorConfig::default().validate().is_ok());
    }

    #[test]
    fn a_sum_of_depth_and_area_pays_one_base_and_both_partials() {
        // The documented way to add two partial rewards: zero the base of one and keep its R_t.
        let text = "[reward]\nkind = \"sum\"\n[[reward.terms]]\nkind = \"depth\"\n\
                    [[reward.terms]]\nkind = \"area\"\nstep_penalty = 0\nsuccess = 0\nr_t = 5\n";
        let sum = from_toml(text).unwrap().build(&kitchen_prior()).unwrap();
        let mut m = sum.new_memory();
        let first = [see(0, Toaster, false, 0.04, 2.0)];
        let t = sum.step(&mut m, &toaster_step(&first));
        assert_relative_eq!(t.step_penalty, -0.01);
        assert_relative_eq!(t.partial_target, 0.35, epsilon = 1e-6);
        // The box grows to 0.16: depth pays 0.5 · 0.85 at 1 m, area 0.5 · (1 − √(1/4)).
        let nearer = [see(0, Toaster, false, 0.16, 1.0)];
        let t = sum.step(&mut m, &toaster_step(&nearer));
        assert_relative_eq!(t.partial_target, 0.425 + 0.25, epsilon = 1e-6);
        let done =
            StepContext::new(Action::Done, Toaster, RoomType::Kitchen, &nearer).with_success(true);
        assert_relative_eq!(sum.step(&mut m, &done).total(), 5.0);
    }

    /// Every kind's default configuration (and a sum), under random actions and success flags.
    fn every_kind() -> Vec<RewardConfig> {
        vec![
            RewardConfig::default(),
            RewardConfig::Parent(ParentConfig::default()),
            RewardConfig::Depth(DepthConfig::default()),
            RewardConfig::Area(AreaConfig::default()),
            RewardConfig::ReferenceCode(ReferenceConfig::default()),
            RewardConfig::ReferenceCode(ReferenceConfig {
                variant: ReferenceVariant::DenseDepth,
                ..ReferenceConfig::default()
            }),
            RewardConfig::Geodesic(GeodesicConfig::default()),
            RewardConfig::Potential(PotentialConfig::default()),
            RewardConfig::Sum(SumConfig {
                terms: vec![
                    RewardConfig::Depth(DepthConfig::default()),
                    RewardConfig::Area(AreaConfig {
                        step_penalty: 0.0,
                        success: 0.0,
                        r_t: Some(5.0),
                        ..AreaConfig::default()
                    }),
                ],
            }),
        ]
    }

    proptest! {
        #[test]
        fn sums_and_scales_add_up(episode in arb_episode(), factor in -2.0f32..2.0) {
            let prior = kitchen_prior();
            let area_cfg = AreaConfig { step_penalty: 0.0, success: 0.0, r_t: Some(5.0), ..AreaConfig::default() };
            let depth = RewardConfig::Depth(DepthConfig::default()).build(&prior).unwrap();
            let area = RewardConfig::Area(area_cfg).build(&prior).unwrap();
            let both = RewardConfig::Sum(SumConfig { terms: vec![
                RewardConfig::Depth(DepthConfig::default()),
                RewardConfig::Scaled(ScaledConfig { factor, reward: Box::new(RewardConfig::Area(area_cfg)) }),
            ]}).build(&prior).unwrap();
            let (mut md, mut ma, mut mb) = (depth.new_memory(), area.new_memory(), both.new_memory());
            for frame in &episode {
                let ctx = toaster_step(frame);
                let a = area.step(&mut ma, &ctx);
                // The base-less area term pays partials only.
                prop_assert!(a.step_penalty.abs() < 1e-9 && a.success.abs() < 1e-9);
                let want = depth.step(&mut md, &ctx).total() + factor * a.total();
                let got = both.step(&mut mb, &ctx).total();
                prop_assert!((want - got).abs() < 1e-5);
            }
        }

        /// For every kind: each term is finite, and the success term is paid exactly on a
        /// successful Done (5) and is 0 on every other step.
        #[test]
        fn every_kind_pays_success_only_on_a_successful_done(
            steps in proptest::collection::vec((0usize..6, any::<bool>(), arb_frame(), 0.0f32..5.0), 1..40),
        ) {
            for cfg in every_kind() {
                let r = cfg.build(&kitchen_prior()).unwrap();
                let mut m = r.new_memory();
                for (i, (a, success, frame, d)) in steps.iter().enumerate() {
                    let action = Action::ALL[*a];
                    let success = *success && action == Action::Done;
                    let ctx = toaster_step(frame)
                        .with_success(success)
                        .with_privileged(*d, 0.25)
                        .with_state(scene_core::AgentState {
                            x: i as i32 % 3,
                            z: 0,
                            rotation: scene_core::Rotation::from_steps(0),
                            horizon: 0,
                        });
                    let mut ctx = ctx;
                    ctx.action = action;
                    ctx.terminal = action == Action::Done;
                    let t = r.step(&mut m, &ctx);
                    for v in [t.step_penalty, t.success, t.partial_target, t.partial_parents, t.shaping] {
                        prop_assert!(v.is_finite(), "{}: {:?}", cfg.kind(), t);
                    }
                    if success {
                        prop_assert!((t.success - 5.0).abs() < 1e-6, "{}: {:?}", cfg.kind(), t);
                    } else {
                        prop_assert!(t.success.abs() < 1e-9, "{}: {:?}", cfg.kind(), t);
                    }
                    if action == Action::Done {
                        r.reset(&mut m);
                    }
                }
            }
        }
    }
}

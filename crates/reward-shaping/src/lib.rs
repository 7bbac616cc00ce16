//! Rewards of objnav: the four rewards of "Role of reward shaping in object-goal navigation"
//! (Madhavan, Pal, Christensen 2022), the reference code's exact behaviour, and two successors.
//!
//! A reward sees a step as plain data, a [`StepContext`]: the action, success, the target and
//! room types, and the [`Sighting`]s of the objects in frame (type, visibility, box area, mean
//! box depth), plus optional privileged simulator knowledge and the agent's [`StateKey`]. It
//! returns [`RewardTerms`], the reward broken into named parts for logs.
//!
//! Main types:
//! - [`Reward`]: an immutable, shareable spec with an explicit per-episode memory the caller
//!   owns; [`NoReward`], [`Sum`] and [`Scaled`] come with it.
//! - The variants: [`Binary`] (r_bin), [`ParentReward`] (r_base), [`DepthReward`] (r_depth),
//!   [`AreaReward`] (r_area) with a [`Payout`] rule (the last three are one
//!   [`PartialReward`] with a different [`Measure`]), [`ReferenceReward`] (the reference code,
//!   quirks included), [`GeodesicReward`] and [`PotentialReward`].
//! - [`RewardConfig`] (serde, TOML-friendly) builds an [`AnyReward`], which the trainer holds
//!   without generics, with an [`AnyMemory`] per running episode. [`reward_kinds`] is the
//!   table of kinds (name, help, parsing, constructor) that configuration reads;
//!   [`kind_names`] lists the names for a command line.
//! - [`RelationPrior`]: Pr(t | p) derived from a split's training scenes or read from a table;
//!   [`TargetSet`]: the targets per room type (types, or groups such as SAVN's `Lamp`).
//!
//! `docs/REWARDS.md` lists every variant with its formula, defaults and deviations.
//!
//! ```
//! use std::sync::Arc;
//! use reward_shaping::{RelationPrior, Reward, RewardConfig, Sighting, StepContext};
//! use scene_core::{Action, ObjectType, RoomType};
//!
//! // In a run's TOML: [reward] kind = "depth", payout = "new-best", k = 0.1.
//! let config: RewardConfig = serde_json::from_str(r#"{"kind": "depth", "payout": "new-best"}"#)?;
//! let prior = Arc::new(RelationPrior::from_entries([(
//!     RoomType::Kitchen,
//!     ObjectType::Toaster,
//!     ObjectType::CounterTop,
//!     0.9,
//! )])?);
//! let reward = config.build(&prior)?;
//! let mut memory = reward.new_memory(); // one per running episode
//!
//! let seen = [Sighting {
//!     object: 7,
//!     object_type: ObjectType::CounterTop,
//!     visible: true,
//!     box_area: 0.25,
//!     mean_box_depth: 1.0,
//! }];
//! let ctx = StepContext::new(Action::MoveAhead, ObjectType::Toaster, RoomType::Kitchen, &seen);
//! let terms = reward.step(&mut memory, &ctx);
//! // R_t · Pr · k · (1 − 0.15 · d) = 5 · 0.9 · 0.1 · 0.85, plus the step penalty.
//! assert!((terms.partial_parents - 0.3825).abs() < 1e-6);
//! assert!((terms.total() - 0.3725).abs() < 1e-6);
//!
//! reward.reset(&mut memory); // before the next episode
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod area;
mod binary;
mod config;
mod context;
mod depth;
mod error;
mod geodesic;
mod parent;
mod partial;
mod potential;
pub mod prior;
mod reference;
mod reward;
mod targets;
mod terms;
mod visited;

pub use area::{AreaConfig, AreaReward, area_factor};
pub use binary::{Binary, BinaryConfig};
pub use config::{
    AnyMemory, AnyReward, PriorConfig, PriorSource, REWARD_KINDS, RewardConfig, RewardKindInfo,
    ScaledConfig, SumConfig, kind_names, reward_kind, reward_kinds,
};
pub use context::{Privileged, Sighting, StateKey, StepContext};
pub use depth::{DepthConfig, DepthReward, depth_factor};
pub use error::{Error, Result};
pub use geodesic::{GeodesicConfig, GeodesicMemory, GeodesicReward};
pub use parent::{ParentConfig, ParentReward};
pub use partial::{
    Aggregate, DEFAULT_OBJECT_CAPACITY, MAX_OBJECT_INDEX, Measure, ObjectMemory, PartialConfig,
    PartialReward, PartialSettings, Payout, PenaltyMode, SightingRule,
};
pub use potential::{Phi, PotentialConfig, PotentialMemory, PotentialReward};
pub use prior::{DeriveOptions, JsonOptions, RelationPrior, UnknownNames};
pub use reference::{
    Gate, ReferenceConfig, ReferenceMemory, ReferenceReward, ReferenceVariant, SuccessBonus,
};
pub use reward::{NoReward, Reward, Scaled, Sum};
pub use targets::TargetSet;
pub use terms::RewardTerms;
pub use visited::VisitedStates;

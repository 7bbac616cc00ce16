//! The object-goal navigation environment of objnav, without a learning backend.
//!
//! Everything between the world (scene-core, perception, reward-shaping) and a learner:
//!
//! - [`SceneSet`]: the scenes an episode can be placed in (prepared observations and the task's
//!   view of each scene: state graph, goal states per target);
//! - [`NavEnv`]: one episode in progress: find an object of the target (a type, or any type
//!   of a group such as `Lamp`); success is a Done while an instance is visible; the reward of
//!   reward-shaping is paid per step;
//! - [`VecEnv`]: `B` environments stepped in lockstep with auto-reset and start masks, fed by an
//!   [`EpisodeSource`] (the reference's training sampler or a fixed episode list); training and
//!   evaluation both drive environments through it;
//! - [`Policy`]: what chooses actions; [`RandomPolicy`] and [`OraclePolicy`] are the floor and
//!   the ceiling, the networks implement it in `trainer`;
//! - [`episodes`]: the training sampler, fixed evaluation sets and the episode file;
//! - [`eval::play`] and [`metrics`]: the evaluation protocol (SR, SPL, `L ≥ 5`, per room type,
//!   mean and standard deviation over runs).
//!
//! `cargo tree -p nav-env` shows no deep-learning crate: a user who wants the environment, the
//! episode sets or the metrics builds none.
//!
//! ```no_run
//! use nav_env::{OraclePolicy, PlayOptions, SceneSet, eval, metrics};
//! use perception::PerceptionConfig;
//! use reward_shaping::{PriorConfig, RewardConfig};
//! use scene_core::{DataDir, Silent, Split, SplitPart};
//!
//! let data = DataDir::new(ithor_data::shipped()?)?;
//! let scenes = ["FloorPlan1".parse()?];
//! let cfg = PerceptionConfig::with_resolution(64);
//! let set = SceneSet::load(&data, &scenes, "prepared".as_ref(), &cfg, &Silent)?;
//! let reward = nav_env::build_reward(&RewardConfig::default(), &PriorConfig::default(), &data, Split::Paper)?;
//! let targets = |room| reward_shaping::TargetSet::Paper.targets(room);
//! let episodes = nav_env::episodes::generate(set.tasks(), &targets, Split::Ithor, SplitPart::Train, 20, 7)?;
//! let results = eval::play(&mut OraclePolicy, &set, &reward, &episodes.episodes, &PlayOptions::default(), &Silent)?;
//! let s = metrics::Summary::of(&results, metrics::PathMetric::Actions);
//! assert_eq!(s.all.success, 1.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod attribution;
pub mod env;
pub mod episodes;
mod error;
pub mod eval;
pub mod io;
pub mod metrics;
pub mod policy;
mod scenes;
#[cfg(test)]
mod testutil;
pub mod vec_env;

use std::sync::Arc;

use reward_shaping::{AnyReward, PriorConfig, RelationPrior, RewardConfig};
use scene_core::{DataDir, Split};

pub use env::{NavEnv, StepLimits, StepOutcome};
pub use error::{Error, Result};
pub use eval::{PlayOptions, play};
pub use policy::{OraclePolicy, Policy, RandomPolicy};
pub use scenes::{GoalPaths, SceneSet};
pub use vec_env::{
    EpisodeList, EpisodeSource, EpisodeStart, Finished, Sampled, Transitions, VecEnv,
};

/// The reward `reward` describes, with Pr(t | p) from `prior` (read from `data` for `split`'s
/// target list) when the reward needs one.
///
/// # Errors
/// Prior loading and reward configuration errors.
pub fn build_reward(
    reward: &RewardConfig,
    prior: &PriorConfig,
    data: &DataDir,
    split: Split,
) -> Result<AnyReward> {
    let prior = if reward.needs_prior() {
        prior.load(data, split)?
    } else {
        RelationPrior::empty()
    };
    Ok(reward.build(&Arc::new(prior))?)
}

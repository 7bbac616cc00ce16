//! Building what a run needs from its configuration and the data: the scene set and the reward.

use scene_core::{DataDir, Progress, SceneId};

use crate::Result;
use crate::config::RunConfig;
use nav_env::SceneSet;

/// Loads (or prepares, on first use) `scenes` as the run's perception settings say, into the
/// run's prepared-scene folder; `progress` advances by one per scene.
///
/// # Errors
/// Scene loading, preparation and I/O errors.
pub fn load_scenes(
    cfg: &RunConfig,
    data: &DataDir,
    scenes: &[SceneId],
    progress: &dyn Progress,
) -> Result<SceneSet> {
    Ok(SceneSet::load(
        data,
        scenes,
        &cfg.scenes.prepared_dir,
        &cfg.perception,
        progress,
    )?)
}

/// The run's reward, with Pr(t | p) from the configured source.
///
/// # Errors
/// Prior loading and reward configuration errors.
pub fn reward_for(cfg: &RunConfig, data: &DataDir) -> Result<reward_shaping::AnyReward> {
    Ok(nav_env::build_reward(
        &cfg.reward,
        &cfg.prior,
        data,
        cfg.scenes.split,
    )?)
}

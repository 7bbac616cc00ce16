//! Building what a run needs from the data: the world of prepared scenes and the reward.

use std::sync::Arc;

use indicatif::{ProgressBar, ProgressStyle};
use perception::vocab::Vocabulary;
use perception::{PreparedScene, Provenance};
use reward_shaping::AnyReward;
use scene_core::{DataDir, SceneId};

use crate::Result;
use crate::config::RunConfig;
use crate::env::World;

/// Loads (or prepares, on first use) `scenes` as the run's perception settings say, into the
/// run's prepared-scene folder.
///
/// # Errors
/// Scene loading, preparation and I/O errors.
pub fn load_world(
    cfg: &RunConfig,
    data: &DataDir,
    scenes: &[SceneId],
    progress: bool,
) -> Result<World> {
    let vocab = Vocabulary::load(data)?;
    let states: u64 = scenes.len() as u64;
    let bar = if progress {
        ProgressBar::new(states)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{msg:>14} [{elapsed_precise}] {wide_bar} {pos}/{len} scenes")
            .expect("a valid template"),
    );
    let mut prepared = Vec::with_capacity(scenes.len());
    for id in scenes {
        bar.set_message(id.to_string());
        let scene = data.load_scene(*id)?;
        let (p, how) = PreparedScene::load_or_build(
            &cfg.scenes.prepared_dir,
            &scene,
            &vocab,
            &cfg.perception,
            None,
        )?;
        if let Provenance::Rebuilt(why) = how {
            bar.println(format!("{id}: rebuilt ({why})"));
        }
        prepared.push(Arc::new(p));
        bar.inc(1);
    }
    bar.finish_and_clear();
    World::new(prepared)
}

/// The run's reward, with Pr(t | p) from the configured source.
///
/// # Errors
/// Prior loading and reward configuration errors.
pub fn reward_for(cfg: &RunConfig, data: &DataDir) -> Result<AnyReward> {
    let prior = if cfg.reward.needs_prior() {
        cfg.prior.load(data, cfg.scenes.split)?
    } else {
        reward_shaping::RelationPrior::empty()
    };
    Ok(cfg.reward.build(&Arc::new(prior))?)
}

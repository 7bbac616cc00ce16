//! The random policy over a real scene, scored by the evaluation protocol:
//! `cargo run --release -p nav-env --example random_policy` (on the shipped data).

use nav_env::{PlayOptions, RandomPolicy, SceneSet, build_reward, episodes, metrics, play};
use perception::PerceptionConfig;
use reward_shaping::{PriorConfig, RewardConfig, TargetSet};
use scene_core::{DataDir, Silent, Split, SplitPart};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = DataDir::new(ithor_data::shipped()?)?;
    let prepared = std::env::temp_dir().join("objnav-example-prepared");
    let perception = PerceptionConfig::with_resolution(64);
    let set = SceneSet::load(
        &data,
        &["FloorPlan1".parse()?],
        &prepared,
        &perception,
        &Silent,
    )?;
    let reward = build_reward(
        &RewardConfig::default(),
        &PriorConfig::default(),
        &data,
        Split::Paper,
    )?;
    let targets = |room| TargetSet::Paper.targets(room);
    let set_of = episodes::generate(
        set.tasks(),
        &targets,
        Split::Paper,
        SplitPart::Train,
        200,
        1,
    )?;
    let results = play(
        &mut RandomPolicy::new(1),
        &set,
        &reward,
        &set_of.episodes,
        &PlayOptions::default(),
        &Silent,
    )?;
    let s = metrics::Summary::of(&results, metrics::PathMetric::Actions);
    let line = format!(
        "random policy on FloorPlan1: SR {:.1} %, SPL {:.1} % over {} episodes",
        100.0 * s.all.success,
        100.0 * s.all.spl,
        s.all.episodes
    );
    std::io::Write::write_all(&mut std::io::stdout(), format!("{line}\n").as_bytes())?;
    Ok(())
}

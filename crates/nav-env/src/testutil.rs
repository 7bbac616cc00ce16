//! Fixtures of this crate's unit tests.

use std::sync::{Arc, OnceLock};

use perception::vocab::Vocabulary;
use perception::{PerceptionConfig, PreparedScene};
use reward_shaping::{AnyReward, RelationPrior, RewardConfig, TargetSet};
use scene_core::{DataDir, Split, SplitPart};

use crate::SceneSet;
use crate::episodes::{Episode, generate};

/// FloorPlan1 prepared at 32 px, once per test binary.
pub(crate) fn world() -> &'static SceneSet {
    static W: OnceLock<SceneSet> = OnceLock::new();
    W.get_or_init(|| {
        let data =
            DataDir::new(ithor_data::shipped().expect("the shipped data")).expect("a data folder");
        let scene = data.load_scene("FloorPlan1".parse().unwrap()).unwrap();
        let vocab = Vocabulary::load(&data).unwrap();
        let cfg = PerceptionConfig::with_resolution(32);
        let p = PreparedScene::build(&scene, &vocab, &cfg).unwrap();
        SceneSet::new(vec![Arc::new(p)]).unwrap()
    })
}

/// The binary reward.
pub(crate) fn binary() -> AnyReward {
    RewardConfig::default()
        .build(&Arc::new(RelationPrior::empty()))
        .unwrap()
}

/// `n` seeded episodes in FloorPlan1 (a train scene of the paper split).
pub(crate) fn episodes(n: usize, seed: u64) -> Vec<Episode> {
    let targets = |room| TargetSet::Paper.targets(room);
    generate(
        world().tasks(),
        &targets,
        Split::Paper,
        SplitPart::Train,
        n,
        seed,
    )
    .unwrap()
    .episodes
}

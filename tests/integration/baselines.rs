//! The baseline policies over whole episode sets of the real scenes: the oracle must reach
//! SR 100 % and SPL 100 % on every generated set (a joint test of the BFS, the success rule
//! and SPL), the random policy marks the floor.

use nav_env::episodes::generate;
use nav_env::metrics::{PathMetric, Summary};
use nav_env::{OraclePolicy, PlayOptions, RandomPolicy, play};
use nav_tests::{data, reward_of};
use reward_shaping::TargetSet;
use scene_core::{Silent, Split, SplitPart};
use trainer::config::RunConfig;
use trainer::setup::load_scenes;

/// Every test scene of `split` at 64 px, the set generated from them, and both baselines.
fn baselines_on(
    split: Split,
    part: SplitPart,
    targets: TargetSet,
    per_room: usize,
) -> (Summary, Summary) {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = RunConfig::default();
    cfg.perception.resolution = 64;
    cfg.scenes.prepared_dir = dir.path().to_owned();
    cfg.scenes.split = split;
    cfg.scenes.targets = targets;
    let scenes = split.scenes(part, None);
    let set = load_scenes(&cfg, data(), &scenes, &Silent).unwrap();
    let t = |room| targets.targets(room);
    let episodes = generate(set.tasks(), &t, split, part, per_room, 10)
        .unwrap()
        .episodes;
    assert_eq!(episodes.len(), 4 * per_room);
    for e in &episodes {
        assert!(targets.contains(e.scene.room_type(), e.target), "{e:?}");
    }
    if targets == TargetSet::Savn {
        // SAVN's Lamp (a desk or a floor lamp) and CoffeeMachine (v1's CoffeeMaker) are drawn
        // like the other targets, and the oracle solves them below.
        for name in ["Lamp", "CoffeeMachine"] {
            let t: scene_core::Target = name.parse().unwrap();
            assert!(episodes.iter().any(|e| e.target == t), "no {name} episode");
        }
    }
    let reward = reward_of(&cfg, "binary");
    let opts = PlayOptions::default();
    let oracle = play(&mut OraclePolicy, &set, &reward, &episodes, &opts, &Silent).unwrap();
    for r in &oracle {
        assert!(r.success && Some(r.length) == r.optimal, "{r:?}");
    }
    let random = play(
        &mut RandomPolicy::new(1),
        &set,
        &reward,
        &episodes,
        &opts,
        &Silent,
    )
    .unwrap();
    (
        Summary::of(&oracle, PathMetric::Actions),
        Summary::of(&random, PathMetric::Actions),
    )
}

#[test]
fn the_oracle_is_perfect_on_the_paper_test_set_of_all_40_scenes() {
    assert_eq!(Split::Paper.scenes(SplitPart::Test, None).len(), 40);
    let (oracle, random) = baselines_on(Split::Paper, SplitPart::Test, TargetSet::Paper, 250);
    approx::assert_relative_eq!(oracle.all.success, 1.0);
    approx::assert_relative_eq!(oracle.all.spl, 1.0);
    approx::assert_relative_eq!(oracle.long.success, 1.0);
    approx::assert_relative_eq!(oracle.long.spl, 1.0);
    eprintln!(
        "random policy, paper test set: SR {:.1} %, SPL {:.1} %, L>=5 SR {:.1} %",
        100.0 * random.all.success,
        100.0 * random.all.spl,
        100.0 * random.long.success
    );
    assert!(random.all.success < 0.25 && random.all.spl < random.all.success + 1e-12);
}

#[test]
fn the_oracle_is_perfect_on_the_savn_and_ithor_validation_sets() {
    for (split, targets) in [
        (Split::Savn, TargetSet::Savn),
        (Split::Ithor, TargetSet::Paper),
    ] {
        let (oracle, _) = baselines_on(split, SplitPart::Val, targets, 60);
        approx::assert_relative_eq!(oracle.all.success, 1.0);
        approx::assert_relative_eq!(oracle.all.spl, 1.0);
    }
}

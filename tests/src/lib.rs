//! Fixtures for objnav's integration tests.
//!
//! The tests read the real iTHOR data shipped in the repository (crate `ithor-data`) and build
//! tiny scenes in code where a hand-checked answer is needed.

use std::sync::OnceLock;

use scene_core::{DataDir, Scene, SceneId};

/// The data directory, found once per test binary.
///
/// # Panics
/// When the data is not found: the integration tests are meaningless without it.
pub fn data() -> &'static DataDir {
    static DATA: OnceLock<DataDir> = OnceLock::new();
    DATA.get_or_init(|| {
        DataDir::new(ithor_data::shipped().expect("the shipped iTHOR data")).expect("a data folder")
    })
}

/// All 120 real scenes, loaded once per test binary.
///
/// # Panics
/// When a scene fails to load (that failure is itself what the tests check first).
pub fn all_scenes() -> &'static [Scene] {
    static SCENES: OnceLock<Vec<Scene>> = OnceLock::new();
    SCENES.get_or_init(|| {
        SceneId::all()
            .map(|id| data().load_scene(id).expect("scene loads"))
            .collect()
    })
}

/// FloorPlan1 prepared at 64 px into `dir`, with the run configuration that matches it.
///
/// # Panics
/// When the scene cannot be prepared.
pub fn small_world(dir: &std::path::Path) -> (trainer::config::RunConfig, nav_env::SceneSet) {
    world_of(dir, "FloorPlan1")
}

/// One training scene prepared at 64 px into `dir`, with the run configuration that matches
/// it.
///
/// # Panics
/// When the scene cannot be prepared.
pub fn world_of(
    dir: &std::path::Path,
    scene: &str,
) -> (trainer::config::RunConfig, nav_env::SceneSet) {
    let mut cfg = trainer::config::RunConfig::default();
    cfg.perception.resolution = 64;
    cfg.scenes.prepared_dir = dir.to_owned();
    cfg.scenes.train = vec![scene.parse().expect("a scene name")];
    let world = trainer::setup::load_scenes(&cfg, data(), &cfg.scenes.train, &scene_core::Silent)
        .expect("FloorPlan1 prepares");
    (cfg, world)
}

/// The reward `kind` (with its defaults) as a run with `cfg` builds it
/// ([`trainer::setup::reward_for`]: Pr(t | p) from the configured prior).
///
/// # Panics
/// When `kind` is not a reward kind or its prior cannot be loaded.
pub fn reward_of(cfg: &trainer::config::RunConfig, kind: &str) -> reward_shaping::AnyReward {
    let mut cfg = cfg.clone();
    cfg.reward =
        serde_json::from_value(serde_json::json!({ "kind": kind })).expect("a reward kind");
    trainer::setup::reward_for(&cfg, data()).expect("the reward builds")
}

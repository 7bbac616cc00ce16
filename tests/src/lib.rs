//! Fixtures for objnav's integration tests.
//!
//! The tests read the real iTHOR data from `../shared/data` (found by
//! [`scene_core::DataDir::discover`]) and build tiny scenes in code where a hand-checked answer
//! is needed.

use std::sync::OnceLock;

use scene_core::{DataDir, Scene, SceneId};

/// The data directory, found once per test binary.
///
/// # Panics
/// When the data is not found: the integration tests are meaningless without it.
pub fn data() -> &'static DataDir {
    static DATA: OnceLock<DataDir> = OnceLock::new();
    DATA.get_or_init(|| DataDir::discover(None).expect("iTHOR data at ../shared/data"))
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

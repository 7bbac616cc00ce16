//! Shared fixtures of objnav's criterion benchmarks.
//!
//! Benches use the real iTHOR data shipped in `ithor-data` and seeded
//! inputs, so runs on one machine compare like with like.

use scene_core::{DataDir, Scene, SceneId};

/// Loads a real scene for a benchmark.
///
/// # Panics
/// When the data directory or the scene cannot be loaded: a benchmark without its input is
/// meaningless.
pub fn real_scene(name: &str) -> Scene {
    let data = DataDir::new(ithor_data::shipped().expect("the shipped iTHOR data"))
        .expect("a data folder");
    let id: SceneId = name.parse().expect("an iTHOR scene name");
    data.load_scene(id).expect("the scene loads")
}

/// The data directory for benchmarks.
///
/// # Panics
/// When no data directory is found.
pub fn data_dir() -> DataDir {
    DataDir::new(ithor_data::shipped().expect("the shipped iTHOR data")).expect("a data folder")
}

//! Prepares scenes in memory (as `objnav prepare` does, without the command line), timing
//! each, and optionally writes their `.prep` files: a driver for profiling preparation and
//! for comparing prepared files of two builds byte for byte.
//!
//! `cargo run --release -p perception --example prepare -- [resolution] [out-dir]`
//!
//! `SCENES=1,201,...` picks the FloorPlan numbers (default: all 120); `resolution` defaults
//! to 300. With `out-dir` each scene's file is written there under its usual name.
#![expect(clippy::print_stdout, reason = "a report on the terminal")]

use std::path::PathBuf;
use std::time::Instant;

use perception::vocab::Vocabulary;
use perception::{PerceptionConfig, PreparedScene};
use scene_core::{DataDir, SceneId};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let resolution: u32 = args.next().map_or(Ok(300), |a| a.parse())?;
    let out: Option<PathBuf> = args.next().map(PathBuf::from);
    let data = DataDir::new(ithor_data::shipped()?)?;
    let vocab = Vocabulary::load(&data)?;
    let cfg = PerceptionConfig::with_resolution(resolution);
    let ids: Vec<SceneId> = match std::env::var("SCENES") {
        Ok(list) => list
            .split(',')
            .map(|n| format!("FloorPlan{}", n.trim()).parse())
            .collect::<Result<_, _>>()?,
        Err(_) => SceneId::all().collect(),
    };
    if let Some(dir) = &out {
        std::fs::create_dir_all(dir)?;
    }
    let (mut states, mut secs) = (0usize, 0.0f64);
    for id in ids {
        let scene = data.load_scene(id)?;
        let t = Instant::now();
        let p = PreparedScene::build(&scene, &vocab, &cfg)?;
        let dt = t.elapsed().as_secs_f64();
        states += p.len();
        secs += dt;
        println!(
            "{:<14} {:>6} states {:>8.3} s {:>8.0} states/s",
            scene.name,
            p.len(),
            dt,
            p.len() as f64 / dt
        );
        if let Some(dir) = &out {
            p.write(&dir.join(PreparedScene::file_name(&scene.name, &cfg)))?;
        }
    }
    println!(
        "total {states} states at {resolution} px in {secs:.2} s: {:.0} states/s",
        states as f64 / secs
    );
    Ok(())
}

//! `objnav prepare [--scenes ...] [--resolution 300] [--out DIR]`: renders every state of the
//! chosen scenes once and stores the observations (perception's prepared-scene files). Valid,
//! current files are kept; missing, corrupted or stale ones are (re)built.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use perception::vocab::Vocabulary;
use perception::{PerceptionConfig, PreparedScene, Provenance};
use scene_core::{Progress as _, SceneId};

use crate::data::Data;
use crate::progress::Reporter;

/// Arguments of `objnav prepare`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Scenes to prepare (e.g. FloorPlan1 FloorPlan201); all 120 when omitted.
    #[arg(long, num_args = 1..)]
    scenes: Vec<String>,
    /// Frame width and height in pixels.
    #[arg(long, default_value_t = 300)]
    resolution: u32,
    /// Field of view in degrees.
    #[arg(long, default_value_t = 90.0)]
    fov: f32,
    /// Output folder for the prepared-scene files.
    #[arg(long, default_value = "prepared")]
    out: PathBuf,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
}

/// Runs `objnav prepare`.
pub(crate) fn run(args: Args, data: &Data) -> anyhow::Result<()> {
    let data = data.get()?;
    let ids: Vec<SceneId> = if args.scenes.is_empty() {
        SceneId::all().collect()
    } else {
        args.scenes
            .iter()
            .map(|s| {
                s.parse::<SceneId>()
                    .with_context(|| format!("`{s}` is not an iTHOR scene name"))
            })
            .collect::<anyhow::Result<_>>()?
    };
    let cfg = PerceptionConfig {
        resolution: args.resolution,
        fov_deg: args.fov,
        ..PerceptionConfig::default()
    };
    cfg.validate().context("invalid perception settings")?;
    let vocab = Vocabulary::load(data).context("loading the MJOLNIR vocabulary")?;
    let scenes = ids
        .iter()
        .map(|id| {
            data.load_scene(*id)
                .with_context(|| format!("loading {id}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let states: usize = scenes
        .iter()
        .map(|s| s.grid.len() * 8 * cfg.nav.horizons.len())
        .sum();
    let bar = Reporter::new(args.quiet);
    bar.start("states", states as u64);
    let (mut loaded, mut built) = (0, 0);
    for scene in &scenes {
        bar.advance(0, &scene.name);
        let (prepared, provenance) =
            PreparedScene::load_or_build(&args.out, scene, &vocab, &cfg, &bar)
                .with_context(|| format!("preparing {}", scene.name))?;
        match provenance {
            Provenance::Loaded => loaded += 1,
            Provenance::BuiltMissing => built += 1,
            Provenance::Rebuilt(why) => {
                built += 1;
                bar.note(&format!("{}: rebuilt ({why})", scene.name));
            }
        }
        drop(prepared);
    }
    bar.finish();
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{} scenes in {}: {built} built, {loaded} up to date ({states} states at {} px)",
        scenes.len(),
        args.out.display(),
        cfg.resolution
    )?;
    Ok(())
}

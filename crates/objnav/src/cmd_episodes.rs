//! `objnav episodes`: writes a fixed, seeded episode set (the evaluation protocol's, or one over
//! any scenes) as the JSON episode file that `objnav eval --episodes` reads.

use std::io::Write as _;
use std::path::PathBuf;

use nav_env::episodes::generate;
use reward_shaping::TargetSet;
use scene_core::{SceneId, Split, SplitPart};
use trainer::config::RunConfig;
use trainer::setup::load_scenes;

use crate::data::Data;
use crate::progress::Reporter;

/// Arguments of `objnav episodes`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The split.
    #[arg(long, default_value = "paper", value_parser = crate::values::split())]
    split: Split,
    /// The part of the split: train, val or test.
    #[arg(long, default_value = "test", value_parser = crate::values::part())]
    part: SplitPart,
    /// Only these scenes (they must belong to the part).
    #[arg(long, num_args = 1..)]
    scenes: Vec<SceneId>,
    /// Episodes per room type.
    #[arg(long, default_value_t = 250)]
    per_room: usize,
    /// Seed.
    #[arg(long, default_value_t = 10)]
    seed: u64,
    /// Target set.
    #[arg(long, default_value = "paper", value_parser = crate::values::named::<TargetSet>(TargetSet::ALL.map(TargetSet::name)))]
    targets: TargetSet,
    /// Frame resolution used to decide visibility (as in the runs that will be evaluated).
    #[arg(long, default_value_t = 300)]
    resolution: u32,
    /// Folder of the prepared-scene files.
    #[arg(long, default_value = "prepared")]
    prepared: PathBuf,
    /// The episode file to write.
    #[arg(long)]
    out: PathBuf,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
}

/// Runs `objnav episodes`.
pub(crate) fn run(args: Args, data: &Data) -> anyhow::Result<()> {
    let data = data.get()?;
    let max = nav_env::episodes::MAX_PER_ROOM;
    anyhow::ensure!(
        (1..=max).contains(&args.per_room),
        "--per-room {}: must lie in 1..={max} (at most {max} episodes per room type)",
        args.per_room
    );
    let targets = args.targets;
    let scenes: Vec<SceneId> = if args.scenes.is_empty() {
        args.split.scenes(args.part, None)
    } else {
        for s in &args.scenes {
            anyhow::ensure!(
                args.split.part_of(*s) == args.part,
                "{s} is not a {} scene of the {} split",
                args.part,
                args.split
            );
        }
        args.scenes.clone()
    };
    let mut cfg = RunConfig::default();
    cfg.perception.resolution = args.resolution;
    cfg.scenes.prepared_dir = args.prepared.clone();
    let world = load_scenes(&cfg, data, &scenes, &Reporter::new(args.quiet))?;
    let t = |room| targets.targets(room);
    let set = generate(
        world.tasks(),
        &t,
        args.split,
        args.part,
        args.per_room,
        args.seed,
    )?;
    set.save(&args.out)?;
    writeln!(
        std::io::stdout(),
        "wrote {} episodes to {}",
        set.episodes.len(),
        args.out.display()
    )?;
    Ok(())
}

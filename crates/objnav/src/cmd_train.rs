//! `objnav train`: A3C training of one model with one reward.

use std::io::Write as _;
use std::path::PathBuf;

use agents::{ModelKind, Preset};
use anyhow::Context as _;
use reward_shaping::RewardConfig;
use scene_core::{DataDir, SceneId};
use trainer::config::RunConfig;

use crate::progress::Reporter;

/// Arguments of `objnav train`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// A TOML run configuration; the flags below override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The model: a3c, gcn, savn, mjolnir-o, mjolnir-r.
    #[arg(long)]
    model: Option<ModelKind>,
    /// The reward kind (binary, parent, depth, area, reference-code, geodesic, potential), with
    /// its defaults; use a config file for other settings.
    #[arg(long)]
    reward: Option<String>,
    /// compact (CPU sizes) or paper (the reference sizes).
    #[arg(long)]
    preset: Option<Preset>,
    /// Training episodes.
    #[arg(long)]
    episodes: Option<u64>,
    /// Seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    workers: Option<usize>,
    /// Environments per worker, stepped in lockstep (1 reproduces the reference).
    #[arg(long)]
    envs: Option<usize>,
    /// Train on these scenes only (default: every training scene of the split).
    #[arg(long, num_args = 1..)]
    scenes: Vec<SceneId>,
    /// Frame resolution of the prepared observations.
    #[arg(long)]
    resolution: Option<u32>,
    /// Folder of the prepared-scene files.
    #[arg(long)]
    prepared: Option<PathBuf>,
    /// Log every this many episodes.
    #[arg(long)]
    log_every: Option<u64>,
    /// Checkpoint every this many episodes.
    #[arg(long)]
    checkpoint_every: Option<u64>,
    /// The run folder.
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    /// Continue the run in --out from its last checkpoint (its saved configuration is used;
    /// --episodes may raise the total, and --log-every, --checkpoint-every and --quiet apply).
    #[arg(long)]
    resume: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Print the resolved configuration as TOML and exit without training.
    #[arg(long)]
    print_config: bool,
}

/// Builds the run configuration from a file and flags.
pub(crate) fn config(args: &Args) -> anyhow::Result<RunConfig> {
    let mut cfg = match &args.config {
        Some(p) => RunConfig::load(p)?,
        None => RunConfig::default(),
    };
    if let Some(m) = args.model {
        cfg.model.kind = m;
    }
    if let Some(p) = args.preset {
        cfg.model.preset = p;
    }
    if let Some(r) = &args.reward {
        cfg.reward = serde_json::from_value::<RewardConfig>(serde_json::json!({ "kind": r }))
            .with_context(|| format!("--reward {r}"))?;
    }
    if let Some(n) = args.episodes {
        cfg.train.episodes = n;
    }
    if let Some(s) = args.seed {
        cfg.train.seed = s;
    }
    if let Some(w) = args.workers {
        cfg.a3c.workers = w;
    }
    if let Some(b) = args.envs {
        cfg.a3c.envs_per_worker = b;
    }
    if !args.scenes.is_empty() {
        cfg.scenes.train = args.scenes.clone();
    }
    if let Some(r) = args.resolution {
        cfg.perception.resolution = r;
    }
    if let Some(p) = &args.prepared {
        cfg.scenes.prepared_dir = p.clone();
    }
    if let Some(n) = args.log_every {
        cfg.train.log_every = n;
    }
    if let Some(n) = args.checkpoint_every {
        cfg.train.checkpoint_every = n;
    }
    if args.quiet {
        cfg.train.progress = false;
    }
    cfg.validate()?;
    Ok(cfg)
}

/// Runs `objnav train`.
pub(crate) fn run(args: Args, data: &DataDir) -> anyhow::Result<()> {
    if args.print_config {
        write!(std::io::stdout().lock(), "{}", config(&args)?.to_toml())?;
        return Ok(());
    }
    let out_dir = args.out.clone().context("--out is required")?;
    let report = if args.resume {
        let others = args.config.is_some()
            || args.model.is_some()
            || args.reward.is_some()
            || args.preset.is_some()
            || args.seed.is_some()
            || args.workers.is_some()
            || args.envs.is_some()
            || !args.scenes.is_empty()
            || args.resolution.is_some()
            || args.prepared.is_some();
        anyhow::ensure!(
            !others,
            "--resume continues a run with its saved configuration; only --episodes, --log-every, --checkpoint-every, --quiet and --out go with it"
        );
        let overrides = trainer::train::ResumeOverrides {
            episodes: args.episodes,
            log_every: args.log_every,
            checkpoint_every: args.checkpoint_every,
            progress: args.quiet.then_some(false),
        };
        let progress = Reporter::new(args.quiet || !saved_progress(&out_dir));
        trainer::train::resume_with(data, &out_dir, &overrides, &progress)
            .with_context(|| format!("resuming {}", out_dir.display()))?
    } else {
        let cfg = config(&args)?;
        let progress = Reporter::new(!cfg.train.progress);
        trainer::train::train(&cfg, data, &out_dir, &progress)
            .with_context(|| format!("training into {}", out_dir.display()))?
    };
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "trained {} episodes ({} steps, {} updates) in {:.1} s, {:.0} steps/s; recent success {:.1}%",
        report.episodes,
        report.frames,
        report.updates,
        report.seconds,
        report.steps_per_second,
        100.0 * report.recent_success
    )?;
    writeln!(out, "checkpoint: {}", report.checkpoint.display())?;
    Ok(())
}

/// Whether the run in `out` was started with progress reports (`train.progress`); a folder
/// whose configuration cannot be read reports progress (the resume then fails with the reason).
fn saved_progress(out: &std::path::Path) -> bool {
    RunConfig::load_run(out).map_or(true, |c| c.train.progress)
}

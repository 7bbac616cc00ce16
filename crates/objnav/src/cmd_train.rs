//! `objnav train`: A3C training of one model with one reward.

use std::io::Write as _;
use std::path::PathBuf;

use agents::{ModelKind, Preset};
use anyhow::Context as _;
use clap::builder::TypedValueParser as _;
use scene_core::SceneId;
use trainer::compute::Compute;
use trainer::config::{Override, RunConfig};

use crate::data::Data;
use crate::progress::Reporter;

/// Arguments of `objnav train`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// A TOML run configuration; the flags below override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The model.
    #[arg(long, value_parser = model_values())]
    model: Option<ModelKind>,
    /// The reward kind, with its defaults; use a config file for other settings.
    #[arg(long, value_parser = reward_values())]
    reward: Option<String>,
    /// Model sizes: compact (CPU sizes) or paper (the reference sizes).
    #[arg(long, value_parser = preset_values())]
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
    /// Start over in a --out that holds a run (its checkpoints, log and results are deleted);
    /// without it, train refuses any --out that is not empty.
    #[arg(long, conflicts_with = "resume")]
    overwrite: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// After training: choose the checkpoint to report as `eval.select` says (`val`: the best
    /// on the validation scenes; `test`: the best on the test set, the reference's way; `last`:
    /// the final one), evaluate it on the run's test set (its `[scenes]` and `[eval]`
    /// sections), write RUN/selection.json, print SR, SPL and L>=5, and draw the learning
    /// curves into RUN/curves.
    #[arg(long)]
    eval: bool,
    /// Print the resolved configuration as TOML and exit without training.
    #[arg(long)]
    print_config: bool,
    /// Set any configuration field by its dotted name, after --config and the flags above:
    /// `--set a3c.lr=4e-3 --set reward.kind=depth` (a value is TOML, or a bare word as a
    /// string; `reward.kind` resets the reward to that kind's defaults and applies first).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = override_value)]
    set: Vec<Override>,
    /// Where the networks run: cpu (burn's flex backend), or wgpu / cuda in a build with that
    /// cargo feature. Not part of the run's configuration: a run may be resumed or evaluated
    /// on another device.
    #[arg(long, default_value = "cpu", value_parser = device_values())]
    device: Compute,
}

/// Parses one `--set KEY=VALUE`.
fn override_value(s: &str) -> Result<Override, String> {
    s.parse::<Override>().map_err(|e| e.to_string())
}

/// The possible values of `--device`, with what each needs.
pub(crate) fn device_values() -> impl clap::builder::TypedValueParser<Value = Compute> {
    clap::builder::PossibleValuesParser::new(Compute::ALL.map(|c| {
        let help = match c {
            Compute::Cpu => "burn's flex backend on the CPU",
            Compute::Wgpu => "burn's wgpu backend (a build with --features wgpu)",
            Compute::Cuda => "burn's CUDA backend on GPU 0 (a build with --features cuda)",
        };
        clap::builder::PossibleValue::new(c.name()).help(help)
    }))
    .try_map(|s| s.parse::<Compute>().map_err(|e| e.to_string()))
}

/// The possible values of `--model`, with their help, from agents' table of models.
fn model_values() -> impl clap::builder::TypedValueParser<Value = ModelKind> {
    clap::builder::PossibleValuesParser::new(
        agents::MODELS
            .iter()
            .map(|m| clap::builder::PossibleValue::new(m.name).help(m.help)),
    )
    .try_map(|s| s.parse::<ModelKind>())
}

/// The possible values of `--preset`.
fn preset_values() -> impl clap::builder::TypedValueParser<Value = Preset> {
    clap::builder::PossibleValuesParser::new(Preset::ALL.map(Preset::name))
        .try_map(|s| s.parse::<Preset>())
}

/// The possible values of `--reward`, with their help, from reward-shaping's table of kinds.
fn reward_values() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(
        reward_shaping::reward_kinds()
            .iter()
            .map(|k| clap::builder::PossibleValue::new(k.name).help(k.help)),
    )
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
        cfg.reward = reward_shaping::reward_kind(r)
            .with_context(|| format!("--reward {r}: not a reward kind"))?
            .default_config();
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
    Ok(cfg.apply(&args.set)?)
}

/// Runs `objnav train`.
pub(crate) fn run(args: Args, data: &Data) -> anyhow::Result<()> {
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
            || args.prepared.is_some()
            || !args.set.is_empty();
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
        let data = data.get()?;
        trainer::train::resume_with_provenance(
            data,
            &out_dir,
            &overrides,
            &provenance(data, args.device),
            &progress,
        )
        .with_context(|| format!("resuming {}", out_dir.display()))?
    } else {
        let cfg = config(&args)?;
        let progress = Reporter::new(!cfg.train.progress);
        let data = data.get()?;
        trainer::train::train_with(
            &cfg,
            data,
            &out_dir,
            &provenance(data, args.device),
            if args.overwrite {
                trainer::train::Existing::Overwrite
            } else {
                trainer::train::Existing::Refuse
            },
            &progress,
        )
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
    drop(out);
    if args.eval {
        evaluate_and_plot(&out_dir, data, args.device, args.quiet)?;
    }
    Ok(())
}

/// The run manifest's provenance: the shipped data is named by its archive id (its cache
/// folder is named so and was checked when unpacked); other data folders get the trainer's
/// digest of their file list.
pub(crate) fn provenance(
    data: &scene_core::DataDir,
    compute: Compute,
) -> trainer::manifest::Provenance {
    let id = ithor_data::archive_id();
    let shipped = data.root().file_name().is_some_and(|n| n == id);
    trainer::manifest::Provenance {
        data_checksum: shipped.then(|| format!("ithor-data:{id}")),
        command_line: std::env::args().collect(),
        compute,
    }
}

/// Whether the run in `out` was started with progress reports (`train.progress`); a folder
/// whose configuration cannot be read reports progress (the resume then fails with the reason).
fn saved_progress(out: &std::path::Path) -> bool {
    RunConfig::load_run(out).map_or(true, |c| c.train.progress)
}

/// `train --eval`: model selection, the reported checkpoint's test table, and the curves.
fn evaluate_and_plot(
    run: &std::path::Path,
    data: &Data,
    device: Compute,
    quiet: bool,
) -> anyhow::Result<()> {
    let progress = Reporter::new(quiet);
    let overrides = trainer::eval::EvalOverrides {
        device,
        ..trainer::eval::EvalOverrides::default()
    };
    let s = trainer::select::select_run(run, data.get()?, None, &overrides, &progress)
        .with_context(|| format!("evaluating {}", run.display()))?;
    let mut out = std::io::stdout().lock();
    crate::cmd_eval::print_selection(&mut out, run, &s)?;
    drop(out);
    let curves = run.join("curves");
    crate::cmd_plot::run(crate::cmd_plot::Args::of_run(
        run.to_owned(),
        curves.clone(),
    ))?;
    writeln!(
        std::io::stdout().lock(),
        "learning curves: {}",
        curves.join("success.png").display()
    )?;
    Ok(())
}

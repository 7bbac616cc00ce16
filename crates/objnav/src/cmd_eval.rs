//! `objnav eval`: scores trained runs on a fixed episode set, with mean and standard
//! deviation over runs.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use scene_core::{DataDir, RoomType};
use trainer::eval::{EvalOverrides, evaluate_run};
use trainer::metrics::{PathMetric, RunStats, Summary};

/// Arguments of `objnav eval`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Run folders (from `objnav train`); several give mean and standard deviation.
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// An episode file (see the README) instead of the run's generated evaluation set.
    #[arg(long)]
    episodes: Option<PathBuf>,
    /// Take the most likely action (the reference samples).
    #[arg(long)]
    greedy: bool,
    /// Episodes per room type in the generated set (default 250).
    #[arg(long)]
    per_room: Option<usize>,
    /// Seed of the action sampling.
    #[arg(long)]
    seed: Option<u64>,
    /// SPL with metres travelled against the geodesic distance (Habitat's) instead of actions
    /// (the reference's; default: the run's `eval.path_metric`).
    #[arg(long)]
    metres: bool,
    /// Also write the statistics over runs as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

/// Runs `objnav eval`.
pub(crate) fn run(args: Args, data: &DataDir) -> anyhow::Result<()> {
    let overrides = EvalOverrides {
        greedy: args.greedy.then_some(true),
        per_room: args.per_room,
        seed: args.seed,
        path_metric: args.metres.then_some(PathMetric::Metres),
        name: None,
        progress: !args.quiet,
    };
    let mut out = std::io::stdout().lock();
    let mut summaries = Vec::new();
    for run in &args.runs {
        let (report, path) = evaluate_run(run, data, args.episodes.as_deref(), &overrides)
            .with_context(|| format!("evaluating {}", run.display()))?;
        writeln!(
            out,
            "{} (checkpoint at {} episodes) → {}",
            run.display(),
            report.trained_episodes,
            path.display()
        )?;
        table(&mut out, report.headline())?;
        summaries.push(report.headline().clone());
    }
    let stats = RunStats::of(&summaries);
    if summaries.len() > 1 {
        writeln!(
            out,
            "over {} runs (mean ± population std, %):",
            summaries.len()
        )?;
        writeln!(
            out,
            "  SR {:.1} ± {:.1}   SPL {:.1} ± {:.1}   SR L≥5 {:.1} ± {:.1}   SPL L≥5 {:.1} ± {:.1}",
            100.0 * stats.success.mean,
            100.0 * stats.success.std,
            100.0 * stats.spl.mean,
            100.0 * stats.spl.std,
            100.0 * stats.success_long.mean,
            100.0 * stats.success_long.std,
            100.0 * stats.spl_long.mean,
            100.0 * stats.spl_long.std
        )?;
    }
    if let Some(p) = &args.json {
        let v = serde_json::json!({ "runs": args.runs, "summaries": summaries, "stats": stats });
        std::fs::write(p, serde_json::to_string_pretty(&v)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

fn table(out: &mut impl std::io::Write, s: &Summary) -> anyhow::Result<()> {
    let metric = match s.metric {
        PathMetric::Actions => "SPL in actions",
        PathMetric::Metres => "SPL in metres",
    };
    writeln!(out, "  ({metric})")?;
    writeln!(
        out,
        "  {:<12} {:>8} {:>7} {:>7} {:>8} {:>9} {:>9}",
        "", "episodes", "SR %", "SPL %", "L≥5 eps", "SR L≥5 %", "SPL L≥5 %"
    )?;
    let row = |out: &mut dyn std::io::Write,
               name: &str,
               all: &trainer::metrics::Rates,
               long: &trainer::metrics::Rates| {
        writeln!(
            out,
            "  {:<12} {:>8} {:>7.1} {:>7.1} {:>8} {:>9.1} {:>9.1}",
            name,
            all.episodes,
            100.0 * all.success,
            100.0 * all.spl,
            long.episodes,
            100.0 * long.success,
            100.0 * long.spl
        )
    };
    row(out, "all", &s.all, &s.long)?;
    for room in RoomType::ALL {
        if let Some((a, l)) = s.per_room.get(&room) {
            row(out, room.name(), a, l)?;
        }
    }
    Ok(())
}

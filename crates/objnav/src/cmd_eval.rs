//! `objnav eval`: scores trained runs (or a baseline policy) on a fixed episode set, with mean
//! and standard deviation over runs.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use nav_env::metrics::{PathMetric, Rates, RunStats, Summary};
use scene_core::{RoomType, SceneId};
use trainer::config::{RunConfig, Select};
use trainer::eval::{
    Baseline, EvalOverrides, RunListing, evaluate_baseline, evaluate_run, list_run,
};

use crate::data::Data;
use crate::progress::Reporter;

/// What `--policy` accepts: a trained run's model, or a baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PolicyArg {
    /// The latest checkpoint of each run folder.
    Model,
    /// A baseline of nav-env.
    Baseline(Baseline),
}

impl std::str::FromStr for PolicyArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "model" {
            return Ok(PolicyArg::Model);
        }
        s.parse::<Baseline>().map(PolicyArg::Baseline).map_err(|_| {
            let mut names = vec!["model"];
            names.extend(Baseline::ALL.iter().map(|b| b.name()));
            format!("unknown policy `{s}`; expected one of {}", names.join(", "))
        })
    }
}

/// The possible values of `--policy`, with their help, for clap.
fn policy_values() -> clap::builder::PossibleValuesParser {
    let mut values =
        vec![clap::builder::PossibleValue::new("model").help("the latest checkpoint of each run")];
    for (name, help) in nav_env::policy::BASELINES {
        values.push(clap::builder::PossibleValue::new(*name).help(*help));
    }
    clap::builder::PossibleValuesParser::new(values)
}

/// Arguments of `objnav eval`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Run folders (from `objnav train`); several give mean and standard deviation. A baseline
    /// policy needs none (it uses --config or the defaults).
    runs: Vec<PathBuf>,
    /// Who acts: the runs' trained model, or a baseline (random: the floor, oracle: the
    /// ceiling, SR and SPL 100 %).
    #[arg(long, default_value = "model", value_parser = policy_values())]
    policy: String,
    /// With a baseline: the run configuration whose scenes, perception, reward and `[eval]`
    /// settings to use (default: the defaults with `eval.select = "last"`, i.e. the paper
    /// split's 40 test scenes, 21–30 of each room type; a configuration that selects on
    /// validation tests on 26–30).
    #[arg(long)]
    config: Option<PathBuf>,
    /// With a baseline: evaluate on these scenes' generated episodes only (taken as named: any
    /// test scene of the configured split, e.g. the paper split's 21–30).
    #[arg(long, num_args = 1..)]
    scenes: Vec<SceneId>,
    /// With a baseline: frame resolution of the prepared observations.
    #[arg(long)]
    resolution: Option<u32>,
    /// With a baseline: folder of the prepared-scene files.
    #[arg(long)]
    prepared: Option<PathBuf>,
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
    /// Print the scores as JSON on stdout instead of tables (as `objnav scenes --json`).
    #[arg(long)]
    json: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// List what each run folder holds (checkpoints, evaluation results with their scores)
    /// instead of evaluating.
    #[arg(long)]
    list: bool,
    /// Where the network runs: cpu, or wgpu / cuda in a build with that cargo feature (a
    /// checkpoint loads on any device).
    #[arg(long, default_value = "cpu", value_parser = crate::cmd_train::device_values())]
    device: trainer::compute::Compute,
    /// Model selection instead of the latest checkpoint: `val` scores every kept checkpoint on
    /// the validation scenes and evaluates the best on the test set, `test` picks the best on
    /// the test set itself (the reference's way), `last` takes the latest; writes
    /// RUN/selection.json. Without it the latest checkpoint is evaluated.
    #[arg(long, value_parser = crate::values::named::<Select>(Select::ALL.map(Select::name)))]
    select: Option<Select>,
}

/// Runs `objnav eval`.
pub(crate) fn run(args: Args, data: &Data) -> anyhow::Result<()> {
    if args.list {
        anyhow::ensure!(
            !args.runs.is_empty(),
            "--list needs at least one run folder"
        );
        let mut out = std::io::stdout().lock();
        for run in &args.runs {
            let listing = list_run(run).with_context(|| format!("listing {}", run.display()))?;
            print_listing(&mut out, &listing)?;
        }
        return Ok(());
    }
    let data = data.get()?;
    let policy: PolicyArg = args.policy.parse().map_err(anyhow::Error::msg)?;
    let overrides = EvalOverrides {
        greedy: args.greedy.then_some(true),
        per_room: args.per_room,
        seed: args.seed,
        path_metric: args.metres.then_some(PathMetric::Metres),
        name: None,
        device: args.device,
        select: args.select,
    };
    let progress = Reporter::new(args.quiet);
    let mut stdout = std::io::stdout().lock();
    // With --json the tables go nowhere and one JSON document is printed at the end.
    let mut sink = std::io::sink();
    let out: &mut dyn std::io::Write = if args.json { &mut sink } else { &mut stdout };
    let mut summaries = Vec::new();
    match policy {
        PolicyArg::Baseline(b) => {
            anyhow::ensure!(
                args.runs.is_empty(),
                "--policy {} evaluates no run folder; drop {}",
                b.name(),
                args.runs[0].display()
            );
            let cfg = baseline_config(&args)?;
            let report = evaluate_baseline(
                &cfg,
                data,
                args.episodes.as_deref(),
                b,
                &overrides,
                &progress,
            )
            .with_context(|| format!("evaluating the {} policy", b.name()))?;
            writeln!(out, "{} policy on {}", b.name(), report.episodes)?;
            table(out, report.headline())?;
            summaries.push(report.headline().clone());
        }
        PolicyArg::Model => {
            anyhow::ensure!(
                !args.runs.is_empty(),
                "name at least one run folder (or a baseline: --policy random|oracle)"
            );
            anyhow::ensure!(
                args.config.is_none()
                    && args.scenes.is_empty()
                    && args.resolution.is_none()
                    && args.prepared.is_none(),
                "--config, --scenes, --resolution and --prepared go with a baseline policy; a run is evaluated with its own configuration"
            );
            for run in &args.runs {
                if args.select.is_some() {
                    let sel = trainer::select::select_run(
                        run,
                        data,
                        args.episodes.as_deref(),
                        &overrides,
                        &progress,
                    )
                    .with_context(|| format!("selecting a checkpoint of {}", run.display()))?;
                    print_selection(out, run, &sel)?;
                    summaries.push(sel.test.summary.clone());
                    continue;
                }
                let (report, written) = match evaluate_run(
                    run,
                    data,
                    args.episodes.as_deref(),
                    &overrides,
                    &progress,
                ) {
                    Ok((report, path)) => (report, Ok(path)),
                    // The result is shown although its file could not be written.
                    Err(trainer::Error::Unsaved {
                        path,
                        report,
                        source,
                    }) => (*report, Err((path, source))),
                    Err(e) => {
                        return Err(
                            anyhow::Error::new(e).context(format!("evaluating {}", run.display()))
                        );
                    }
                };
                let to = match &written {
                    Ok(path) => path.display().to_string(),
                    Err((path, _)) => format!("not saved to {}", path.display()),
                };
                writeln!(
                    out,
                    "{} (checkpoint at {} episodes) → {to}",
                    run.display(),
                    report.trained_episodes,
                )?;
                table(out, report.headline())?;
                if let Err((path, source)) = written {
                    if args.json {
                        serde_json::to_writer_pretty(&mut stdout, &report)?;
                        writeln!(stdout)?;
                    }
                    anyhow::bail!(
                        "{}: the evaluation finished (shown above) but its result could not be \
                         written to {}: {source}",
                        run.display(),
                        path.display()
                    );
                }
                summaries.push(report.headline().clone());
            }
        }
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
    if args.json {
        let v = serde_json::json!({ "runs": args.runs, "policy": args.policy, "summaries": summaries, "stats": stats });
        serde_json::to_writer_pretty(&mut stdout, &v)?;
        writeln!(stdout)?;
    }
    Ok(())
}

/// The configuration a baseline is evaluated under: `--config` or the defaults (with
/// `eval.select = "last"`), with the command line's scenes, resolution and prepared folder.
fn baseline_config(args: &Args) -> anyhow::Result<RunConfig> {
    let mut cfg = match &args.config {
        Some(p) => RunConfig::load(p)?,
        // A baseline selects nothing: the defaults' test set is the paper split's 21–30.
        None => RunConfig {
            eval: trainer::config::EvalSection {
                select: Select::Last,
                ..trainer::config::EvalSection::default()
            },
            ..RunConfig::default()
        },
    };
    if !args.scenes.is_empty() {
        cfg.scenes.eval = args.scenes.clone();
        // A baseline is not selected: its scenes are evaluated as named, on the configured
        // split's parts (eval_split() would move the paper split's 21–25 to validation).
        cfg.eval.select = Select::Last;
    }
    if let Some(r) = args.resolution {
        cfg.perception.resolution = r;
    }
    if let Some(p) = &args.prepared {
        cfg.scenes.prepared_dir = p.clone();
    }
    cfg.validate()?;
    Ok(cfg)
}

/// Prints a run folder's checkpoints and evaluation results as tables.
fn print_listing(out: &mut impl std::io::Write, l: &RunListing) -> anyhow::Result<()> {
    writeln!(out, "{}", l.run.display())?;
    writeln!(out, "  checkpoints:")?;
    if l.checkpoints.is_empty() {
        writeln!(out, "    (none)")?;
    }
    for c in &l.checkpoints {
        writeln!(
            out,
            "    {:<18} {:>10} episodes {:>12} steps{}",
            c.name,
            c.state.episodes,
            c.state.frames,
            if c.latest { "  (latest)" } else { "" }
        )?;
    }
    writeln!(out, "  evaluations:")?;
    if l.results.is_empty() {
        writeln!(out, "    (none)")?;
    } else {
        writeln!(
            out,
            "    {:>10} {:<24} {:<8} {:<12} {:>8} {:>6} {:>6} {:>8} {:>6} {:>7}  file",
            "checkpoint",
            "episode set",
            "hash",
            "mode",
            "episodes",
            "SR %",
            "SPL %",
            "L≥5 eps",
            "SR≥5",
            "SPL≥5"
        )?;
    }
    for r in &l.results {
        let s = &r.summary;
        let file = r.file.file_name().map_or_else(
            || r.file.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        writeln!(
            out,
            "    {:>10} {:<24} {:<8} {:<12} {:>8} {:>6.1} {:>6.1} {:>8} {:>6.1} {:>7.1}  {}",
            r.trained_episodes,
            r.set_label,
            if r.set_hash.is_empty() {
                "-"
            } else {
                &r.set_hash
            },
            r.mode,
            s.all.episodes,
            100.0 * s.all.success,
            100.0 * s.all.spl,
            s.long.episodes,
            100.0 * s.long.success,
            100.0 * s.long.spl,
            file
        )?;
    }
    for (path, why) in &l.unreadable {
        writeln!(out, "  unreadable: {}: {why}", path.display())?;
    }
    Ok(())
}

/// Prints a model selection: the candidates' scores on the selection set, the one chosen, and
/// its test table.
pub(crate) fn print_selection(
    out: &mut dyn std::io::Write,
    run: &std::path::Path,
    s: &trainer::select::Selection,
) -> anyhow::Result<()> {
    if !s.candidates.is_empty() {
        writeln!(
            out,
            "{}: select = \"{}\", {} checkpoints scored on {}:",
            run.display(),
            s.select,
            s.candidates.len(),
            s.selection_set
        )?;
        for c in &s.candidates {
            writeln!(
                out,
                "  {:<18} {:>10} episodes  SR {:>5.1} %  SPL {:>5.1} %{}",
                c.checkpoint,
                c.trained_episodes,
                100.0 * c.summary.all.success,
                100.0 * c.summary.all.spl,
                if c.checkpoint == s.chosen {
                    "  (chosen)"
                } else {
                    ""
                }
            )?;
        }
    }
    writeln!(
        out,
        "{}: {} (select = \"{}\", {} episodes trained) on the test set → {}",
        run.display(),
        s.chosen,
        s.select,
        s.test.trained_episodes,
        run.join(&s.test.result).display()
    )?;
    table(out, &s.test.summary)
}

pub(crate) fn table(out: &mut dyn std::io::Write, s: &Summary) -> anyhow::Result<()> {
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
    let row = |out: &mut dyn std::io::Write, name: &str, all: &Rates, long: &Rates| {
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

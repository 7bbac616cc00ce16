//! `objnav sweep`: a grid of training runs (`trainer::sweep`), restartable, several at once
//! (`--jobs`), sliced (`--shard`) or written out as a Slurm array (`--slurm`).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Context as _;
use trainer::compute::Compute;
use trainer::sweep::{Only, PlannedRun, RunStatus, Shard, SlurmOptions, Sweep, slurm_script};

use crate::data::Data;
use crate::progress::Reporter;

/// Arguments of `objnav sweep`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The sweep file: `base` (a run configuration), `out`, `[set]` (overrides of every run)
    /// and `[axes]` (dotted keys and their values; docs/EXPERIMENTS.md).
    sweep: PathBuf,
    /// List the runs, their folders and where each stands, and train nothing.
    #[arg(long)]
    dry_run: bool,
    /// Runs trained at the same time; each uses its configured `a3c.workers`, and jobs ×
    /// workers must not exceed the machine's cores.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Only the I-th of N disjoint slices of the grid (runs I, I+N, I+2N, …), e.g. one Slurm
    /// array task.
    #[arg(long)]
    shard: Option<Shard>,
    /// Only the runs with these values on one axis, e.g. `--only model.kind=gcn,mjolnir-o`;
    /// repeat it for several axes (all must hold). Runs keep their folders and grid indices.
    #[arg(long, value_name = "KEY=VALUES", conflicts_with = "slurm")]
    only: Vec<Only>,
    /// Write an `sbatch --array` script to this file (one array task per shard) instead of
    /// training.
    #[arg(long, value_name = "FILE")]
    slurm: Option<PathBuf>,
    /// With --slurm: the array's tasks (default: one per run).
    #[arg(long, requires = "slurm")]
    tasks: Option<usize>,
    /// With --slurm: each task's wall-clock limit (`sbatch --time`).
    #[arg(long, default_value = "24:00:00", requires = "slurm")]
    time: String,
    /// After training, select and evaluate each run whose selection (RUN/selection.json) has
    /// not seen its final checkpoint yet (as `train --eval` does, without the curves).
    #[arg(long)]
    eval: bool,
    /// Where the networks run (as `train --device`).
    #[arg(long, default_value = "cpu", value_parser = crate::cmd_train::device_values())]
    device: Compute,
    /// No progress bars (runs still print a line when they start and end).
    #[arg(long)]
    quiet: bool,
}

/// Runs `objnav sweep`.
pub(crate) fn run(args: Args, data: &Data) -> anyhow::Result<()> {
    anyhow::ensure!(args.jobs >= 1, "--jobs must be at least 1");
    let sweep = Sweep::load(&args.sweep)?;
    let runs = sweep.runs()?;
    let shard = args.shard.unwrap_or(Shard::ALL);
    for only in &args.only {
        only.check(&sweep)?;
    }
    let mine: Vec<&PlannedRun> = runs
        .iter()
        .filter(|r| shard.contains(r.index) && args.only.iter().all(|o| o.contains(r)))
        .collect();
    let mut out = std::io::stdout().lock();
    if let Some(script) = &args.slurm {
        return write_slurm(&args, &sweep, &runs, script, &mut out);
    }
    writeln!(
        out,
        "sweep {}: {} runs in {}{}{}",
        args.sweep.display(),
        runs.len(),
        sweep.out.display(),
        sweep
            .record
            .as_ref()
            .map_or(String::new(), |r| format!(", records in {}", r.display())),
        if shard == Shard::ALL && args.only.is_empty() {
            String::new()
        } else {
            let parts: Vec<String> = (shard != Shard::ALL)
                .then(|| format!("shard {shard}"))
                .into_iter()
                .chain(
                    args.only
                        .iter()
                        .map(|o| format!("only {}={}", o.key, o.values.join(","))),
                )
                .collect();
            format!(", {}: {} of them", parts.join(", "), mine.len())
        }
    )?;
    if args.dry_run {
        for r in &mine {
            let status = match r.status(args.eval) {
                Ok(RunStatus::New) => "new".to_owned(),
                Ok(RunStatus::Partial { episodes }) => {
                    format!("resumes at {episodes}/{}", r.config.train.episodes)
                }
                Ok(RunStatus::Done) => "done".to_owned(),
                Ok(RunStatus::Recorded) => "recorded".to_owned(),
                Err(e) => format!("error: {e}"),
            };
            writeln!(out, "{:>4}  {:<14}  {}", r.index, status, r.dir.display())?;
        }
        return Ok(());
    }
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    if let Some(r) = mine.iter().find(|r| r.config.workers() * args.jobs > cores) {
        anyhow::bail!(
            "--jobs {} × {} workers of run {} exceed this machine's {cores} cores; set \
             \"a3c.workers\" in the sweep's [set] (e.g. {}) or lower --jobs",
            args.jobs,
            r.config.workers(),
            r.name,
            (cores / args.jobs).max(1)
        );
    }
    drop(out);
    let data = data.get()?;
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let one_at_a_time = args.jobs == 1;
    std::thread::scope(|s| {
        for _ in 0..args.jobs.min(mine.len()) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(run) = mine.get(i) else { break };
                    let quiet = args.quiet || !one_at_a_time;
                    let said = match one_run(run, data, &args, quiet) {
                        Ok(line) => line,
                        Err(e) => {
                            let line = format!("failed: {e:#}");
                            failures
                                .lock()
                                .expect("no run panics while holding it")
                                .push((run.name.clone(), format!("{e:#}")));
                            line
                        }
                    };
                    let _ = writeln!(
                        std::io::stdout().lock(),
                        "[{}/{}] {}: {said}",
                        i + 1,
                        mine.len(),
                        run.name
                    );
                }
            });
        }
    });
    let failures = failures.into_inner().expect("the workers have ended");
    if failures.is_empty() {
        writeln!(std::io::stdout().lock(), "all {} runs done", mine.len())?;
        Ok(())
    } else {
        let list: Vec<String> = failures
            .iter()
            .map(|(name, e)| format!("  {name}: {e}"))
            .collect();
        anyhow::bail!(
            "{} of {} runs failed (run the sweep again to resume them):\n{}",
            failures.len(),
            mine.len(),
            list.join("\n")
        )
    }
}

/// Trains (or resumes, or skips) one run and, with `--eval`, evaluates it; returns a line on
/// what happened.
fn one_run(
    run: &PlannedRun,
    data: &scene_core::DataDir,
    args: &Args,
    quiet: bool,
) -> anyhow::Result<String> {
    let provenance = crate::cmd_train::provenance(data, args.device);
    let mut cfg = run.config.clone();
    if quiet {
        cfg.train.progress = false;
    }
    let progress = Reporter::new(quiet || !cfg.train.progress);
    let mut said = match run.status(args.eval)? {
        RunStatus::Recorded => {
            let record = run.record.as_deref().unwrap_or(&run.dir);
            return Ok(format!("recorded in {}, skipped", record.display()));
        }
        RunStatus::Done => "done before, skipped".to_owned(),
        RunStatus::Partial { episodes } => {
            let overrides = trainer::train::ResumeOverrides {
                episodes: Some(cfg.train.episodes),
                progress: quiet.then_some(false),
                ..trainer::train::ResumeOverrides::default()
            };
            let r = trainer::train::resume_with_provenance(
                data,
                &run.dir,
                &overrides,
                &provenance,
                &progress,
            )
            .with_context(|| format!("resuming {}", run.dir.display()))?;
            format!(
                "resumed at {episodes}, trained to {} episodes in {:.0} s ({:.0} steps/s)",
                r.episodes, r.seconds, r.steps_per_second
            )
        }
        RunStatus::New => {
            // `status` saw no checkpoint and, where the folder holds a run, the planned one:
            // what a killed first session left there is started over.
            let r = trainer::train::train_with(
                &cfg,
                data,
                &run.dir,
                &provenance,
                trainer::train::Existing::Overwrite,
                &progress,
            )
            .with_context(|| format!("training into {}", run.dir.display()))?;
            format!(
                "trained {} episodes in {:.0} s ({:.0} steps/s)",
                r.episodes, r.seconds, r.steps_per_second
            )
        }
    };
    if args.eval
        && !trainer::select::Selection::load(&run.dir)?.is_some_and(|s| s.saw(cfg.train.episodes))
    {
        let overrides = trainer::eval::EvalOverrides {
            device: args.device,
            ..trainer::eval::EvalOverrides::default()
        };
        let s = trainer::select::select_run(&run.dir, data, None, &overrides, &Reporter::new(true))
            .with_context(|| format!("evaluating {}", run.dir.display()))?;
        let h = &s.test.summary;
        said.push_str(&format!(
            "; {} (select = {}), SR {:.1}%, SPL {:.1}% → {}",
            s.chosen,
            s.select,
            100.0 * h.all.success,
            100.0 * h.all.spl,
            run.dir.join(&s.test.result).display()
        ));
    }
    if let Some(record) = &run.record {
        let w = trainer::record::write(&run.dir, record)
            .with_context(|| format!("recording {} in {}", run.dir.display(), record.display()))?;
        said.push_str(&format!(
            "; recorded in {} ({} files, {} KB)",
            record.display(),
            w.files.len(),
            w.bytes.div_ceil(1024)
        ));
    }
    Ok(said)
}

/// The flags of this command that each Slurm task repeats: what the tasks do after training
/// (`--eval`) and where their networks run (`--device`).
fn task_args(args: &Args) -> Vec<String> {
    let mut flags = Vec::new();
    if args.eval {
        flags.push("--eval".to_owned());
    }
    if args.device != Compute::default() {
        flags.extend(["--device".to_owned(), args.device.name().to_owned()]);
    }
    flags
}

/// `--slurm FILE`: the array script, written atomically.
fn write_slurm(
    args: &Args,
    sweep: &Sweep,
    runs: &[PlannedRun],
    script: &Path,
    out: &mut dyn std::io::Write,
) -> anyhow::Result<()> {
    let tasks = args.tasks.unwrap_or(runs.len()).clamp(1, runs.len());
    let cpus = runs.iter().map(|r| r.config.workers()).max().unwrap_or(1);
    let binary = std::env::current_exe().context("finding this objnav binary")?;
    let sweep_file = std::path::absolute(&args.sweep)
        .with_context(|| format!("resolving {}", args.sweep.display()))?;
    let text = slurm_script(
        &sweep_file,
        sweep,
        &SlurmOptions {
            tasks,
            cpus,
            time: args.time.clone(),
            binary,
            task_args: task_args(args),
        },
    );
    trainer::io::write_atomic(script, text.as_bytes())?;
    // Slurm opens each task's log before the script runs: the folder must exist.
    let logs = sweep.out.join("slurm");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    writeln!(
        out,
        "wrote {}: {tasks} array tasks over {} runs; submit it with `sbatch {}` from this folder",
        script.display(),
        runs.len(),
        script.display()
    )?;
    Ok(())
}

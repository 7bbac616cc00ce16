//! `objnav report`: the report of a study from its run folders — Tables 1 and 2 in the paper's
//! layout beside the paper's numbers, per-room tables, the random and oracle policies as floor
//! and ceiling, learning curves, and the paper's claims tested over seeds (the `study` crate;
//! docs/EXPERIMENTS.md, "Reports").
//!
//! With `--baselines`, the random and oracle policies are evaluated here (trainer's
//! `evaluate_baseline`) on every test episode set of the runs that no baseline result covers,
//! under the configuration of a run tested on it, and saved as `OUT/baselines/*.json`; a later
//! report finds them there (and in any `baselines/` folder under the run folders).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use study::report::BaselineNeed;
use study::runs::{Found, Skipped};
use trainer::config::RunConfig;
use trainer::eval::{Baseline, EvalOverrides, evaluate_baseline};

use crate::data::Data;
use crate::progress::Reporter;

/// Arguments of `objnav report`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Folders searched recursively for run folders (folders with a config.toml, e.g. an
    /// `objnav sweep` output) and for `baselines/` folders of random/oracle results.
    #[arg(required = true, num_args = 1..)]
    runs: Vec<PathBuf>,
    /// Folder to write the report into (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Evaluate the random and oracle policies on every test episode set that no baseline
    /// result covers, and save them in OUT/baselines/.
    #[arg(long)]
    baselines: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

/// Runs `objnav report`.
pub(crate) fn run(args: Args, data: &Data) -> anyhow::Result<()> {
    let mut found = study::runs::discover(&args.runs);
    let saved = args.out.join("baselines");
    if saved.is_dir() && !found.baselines.iter().any(|b| b.file.starts_with(&saved)) {
        read_saved(&saved, &mut found);
    }
    let mut study = study::study::build(found);
    if args.baselines {
        let needs = study::report::baseline_needs(&study);
        if !needs.is_empty() {
            let data = match data.get() {
                Ok(d) => d,
                Err(e) => {
                    // The report is still written, saying why the baselines are missing.
                    for need in needs {
                        study.skipped.push(Skipped {
                            path: need.run,
                            reason: format!(
                                "no {} baseline for episode set {}: {e:#}",
                                need.policy, need.set_hash
                            ),
                        });
                    }
                    return finish(&study, &args);
                }
            };
            let progress = Reporter::new(args.quiet);
            std::fs::create_dir_all(&saved)
                .with_context(|| format!("cannot create {}", saved.display()))?;
            for need in needs {
                match compute_baseline(&need, data, &saved, &progress) {
                    Ok(path) => match study::runs::read_baseline(&path) {
                        Ok(b) => study.baselines.push(b),
                        Err(e) => study.skipped.push(Skipped {
                            path,
                            reason: e.to_string(),
                        }),
                    },
                    Err(e) => study.skipped.push(Skipped {
                        path: need.run.clone(),
                        reason: format!(
                            "no {} baseline for episode set {}: {e:#}",
                            need.policy, need.set_hash
                        ),
                    }),
                }
            }
        }
    }
    finish(&study, &args)
}

/// Writes the report and says what it holds; an error when no run could be used.
fn finish(study: &study::study::Study, args: &Args) -> anyhow::Result<()> {
    let written = study::report::write_report(study, &args.runs, &args.out)
        .with_context(|| format!("writing the report into {}", args.out.display()))?;
    let mut out = std::io::stdout().lock();
    for s in &study.skipped {
        writeln!(out, "skipped {}: {}", s.path.display(), s.reason)?;
    }
    writeln!(
        out,
        "{} runs in {} tables, {} skipped; wrote {} files, index {}",
        study.runs.len(),
        study.tables.len(),
        study.skipped.len(),
        written.len(),
        args.out.join("report.md").display()
    )?;
    anyhow::ensure!(
        !study.runs.is_empty(),
        "no usable run under {} (report.md lists what was skipped and why)",
        args.runs
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

/// Reads the baseline results a previous report saved.
fn read_saved(dir: &Path, found: &mut Found) {
    study::runs::read_baselines(dir, found);
}

/// Evaluates one baseline on the episode set of `need` and saves it in `dir`.
fn compute_baseline(
    need: &BaselineNeed,
    data: &scene_core::DataDir,
    dir: &Path,
    progress: &Reporter,
) -> anyhow::Result<PathBuf> {
    let policy: Baseline = need.policy.parse().map_err(anyhow::Error::msg)?;
    let cfg = RunConfig::load_run(&need.run)?;
    // Without the set's file (a run's record keeps its results, not the generated sets), the
    // set is generated again from the run's configuration, as its evaluation generated it;
    // the hash below proves it is the same set.
    let file = episode_file(need)?;
    let report = evaluate_baseline(
        &cfg,
        data,
        file.as_deref(),
        policy,
        &EvalOverrides::default(),
        progress,
    )?;
    let source = file.as_ref().map_or_else(
        || {
            format!(
                "no file of the set is at hand, and the set generated from {}",
                need.run.join("config.toml").display()
            )
        },
        |f| f.display().to_string(),
    );
    anyhow::ensure!(
        report.set_hash == need.set_hash,
        "{source} holds episode set {}, not {}",
        report.set_hash,
        need.set_hash
    );
    let label = if need.set_label.is_empty() {
        "episodes"
    } else {
        need.set_label.as_str()
    };
    let path = dir.join(format!("{}-{label}-set{}.json", need.policy, need.set_hash));
    let text = serde_json::to_string_pretty(&report)?;
    scene_core::temp::write_atomic(&path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// The episode file a run's test result was made on: `RUN/eval/<set label>.json`, where the
/// evaluation saves generated sets, else the file the result names; `None` when neither is at
/// hand (then the set is generated again from the run's configuration).
fn episode_file(need: &BaselineNeed) -> anyhow::Result<Option<PathBuf>> {
    if !need.set_label.is_empty() {
        let saved = need
            .run
            .join("eval")
            .join(format!("{}.json", need.set_label));
        if saved.is_file() {
            return Ok(Some(saved));
        }
    }
    if let Some(result) = &need.result {
        let named = PathBuf::from(study::runs::read_result(result)?.episodes);
        if named.is_file() {
            return Ok(Some(named));
        }
    }
    Ok(None)
}

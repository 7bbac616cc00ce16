//! Sweeps: a grid of training runs over dotted configuration fields, planned here and run by
//! `objnav sweep`, on one machine (`--jobs`) or as a Slurm array (`--shard`, `--slurm`).
//!
//! A sweep file is TOML:
//!
//! ```toml
//! base = "../configs/quick.toml"   # optional, relative to the sweep file; default: the defaults
//! out = "runs/rewards"             # optional, relative to the working folder
//! record = "results/rewards"       # optional: where finished runs' small records go
//!
//! [set]                            # overrides of every run
//! "train.episodes" = 2000
//!
//! [axes]                           # the grid: every combination of the values
//! "reward.kind" = ["binary", "depth"]
//! "train.seed" = [1, 2, 3]
//! ```
//!
//! With `record`, every finished run's small record ([`crate::record`]) is copied to
//! `record/<name>` after it trains (and, with `objnav sweep --eval`, after its selection),
//! and a run whose record is complete is skipped without training, even where its run
//! folder is missing: a sweep committed to git continues on another clone.
//!
//! Axes are taken in the order of their keys (alphabetical), the last varying fastest; each
//! run's folder under `out` is named by its axis values (`reward.kind=depth,train.seed=2`).
//! Every run's configuration is built and validated before any run starts.
//!
//! ```
//! use trainer::sweep::{Shard, Sweep};
//! let sweep = Sweep::parse(
//!     "out = \"runs/demo\"\n[set]\n\"train.episodes\" = 100\n\
//!      [axes]\n\"reward.kind\" = [\"binary\", \"depth\"]\n\"train.seed\" = [1, 2, 3]\n",
//!     std::path::Path::new("."),
//! )?;
//! let runs = sweep.runs()?;
//! assert_eq!(runs.len(), 6);
//! assert_eq!(runs[1].name, "reward.kind=binary,train.seed=2");
//! assert_eq!(runs[5].config.train.seed, 3);
//! // Shard 1 of 4 takes every fourth run, starting at the second.
//! let shard: Shard = "1/4".parse()?;
//! let mine: Vec<usize> = runs.iter().filter(|r| shard.contains(r.index)).map(|r| r.index).collect();
//! assert_eq!(mine, [1, 5]);
//! # Ok::<(), trainer::Error>(())
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::Deserialize;

use crate::config::{Override, RunConfig};
use crate::{Error, Result};

/// The sweep file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    base: Option<PathBuf>,
    out: Option<PathBuf>,
    record: Option<PathBuf>,
    #[serde(default)]
    set: BTreeMap<String, toml::Value>,
    #[serde(default)]
    axes: BTreeMap<String, Vec<toml::Value>>,
}

/// A parsed sweep: a base configuration, fixed overrides and the axes of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The configuration every run starts from (`base`, or the defaults).
    pub base: RunConfig,
    /// The folder that holds one folder per run.
    pub out: PathBuf,
    /// The folder of the finished runs' records (`record`, relative to the working folder),
    /// if any.
    pub record: Option<PathBuf>,
    /// Overrides of every run (`[set]`).
    pub set: Vec<Override>,
    /// The grid's axes, in key order: a dotted key and its values.
    pub axes: Vec<(String, Vec<toml::Value>)>,
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedRun {
    /// Its position in the grid (0-based; shards and Slurm array tasks count these).
    pub index: usize,
    /// Its folder name: its axis values, `key=value` joined by commas (`base` with no axes).
    pub name: String,
    /// Its run folder (`out/name`).
    pub dir: PathBuf,
    /// Its record folder (`record/name`), when the sweep keeps records.
    pub record: Option<PathBuf>,
    /// Its axis values.
    pub axes: Vec<Override>,
    /// Its resolved, validated configuration.
    pub config: RunConfig,
}

impl Sweep {
    /// Reads a sweep file; `base` is relative to the file's folder, `out` to the working
    /// folder (default: `runs/<file stem>`).
    ///
    /// # Errors
    /// [`Error::Io`], or [`Error::Config`] naming the file and what is wrong with it.
    pub fn load(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
        let folder = path.parent().unwrap_or(Path::new("."));
        let mut sweep = Sweep::parse(&text, folder)
            .map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        if sweep.out.as_os_str().is_empty() {
            let stem = path
                .file_stem()
                .map_or("sweep".into(), |s| s.to_string_lossy());
            sweep.out = Path::new("runs").join(stem.as_ref());
        }
        Ok(sweep)
    }

    /// Parses a sweep from text, reading `base` relative to `folder`; without `out` the
    /// output folder is empty (as [`Sweep::load`] fills it in).
    ///
    /// # Errors
    /// [`Error::Config`]: bad TOML, an unreadable base, an axis without values or with a
    /// repeated value, a key both set and swept.
    pub fn parse(text: &str, folder: &Path) -> Result<Sweep> {
        let file: SweepFile =
            toml::from_str(text).map_err(|e| Error::Config(e.message().to_owned()))?;
        let base = match &file.base {
            Some(p) => RunConfig::load(&folder.join(p))?,
            None => RunConfig::default(),
        };
        let set: Vec<Override> = file
            .set
            .into_iter()
            .map(|(k, v)| Override::new(k, v))
            .collect();
        for (key, values) in &file.axes {
            if values.is_empty() {
                return Err(Error::Config(format!("axes.\"{key}\": no values")));
            }
            let distinct: BTreeSet<String> = values.iter().map(toml::Value::to_string).collect();
            if distinct.len() != values.len() {
                return Err(Error::Config(format!(
                    "axes.\"{key}\": a value is repeated"
                )));
            }
            if set.iter().any(|o| &o.key == key) {
                return Err(Error::Config(format!(
                    "\"{key}\" is both in [set] and in [axes]"
                )));
            }
        }
        Ok(Sweep {
            base,
            out: file.out.unwrap_or_default(),
            record: file.record,
            set,
            axes: file.axes.into_iter().collect(),
        })
    }

    /// How many runs the grid has.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|(_, v)| v.len()).product()
    }

    /// Whether the grid is empty (never: a sweep without axes is one run).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every run of the grid, in order, each configuration built and validated.
    ///
    /// # Errors
    /// [`Error::Config`] naming the run and the override that fails, or two runs whose names
    /// would be the same folder.
    pub fn runs(&self) -> Result<Vec<PlannedRun>> {
        let mut runs = Vec::with_capacity(self.len());
        let mut names = BTreeSet::new();
        for index in 0..self.len() {
            let mut rest = index;
            let mut axes = Vec::with_capacity(self.axes.len());
            for (key, values) in self.axes.iter().rev() {
                axes.push(Override::new(
                    key.clone(),
                    values[rest % values.len()].clone(),
                ));
                rest /= values.len();
            }
            axes.reverse();
            let name = run_name(&axes);
            let sets: Vec<Override> = self.set.iter().chain(&axes).cloned().collect();
            let config = self
                .base
                .clone()
                .apply(&sets)
                .map_err(|e| Error::Config(format!("run {name}: {e}")))?;
            if !names.insert(name.clone()) {
                return Err(Error::Config(format!(
                    "two runs would share the folder {name}: make the axis values differ in \
                     letters, digits, '.', '-' or '_'"
                )));
            }
            runs.push(PlannedRun {
                index,
                dir: self.out.join(&name),
                record: self.record.as_ref().map(|r| r.join(&name)),
                name,
                axes,
                config,
            });
        }
        Ok(runs)
    }
}

/// A run's folder name from its axis values: `key=value` joined by commas, every character
/// other than a letter, digit, `.`, `-`, `_` or `=` replaced by `_`; `base` without axes.
pub fn run_name(axes: &[Override]) -> String {
    if axes.is_empty() {
        return "base".to_owned();
    }
    axes.iter()
        .map(|o| {
            format!("{}={}", o.key, o.value_text())
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_' | '=') {
                        c
                    } else {
                        '_'
                    }
                })
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join(",")
}

/// One of `count` disjoint slices of a sweep (`--shard I/N`): the runs whose index is `index`
/// modulo `count`, so shards stay balanced whatever the grid's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which slice, from 0.
    pub index: usize,
    /// How many slices.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether the run at `run_index` belongs to this shard.
    pub fn contains(&self, run_index: usize) -> bool {
        run_index % self.count == self.index
    }
}

impl FromStr for Shard {
    type Err = Error;

    fn from_str(s: &str) -> Result<Shard> {
        let bad = || {
            Error::Config(format!(
                "--shard {s}: expected I/N with 0 <= I < N, such as 0/4"
            ))
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A part of a sweep's grid chosen by axis values (`--only KEY=V1,V2`, repeatable): the runs
/// whose value on `key` is one of `values`. Several of them must all hold.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Only {
    /// An axis of the sweep (a dotted key).
    pub key: String,
    /// The values kept, as run names write them (`mjolnir-o`, `2`, `0.1`).
    pub values: Vec<String>,
}

impl Only {
    /// Whether `run` has one of the kept values on this axis.
    pub fn contains(&self, run: &PlannedRun) -> bool {
        run.axes
            .iter()
            .any(|o| o.key == self.key && self.values.contains(&o.value_text()))
    }

    /// Checks that `key` is an axis of `sweep` and that every value is one of its values, so a
    /// typo selects nothing silently never.
    ///
    /// # Errors
    /// [`Error::Config`] naming the key or value and what the sweep has instead.
    pub fn check(&self, sweep: &Sweep) -> Result<()> {
        let Some((_, values)) = sweep.axes.iter().find(|(k, _)| *k == self.key) else {
            let keys: Vec<&str> = sweep.axes.iter().map(|(k, _)| k.as_str()).collect();
            return Err(Error::Config(format!(
                "--only {}: not an axis of this sweep (its axes: {})",
                self.key,
                if keys.is_empty() {
                    "none".to_owned()
                } else {
                    keys.join(", ")
                }
            )));
        };
        let texts: Vec<String> = values
            .iter()
            .map(|v| Override::new(self.key.clone(), v.clone()).value_text())
            .collect();
        for v in &self.values {
            if !texts.contains(v) {
                return Err(Error::Config(format!(
                    "--only {}={v}: not a value of the axis (its values: {})",
                    self.key,
                    texts.join(", ")
                )));
            }
        }
        Ok(())
    }
}

impl FromStr for Only {
    type Err = Error;

    fn from_str(s: &str) -> Result<Only> {
        let bad = || {
            Error::Config(format!(
                "--only {s}: expected KEY=VALUE[,VALUE…], such as model.kind=gcn,mjolnir-o"
            ))
        };
        let (key, list) = s.split_once('=').ok_or_else(bad)?;
        let values: Vec<String> = list.split(',').map(|v| v.trim().to_owned()).collect();
        if key.trim().is_empty() || values.iter().any(String::is_empty) {
            return Err(bad());
        }
        Ok(Only {
            key: key.trim().to_owned(),
            values,
        })
    }
}

/// Where a planned run stands on disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// No checkpoint yet: (re)started from scratch.
    New,
    /// A checkpoint short of the planned episodes: resumed from it.
    Partial {
        /// Episodes the checkpoint holds.
        episodes: u64,
    },
    /// Trained to its planned episodes: skipped.
    Done,
    /// Its record is complete ([`crate::record::is_done`]): skipped, and not recorded again.
    Recorded,
}

impl PlannedRun {
    /// Where this run stands: [`RunStatus::Recorded`] when its record is complete (with a
    /// selection that saw its final checkpoint, when `evaluated` is asked), else its folder's
    /// latest checkpoint against its planned episodes.
    ///
    /// # Errors
    /// [`Error::Config`] when the folder or the record holds a run of another configuration
    /// (the sweep file changed under it: move the folder away or restore the file); a broken
    /// checkpoint record.
    pub fn status(&self, evaluated: bool) -> Result<RunStatus> {
        if let Some(record) = &self.record
            && crate::record::is_done(record, &self.config, evaluated)?
        {
            return Ok(RunStatus::Recorded);
        }
        let found = crate::checkpoint::latest(&self.dir)?;
        if found.is_none() && !self.dir.join("config.toml").is_file() {
            return Ok(RunStatus::New);
        }
        let saved = RunConfig::load_run(&self.dir)?;
        if !same_run(&saved, &self.config) {
            return Err(Error::Config(format!(
                "{}: holds a run of another configuration than the sweep plans for it; move \
                 the folder away or restore the sweep file",
                self.dir.display()
            )));
        }
        let Some(found) = found else {
            // The planned run, killed before its first checkpoint: started over.
            return Ok(RunStatus::New);
        };
        if found.state.episodes >= self.config.train.episodes {
            Ok(RunStatus::Done)
        } else {
            Ok(RunStatus::Partial {
                episodes: found.state.episodes,
            })
        }
    }
}

/// Whether a saved run is the planned one: equal but for what a resume may change
/// (the total of episodes, how often it logs and checkpoints, how many checkpoints it keeps,
/// progress reports) and where the prepared scenes are cached (a cache of the same scenes
/// anywhere gives the same run).
pub fn same_run(saved: &RunConfig, planned: &RunConfig) -> bool {
    let mut a = saved.clone();
    a.train.episodes = planned.train.episodes;
    a.train.log_every = planned.train.log_every;
    a.train.checkpoint_every = planned.train.checkpoint_every;
    a.train.keep_checkpoints = planned.train.keep_checkpoints;
    a.train.progress = planned.train.progress;
    a.scenes
        .prepared_dir
        .clone_from(&planned.scenes.prepared_dir);
    a == *planned
}

/// Settings of the Slurm array script ([`slurm_script`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// Array tasks (shards); each runs `--shard $SLURM_ARRAY_TASK_ID/tasks`.
    pub tasks: usize,
    /// CPUs per task (`--cpus-per-task`; the runs' workers).
    pub cpus: usize,
    /// Wall-clock limit per task (`--time`, such as `24:00:00`).
    pub time: String,
    /// The `objnav` binary the tasks run.
    pub binary: PathBuf,
    /// Flags every task passes on to `objnav sweep` after `--shard` (such as `--eval` or
    /// `--device cuda`), so a task does what the command that wrote the script would do.
    pub task_args: Vec<String>,
}

/// An `sbatch --array` script that runs `sweep_file` as `opts.tasks` shards, each logging to
/// `OUT/slurm/JOB_TASK.log`. Submitting it again skips finished runs and resumes broken ones.
pub fn slurm_script(sweep_file: &Path, sweep: &Sweep, opts: &SlurmOptions) -> String {
    let out = sweep.out.display();
    let last = opts.tasks.saturating_sub(1);
    let stem = sweep_file
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy());
    format!(
        "#!/usr/bin/env bash\n\
         # objnav sweep {file} as a Slurm array of {tasks} tasks over {runs} runs; written by\n\
         # `objnav sweep --slurm`. Needs a filesystem shared by every node. Submit it again to\n\
         # go on: finished runs are skipped, broken ones resumed from their last checkpoint.\n\
         #SBATCH --job-name=objnav-{stem}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --time={time}\n\
         #SBATCH --output={out}/slurm/%A_%a.log\n\
         set -euo pipefail\n\
         mkdir -p {out}/slurm\n\
         exec {binary} sweep {file} --shard \"${{SLURM_ARRAY_TASK_ID}}/{tasks}\"{extra} --quiet\n",
        file = sweep_file.display(),
        extra = opts
            .task_args
            .iter()
            .map(|a| format!(" {a}"))
            .collect::<String>(),
        tasks = opts.tasks,
        runs = sweep.len(),
        cpus = opts.cpus,
        time = opts.time,
        binary = opts.binary.display(),
    )
}

#[cfg(test)]
mod tests;

//! Model selection: which checkpoint of a run its tables report (`eval.select`).
//!
//! - `val` (the default): every kept checkpoint is scored on the validation set (generated from
//!   [`RunConfig::val_scenes`], `eval.val_per_room` episodes per room type), the best is kept,
//!   and that one checkpoint is evaluated once on the test set.
//! - `test`: every kept checkpoint is scored on the test set and the best is reported: the
//!   reference's way (its `main_eval.py` keeps the best test score over checkpoints), which
//!   overstates the score by the luck of the pick.
//! - `last`: the latest checkpoint on the test set, no selection.
//!
//! "Best" is the highest success rate (`L ≥ 1`), then the highest SPL, then the later
//! checkpoint. Every score is an ordinary result file in `RUN/eval/` ([`crate::eval`]); one
//! that exists for the same checkpoint, episode set and policy mode is read instead of being
//! computed again, so an interrupted selection resumes where it stopped. The outcome is written
//! to `RUN/selection.json` ([`Selection`]), which `objnav report` reads.
//!
//! Selection can only choose among the checkpoints a run kept: runs meant for it set
//! `train.keep_checkpoints = 0` (keep all) or a count that covers the run
//! (docs/EXPERIMENTS.md, "Model selection").

use std::path::{Path, PathBuf};

use nav_env::metrics::Summary;
use scene_core::{DataDir, Progress};
use serde::{Deserialize, Serialize};

use crate::checkpoint::{self, Found};
use crate::config::{RunConfig, Select};
use crate::eval::{EvalOverrides, EvalReport, RunEvaluator, SetPart, list_run};
use crate::io::write_atomic;
use crate::{Error, Result};

/// The file name of a run's selection record.
pub const SELECTION_FILE: &str = "selection.json";

/// One checkpoint's score on the selection set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Its folder name, `ep-000020000`.
    pub checkpoint: String,
    /// Episodes trained when it was written.
    pub trained_episodes: u64,
    /// Its result file, relative to the run folder.
    pub result: PathBuf,
    /// Its headline scores on the selection set.
    pub summary: Summary,
}

/// The test evaluation a run reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestResult {
    /// The result file, relative to the run folder.
    pub result: PathBuf,
    /// Episodes trained at the checkpoint evaluated.
    pub trained_episodes: u64,
    /// Its headline scores.
    pub summary: Summary,
}

/// `RUN/selection.json`: how the reported checkpoint was chosen and its test scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// The rule used.
    pub select: Select,
    /// The short label of the episode set checkpoints were ranked on (empty for `last`).
    pub selection_set: String,
    /// Every checkpoint scored, oldest first (empty for `last`).
    pub candidates: Vec<Candidate>,
    /// The checkpoint reported.
    pub chosen: String,
    /// Its test evaluation.
    pub test: TestResult,
}

impl Selection {
    /// Whether this selection saw a checkpoint at `episodes` or later (as its test result or
    /// as a candidate), so that a run trained to `episodes` needs no new selection.
    pub fn saw(&self, episodes: u64) -> bool {
        self.test.trained_episodes >= episodes
            || self
                .candidates
                .iter()
                .any(|c| c.trained_episodes >= episodes)
    }

    /// Reads `run/selection.json`, if there is one.
    ///
    /// # Errors
    /// [`Error::Io`] and [`Error::Checkpoint`] (a broken file, named).
    pub fn load(run: &Path) -> Result<Option<Selection>> {
        let path = run.join(SELECTION_FILE);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| Error::Checkpoint(format!("{}: {e}", path.display()))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(Error::io(&path)(e)),
        }
    }
}

/// The order of [`Select`]'s "best": success rate, then SPL, then training episodes.
fn better(a: &Candidate, b: &Candidate) -> bool {
    let key = |c: &Candidate| (c.summary.all.success, c.summary.all.spl, c.trained_episodes);
    let (ka, kb) = (key(a), key(b));
    ka.0.total_cmp(&kb.0)
        .then(ka.1.total_cmp(&kb.1))
        .then(ka.2.cmp(&kb.2))
        .is_gt()
}

/// The candidate [`better`] than every other one.
fn best(candidates: &[Candidate]) -> Option<&Candidate> {
    candidates
        .iter()
        .fold(None, |acc: Option<&Candidate>, c| match acc {
            Some(b) if !better(c, b) => Some(b),
            _ => Some(c),
        })
}

/// Scores `found` with `ev`, reading its result file instead when one of the same name and
/// episode set exists.
fn score(
    ev: &RunEvaluator,
    run: &Path,
    found: &Found,
    progress: &dyn Progress,
) -> Result<Candidate> {
    let name = ev.result_name(found);
    let rel = Path::new("eval").join(format!("{name}.json"));
    let path = run.join(&rel);
    let existing = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<EvalReport>(&t).ok())
        .filter(|r| r.trained_episodes == found.state.episodes && r.policy.is_none());
    let report = match existing {
        Some(r) => r,
        None => ev.evaluate(found, Some(&name), progress)?.0,
    };
    Ok(Candidate {
        checkpoint: folder_name(&found.dir),
        trained_episodes: found.state.episodes,
        result: rel,
        summary: report.headline().clone(),
    })
}

fn folder_name(dir: &Path) -> String {
    dir.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

/// Chooses the checkpoint run `run` reports under `eval.select` (or `overrides.select`),
/// evaluates it on the test set (`episodes_file`, else the run's own), and writes
/// `run/selection.json`.
///
/// # Errors
/// [`Error::NotARun`]; [`Error::Checkpoint`] when the run has no complete checkpoint; the
/// errors of evaluation.
pub fn select_run(
    run: &Path,
    data: &DataDir,
    episodes_file: Option<&Path>,
    overrides: &EvalOverrides,
    progress: &dyn Progress,
) -> Result<Selection> {
    let mut cfg = RunConfig::load_run(run)?;
    if let Some(s) = overrides.select {
        cfg.eval.select = s;
    }
    let listing = list_run(run)?;
    let checkpoints: Vec<Found> = listing
        .checkpoints
        .iter()
        .map(|c| Found {
            dir: run.join("checkpoints").join(&c.name),
            state: c.state,
        })
        .collect();
    let latest = checkpoint::latest(run)?
        .or_else(|| checkpoints.last().cloned())
        .ok_or_else(|| Error::Checkpoint(format!("{}: no checkpoint", run.display())))?;
    let overrides = EvalOverrides {
        select: Some(cfg.eval.select),
        ..overrides.clone()
    };
    let open = |which, file| RunEvaluator::open(run, data, file, which, &overrides, progress);
    let selection = match cfg.eval.select {
        Select::Last => {
            let test = open(SetPart::Test, episodes_file)?;
            let c = score(&test, run, &latest, progress)?;
            Selection {
                select: Select::Last,
                selection_set: String::new(),
                candidates: Vec::new(),
                chosen: c.checkpoint.clone(),
                test: TestResult {
                    result: c.result,
                    trained_episodes: c.trained_episodes,
                    summary: c.summary,
                },
            }
        }
        Select::Val | Select::Test => {
            let pool = if checkpoints.is_empty() {
                std::slice::from_ref(&latest)
            } else {
                checkpoints.as_slice()
            };
            let on_test = cfg.eval.select == Select::Test;
            let ranker = if on_test {
                open(SetPart::Test, episodes_file)?
            } else {
                open(SetPart::Val, None)?
            };
            let candidates = pool
                .iter()
                .map(|f| score(&ranker, run, f, progress))
                .collect::<Result<Vec<_>>>()?;
            let chosen = best(&candidates).expect("one candidate at least").clone();
            let test = if on_test {
                chosen.clone()
            } else {
                let found = pool
                    .iter()
                    .find(|f| folder_name(&f.dir) == chosen.checkpoint)
                    .expect("the chosen candidate is in the pool");
                score(&open(SetPart::Test, episodes_file)?, run, found, progress)?
            };
            Selection {
                select: cfg.eval.select,
                selection_set: ranker.set_label().to_owned(),
                candidates,
                chosen: chosen.checkpoint,
                test: TestResult {
                    result: test.result,
                    trained_episodes: test.trained_episodes,
                    summary: test.summary,
                },
            }
        }
    };
    let path = run.join(SELECTION_FILE);
    write_atomic(
        &path,
        serde_json::to_string_pretty(&selection)
            .expect("serialises")
            .as_bytes(),
    )?;
    Ok(selection)
}

#[cfg(test)]
mod tests {
    use nav_env::metrics::{PathMetric, Rates};

    use super::*;

    fn candidate(name: &str, episodes: u64, success: f64, spl: f64) -> Candidate {
        let mut summary = Summary::of(&[], PathMetric::Actions);
        summary.all = Rates {
            episodes: 100,
            success,
            spl,
        };
        Candidate {
            checkpoint: name.into(),
            trained_episodes: episodes,
            result: PathBuf::from(format!("eval/{name}.json")),
            summary,
        }
    }

    #[test]
    fn the_best_has_the_highest_success_then_spl_then_training() {
        let cs = [
            candidate("a", 10, 0.5, 0.2),
            candidate("b", 20, 0.6, 0.1),
            candidate("c", 30, 0.6, 0.3),
            candidate("d", 40, 0.6, 0.3),
            candidate("e", 50, 0.4, 0.9),
        ];
        assert_eq!(
            best(&cs).unwrap().checkpoint,
            "d",
            "a tie goes to the later"
        );
        assert_eq!(best(&cs[..3]).unwrap().checkpoint, "c", "SPL breaks a tie");
        assert_eq!(best(&cs[..2]).unwrap().checkpoint, "b", "success first");
        assert_eq!(best(&cs[4..]).unwrap().checkpoint, "e");
        assert!(best(&[]).is_none());
        // Order does not matter.
        let mut rev = cs.to_vec();
        rev.reverse();
        assert_eq!(best(&rev).unwrap().checkpoint, "d");
    }

    #[test]
    fn a_selection_round_trips_and_a_broken_file_is_named() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(Selection::load(dir.path()).unwrap(), None);
        let c = candidate("ep-000000010", 10, 0.5, 0.2);
        let s = Selection {
            select: Select::Val,
            selection_set: "episodes-ithor-val-10".into(),
            candidates: vec![c.clone()],
            chosen: c.checkpoint.clone(),
            test: TestResult {
                result: c.result.clone(),
                trained_episodes: 10,
                summary: c.summary.clone(),
            },
        };
        let text = serde_json::to_string(&s).unwrap();
        assert!(text.contains("\"select\":\"val\""), "{text}");
        std::fs::write(dir.path().join(SELECTION_FILE), &text).unwrap();
        assert_eq!(Selection::load(dir.path()).unwrap(), Some(s));
        std::fs::write(dir.path().join(SELECTION_FILE), "{").unwrap();
        let e = Selection::load(dir.path()).unwrap_err().to_string();
        assert!(e.contains(SELECTION_FILE), "{e}");
    }
}

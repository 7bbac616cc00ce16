//! Minimal serde views of the files a run folder holds, so that the study reads them without
//! depending on the trainer (and so on burn). Unknown fields are ignored and optional ones
//! default, so files of older and newer versions read alike.
//!
//! - [`ResultFile`]: an evaluation result, `trainer::eval::EvalReport` (`RUN/eval/*.json`).
//! - [`Selection`]: `RUN/selection.json`, which checkpoint the trainer selected and its test
//!   result.
//! - [`LogPoint`]: one line of `RUN/train.jsonl`, `trainer::train::LogLine`.

use nav_env::metrics::{EpisodeResult, PathMetric, Summary};
use serde::{Deserialize, Serialize};

/// The fields of an evaluation result file that the study uses.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ResultFile {
    /// Episodes trained at the checkpoint evaluated (0 for a baseline).
    #[serde(default)]
    pub trained_episodes: u64,
    /// The episode file, or `generated (…)`.
    #[serde(default)]
    pub episodes: String,
    /// The episode set's short label (its file stem).
    #[serde(default)]
    pub set_label: String,
    /// A hash of the episode set's episodes (empty in older files).
    #[serde(default)]
    pub set_hash: String,
    /// `random` or `oracle` for a baseline; absent for a trained model.
    #[serde(default)]
    pub policy: Option<String>,
    /// Whether actions were greedy.
    #[serde(default)]
    pub greedy: bool,
    /// The SPL path metric of the headline numbers.
    #[serde(default)]
    pub metric: PathMetric,
    /// Scores with path lengths in actions.
    #[serde(default)]
    pub summary: Option<Summary>,
    /// Scores with path lengths in metres.
    #[serde(default)]
    pub summary_metres: Option<Summary>,
    /// One result per episode.
    #[serde(default)]
    pub results: Vec<EpisodeResult>,
}

impl ResultFile {
    /// The headline scores: the summary under the file's metric, else the other summary's
    /// metric recomputed from the per-episode results; `None` when the file has neither.
    pub fn headline(&self) -> Option<Summary> {
        let stored = match self.metric {
            PathMetric::Actions => self.summary.as_ref(),
            PathMetric::Metres => self.summary_metres.as_ref(),
        };
        match stored {
            Some(s) => Some(s.clone()),
            None if !self.results.is_empty() => Some(Summary::of(&self.results, self.metric)),
            None => None,
        }
    }
}

/// `RUN/selection.json`: the checkpoint chosen and its test result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// `val`, `test` or `last`.
    pub select: String,
    /// The episode set used for selection (empty for `last`).
    #[serde(default)]
    pub selection_set: String,
    /// The checkpoint chosen.
    #[serde(default)]
    pub chosen: String,
    /// The chosen checkpoint's test result.
    pub test: SelectionTest,
}

/// The `test` part of a [`Selection`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SelectionTest {
    /// The result file, relative to the run folder.
    #[serde(default)]
    pub result: Option<String>,
    /// Episodes trained at the chosen checkpoint.
    #[serde(default)]
    pub trained_episodes: u64,
    /// The test scores (when absent, the result file's are used).
    #[serde(default)]
    pub summary: Option<Summary>,
}

/// The fields of a training log line that the learning curves use.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LogPoint {
    /// Episodes finished so far.
    pub episodes: u64,
    /// Success rate over the window, in [0, 1].
    pub success: f64,
    /// Mean reward per episode over the window.
    pub reward: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_ignore_unknown_fields_and_default_missing_ones() {
        let r: ResultFile = serde_json::from_str(
            r#"{"run": "x", "trained_episodes": 4, "results": [
            {"scene":"FloorPlan21","room":"kitchen","target":"Toaster","success":true,
             "length":8,"optimal":4,"travelled_m":0.5,"optimal_m":0.5,"reward":5.0}]}"#,
        )
        .unwrap();
        assert_eq!(r.trained_episodes, 4);
        assert!(r.summary.is_none() && r.policy.is_none());
        let h = r.headline().unwrap();
        assert!(
            (h.all.spl - 0.5).abs() < 1e-12,
            "recomputed from the results"
        );
        assert!(ResultFile::default().headline().is_none());
        let s: Selection = serde_json::from_str(
            r#"{"select": "val", "candidates": [], "test": {"result": "eval/a.json"}}"#,
        )
        .unwrap();
        assert_eq!(s.test.result.as_deref(), Some("eval/a.json"));
        assert!(s.test.summary.is_none());
        let l: LogPoint = serde_json::from_str(
            r#"{"episodes": 10, "success": 0.5, "reward": 1.5, "length": 3.0, "loss": 1}"#,
        )
        .unwrap();
        assert_eq!(l.episodes, 10);
    }
}

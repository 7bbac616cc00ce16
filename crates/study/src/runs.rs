//! Finding run folders and reading what the report needs of each: the configuration, the test
//! result (through `selection.json` or the newest evaluation result) and the training log.
//!
//! Nothing here fails the report: a run that cannot be used is a [`Skipped`] entry naming the
//! file and the reason, and a problem that leaves the run usable (a bad log line, an unreadable
//! extra result) is a [`Note`].

use std::path::{Path, PathBuf};

use nav_env::metrics::Summary;

use crate::views::{LogPoint, ResultFile, Selection};
use crate::{Error, Result};

/// Folders deeper than this under a root are not searched (a guard against link cycles).
const MAX_DEPTH: usize = 24;

/// Which checkpoint's result is a run's test result.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
pub enum SelectionLabel {
    /// The best checkpoint on a validation set (`selection.json`, `select = "val"`).
    Val,
    /// The best checkpoint on the test set itself, the reference's way (`select = "test"`).
    Test,
    /// The latest checkpoint: `selection.json` says `last`, or there is no `selection.json`
    /// and the newest evaluation result was taken.
    Last,
}

impl SelectionLabel {
    /// The label as written in the tables.
    pub fn name(&self) -> &'static str {
        match self {
            SelectionLabel::Val => "val",
            SelectionLabel::Test => "test",
            SelectionLabel::Last => "last",
        }
    }
}

/// A run's test result.
#[derive(Debug, Clone, PartialEq)]
pub struct TestResult {
    /// Its scores.
    pub summary: Summary,
    /// How the checkpoint was chosen.
    pub selection: SelectionLabel,
    /// The episode set used to select it (empty for `last`).
    pub selection_set: String,
    /// The result file, when known.
    pub file: Option<PathBuf>,
    /// Episodes trained at the checkpoint.
    pub trained_episodes: u64,
    /// The test episode set's label (may be empty).
    pub set_label: String,
    /// The test episode set's hash (may be empty).
    pub set_hash: String,
}

/// One usable run folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The folder.
    pub dir: PathBuf,
    /// `config.toml`.
    pub config: toml::Table,
    /// The test result.
    pub test: TestResult,
    /// The training log, ordered by episodes (empty when the run has none).
    pub log: Vec<LogPoint>,
}

impl Run {
    /// `train.seed`, if set.
    pub fn seed(&self) -> Option<i64> {
        self.config
            .get("train")
            .and_then(|t| t.get("seed"))
            .and_then(toml::Value::as_integer)
    }
}

/// A baseline policy's result (`random` or `oracle`).
#[derive(Debug, Clone, PartialEq)]
pub struct BaselineResult {
    /// `random` or `oracle`.
    pub policy: String,
    /// The file.
    pub file: PathBuf,
    /// The episode set's label.
    pub set_label: String,
    /// The episode set's hash.
    pub set_hash: String,
    /// The scores.
    pub summary: Summary,
}

/// A run folder (or file) that the report could not use, and why.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Skipped {
    /// The folder or file.
    pub path: PathBuf,
    /// Why.
    pub reason: String,
}

/// A problem that left its run usable.
pub type Note = Skipped;

/// Everything found under the roots.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Found {
    /// The usable runs, in folder order.
    pub runs: Vec<Run>,
    /// Baseline results from `baselines/` folders.
    pub baselines: Vec<BaselineResult>,
    /// Runs and files not used.
    pub skipped: Vec<Skipped>,
    /// Problems that left a run usable.
    pub notes: Vec<Note>,
}

/// Searches every root recursively for run folders (folders with a `config.toml`; their
/// subfolders are not searched) and `baselines/` folders (their JSON files are baseline
/// results); hidden folders are left out.
pub fn discover(roots: &[PathBuf]) -> Found {
    let mut found = Found::default();
    for root in roots {
        if !root.is_dir() {
            found.skipped.push(Skipped {
                path: root.clone(),
                reason: "not a folder".into(),
            });
            continue;
        }
        walk(root, 0, &mut found);
    }
    found
}

fn walk(dir: &Path, depth: usize, found: &mut Found) {
    if dir.join("config.toml").is_file() {
        match load_run(dir, &mut found.notes) {
            Ok(run) => found.runs.push(run),
            Err(e) => found.skipped.push(Skipped {
                path: dir.to_owned(),
                reason: e.to_string(),
            }),
        }
        return;
    }
    if dir.file_name().is_some_and(|n| n == "baselines") {
        read_baselines(dir, found);
    }
    if depth >= MAX_DEPTH {
        found.notes.push(Note {
            path: dir.to_owned(),
            reason: format!("not searched: deeper than {MAX_DEPTH} folders"),
        });
        return;
    }
    match sorted_entries(dir) {
        Ok(entries) => {
            for e in entries {
                let hidden = e
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'));
                if e.is_dir() && !hidden {
                    walk(&e, depth + 1, found);
                }
            }
        }
        Err(e) => found.skipped.push(Skipped {
            path: dir.to_owned(),
            reason: e.to_string(),
        }),
    }
}

fn sorted_entries(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(Error::io(dir))? {
        out.push(e.map_err(Error::io(dir))?.path());
    }
    out.sort();
    Ok(out)
}

/// Reads every JSON file of a `baselines/` folder into `found` (files that are not baseline
/// results are listed as skipped).
pub fn read_baselines(dir: &Path, found: &mut Found) {
    let entries = match sorted_entries(dir) {
        Ok(e) => e,
        Err(e) => {
            found.skipped.push(Skipped {
                path: dir.to_owned(),
                reason: e.to_string(),
            });
            return;
        }
    };
    for file in entries {
        if file.extension().is_none_or(|e| e != "json") || !file.is_file() {
            continue;
        }
        match read_baseline(&file) {
            Ok(b) => found.baselines.push(b),
            Err(e) => found.skipped.push(Skipped {
                path: file,
                reason: e.to_string(),
            }),
        }
    }
}

/// Reads a baseline result file: an evaluation result whose `policy` is `random` or `oracle`.
///
/// # Errors
/// [`Error::Io`], or [`Error::Field`] when the file is not such a result.
pub fn read_baseline(file: &Path) -> Result<BaselineResult> {
    let r = read_result(file)?;
    let policy = match r.policy.as_deref() {
        Some(p @ ("random" | "oracle")) => p.to_owned(),
        Some(other) => {
            return Err(Error::field(
                file,
                "policy",
                format!("`{other}` is not a baseline (random, oracle)"),
            ));
        }
        None => {
            return Err(Error::field(
                file,
                "policy",
                "missing: the result of a trained model, not of a baseline",
            ));
        }
    };
    let summary = headline(&r, file)?;
    Ok(BaselineResult {
        policy,
        file: file.to_owned(),
        set_label: r.set_label,
        set_hash: r.set_hash,
        summary,
    })
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(Error::io(path))
}

/// Reads an evaluation result file.
///
/// # Errors
/// [`Error::Io`], or [`Error::Field`] naming what does not parse.
pub fn read_result(path: &Path) -> Result<ResultFile> {
    let text = read_text(path)?;
    serde_json::from_str(&text).map_err(|e| Error::field(path, "-", json_reason(&e)))
}

fn json_reason(e: &serde_json::Error) -> String {
    format!("not an evaluation result: {e}")
}

fn headline(r: &ResultFile, path: &Path) -> Result<Summary> {
    r.headline()
        .ok_or_else(|| Error::field(path, "summary", "missing, and no per-episode `results`"))
}

/// Whether a JSON file in `eval/` is an episode set (`"format": "objnav-episodes"`), which is
/// not a result.
fn is_episode_set(text: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(text)
        .ok()
        .and_then(|v| {
            v.get("format")
                .and_then(|f| f.as_str())
                .map(|f| f == "objnav-episodes")
        })
        .unwrap_or(false)
}

/// Reads one run folder.
///
/// # Errors
/// The reason the run cannot be used: an unreadable `config.toml` or `selection.json`, or no
/// test result.
pub fn load_run(dir: &Path, notes: &mut Vec<Note>) -> Result<Run> {
    let cfg_path = dir.join("config.toml");
    let config: toml::Table = read_text(&cfg_path)?
        .parse()
        .map_err(|e: toml::de::Error| Error::field(&cfg_path, "-", e.message()))?;
    for (section, field) in [("model", "kind"), ("reward", "kind")] {
        if config
            .get(section)
            .and_then(|s| s.get(field))
            .and_then(toml::Value::as_str)
            .is_none()
        {
            return Err(Error::field(
                &cfg_path,
                &format!("{section}.{field}"),
                "missing or not a string",
            ));
        }
    }
    let sel_path = dir.join("selection.json");
    let test = if sel_path.is_file() {
        from_selection(dir, &sel_path, notes)?
    } else {
        newest_result(dir, notes)?
    };
    let log = read_log(dir, notes);
    Ok(Run {
        dir: dir.to_owned(),
        config,
        test,
        log,
    })
}

fn from_selection(dir: &Path, sel_path: &Path, notes: &mut Vec<Note>) -> Result<TestResult> {
    let sel: Selection = serde_json::from_str(&read_text(sel_path)?)
        .map_err(|e| Error::field(sel_path, "-", format!("not a selection file: {e}")))?;
    let selection = match sel.select.as_str() {
        "val" => SelectionLabel::Val,
        "test" => SelectionLabel::Test,
        "last" => SelectionLabel::Last,
        other => {
            return Err(Error::field(
                sel_path,
                "select",
                format!("`{other}`: expected val, test or last"),
            ));
        }
    };
    let file = sel.test.result.as_ref().map(|r| dir.join(r));
    // The result file gives the episode set; its scores stand in for a missing summary.
    let result = match &file {
        Some(f) => match read_result(f) {
            Ok(r) => Some(r),
            Err(e) if sel.test.summary.is_some() => {
                notes.push(Note {
                    path: f.clone(),
                    reason: format!("{e} (the scores of selection.json are used)"),
                });
                None
            }
            Err(e) => return Err(e),
        },
        None => None,
    };
    let summary = match (sel.test.summary, &result, &file) {
        (Some(s), _, _) => s,
        (None, Some(r), Some(f)) => headline(r, f)?,
        _ => {
            return Err(Error::field(
                sel_path,
                "test",
                "neither `summary` nor a readable `result`",
            ));
        }
    };
    let (set_label, set_hash) = result
        .map(|r| (r.set_label, r.set_hash))
        .unwrap_or_default();
    Ok(TestResult {
        summary,
        selection,
        selection_set: sel.selection_set,
        file,
        trained_episodes: sel.test.trained_episodes,
        set_label,
        set_hash,
    })
}

fn newest_result(dir: &Path, notes: &mut Vec<Note>) -> Result<TestResult> {
    let eval = dir.join("eval");
    let entries = if eval.is_dir() {
        sorted_entries(&eval)?
    } else {
        Vec::new()
    };
    let mut best: Option<(ResultFile, PathBuf, Summary)> = None;
    let mut ties = Vec::new();
    for file in entries {
        if file.extension().is_none_or(|e| e != "json") || !file.is_file() {
            continue;
        }
        let text = match read_text(&file) {
            Ok(t) => t,
            Err(e) => {
                notes.push(Note {
                    path: file,
                    reason: e.to_string(),
                });
                continue;
            }
        };
        if is_episode_set(&text) {
            continue;
        }
        let parsed = serde_json::from_str::<ResultFile>(&text)
            .map_err(|e| Error::field(&file, "-", json_reason(&e)))
            .and_then(|r| headline(&r, &file).map(|s| (r, s)));
        let (r, s) = match parsed {
            Ok(x) => x,
            Err(e) => {
                notes.push(Note {
                    path: file,
                    reason: e.to_string(),
                });
                continue;
            }
        };
        if r.policy.is_some() {
            continue;
        }
        match &best {
            Some((b, _, _)) if b.trained_episodes > r.trained_episodes => {}
            Some((b, _, _)) if b.trained_episodes == r.trained_episodes => {
                // Files are visited in name order; the first of equals is kept.
                ties.push(file);
            }
            _ => {
                ties.clear();
                best = Some((r, file, s));
            }
        }
    }
    let Some((r, file, summary)) = best else {
        return Err(Error::field(
            &eval,
            "-",
            "no test result: no selection.json and no evaluation result in eval/",
        ));
    };
    for t in ties {
        notes.push(Note {
            path: t,
            reason: format!(
                "another result at {} episodes; {} is used (first by name)",
                r.trained_episodes,
                file.display()
            ),
        });
    }
    Ok(TestResult {
        summary,
        selection: SelectionLabel::Last,
        selection_set: String::new(),
        trained_episodes: r.trained_episodes,
        set_label: r.set_label,
        set_hash: r.set_hash,
        file: Some(file),
    })
}

/// The run's `train.jsonl`: lines that do not parse are noted and left out; a missing log is
/// noted.
fn read_log(dir: &Path, notes: &mut Vec<Note>) -> Vec<LogPoint> {
    let path = dir.join("train.jsonl");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            notes.push(Note {
                path,
                reason: format!("no learning curve: {e}"),
            });
            return Vec::new();
        }
    };
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<LogPoint>(line) {
            Ok(p) if p.success.is_finite() && p.reward.is_finite() => out.push(p),
            Ok(_) => notes.push(Note {
                path: path.clone(),
                reason: format!("line {}: not finite, left out", i + 1),
            }),
            Err(e) => notes.push(Note {
                path: path.clone(),
                reason: format!("line {}: not a training log line ({e}), left out", i + 1),
            }),
        }
    }
    out.sort_by_key(|p| p.episodes);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary_json(sr: f64) -> serde_json::Value {
        serde_json::json!({"metric": "actions",
            "all": {"episodes": 10, "success": sr, "spl": sr / 2.0},
            "long": {"episodes": 5, "success": sr / 2.0, "spl": sr / 4.0},
            "per_room": {}})
    }

    fn result_json(trained: u64, sr: f64) -> String {
        serde_json::json!({"trained_episodes": trained, "set_label": "eps", "set_hash": "abcd1234",
            "summary": summary_json(sr), "summary_metres": summary_json(sr), "results": []})
        .to_string()
    }

    fn write(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }

    #[test]
    fn runs_selection_and_fallback_and_skips() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        let cfg = "[model]\nkind = \"gcn\"\n[reward]\nkind = \"binary\"\n[train]\nseed = 2\n";
        // A run with two results: the newest is taken, labelled `last`; an episode set is no result.
        let a = root.join("sweep/a");
        write(&a.join("config.toml"), cfg);
        write(&a.join("eval/ep1.json"), &result_json(100, 0.2));
        write(&a.join("eval/ep2.json"), &result_json(200, 0.4));
        write(&a.join("eval/ep3.json"), &result_json(200, 0.9));
        write(
            &a.join("eval/episodes-x.json"),
            r#"{"format": "objnav-episodes", "episodes": []}"#,
        );
        write(
            &a.join("train.jsonl"),
            "{\"episodes\": 20, \"success\": 0.5, \"reward\": 1}\n{\"episodes\": 10, \"success\": 0.1, \"reward\": 0}\nnot json\n",
        );
        // A run with selection.json pointing at the older result.
        let b = root.join("sweep/b");
        write(&b.join("config.toml"), cfg);
        write(&b.join("eval/ep1.json"), &result_json(100, 0.2));
        write(&b.join("eval/ep2.json"), &result_json(200, 0.4));
        write(
            &b.join("selection.json"),
            r#"{"select": "val", "selection_set": "v", "chosen": "ep-1", "test": {"result": "eval/ep1.json", "trained_episodes": 100}}"#,
        );
        // Broken runs.
        write(&root.join("sweep/c/config.toml"), cfg);
        write(&root.join("sweep/d/config.toml"), "[model\n");
        write(&root.join("sweep/e/config.toml"), "[model]\nkind = 3\n");
        let f = root.join("sweep/f");
        write(&f.join("config.toml"), cfg);
        write(
            &f.join("selection.json"),
            r#"{"select": "best", "test": {}}"#,
        );
        // Baselines.
        write(
            &root.join("baselines/random.json"),
            &result_json(0, 0.1).replace(
                "\"trained_episodes\"",
                "\"policy\": \"random\", \"trained_episodes\"",
            ),
        );
        write(&root.join("baselines/model.json"), &result_json(0, 0.1));
        let found = discover(&[root.to_owned(), root.join("missing")]);
        assert_eq!(found.runs.len(), 2);
        let (ra, rb) = (&found.runs[0], &found.runs[1]);
        assert_eq!(ra.test.selection, SelectionLabel::Last);
        assert!((ra.test.summary.all.success - 0.4).abs() < 1e-12);
        assert_eq!(ra.seed(), Some(2));
        assert_eq!(
            ra.log.iter().map(|p| p.episodes).collect::<Vec<_>>(),
            [10, 20]
        );
        assert_eq!(rb.test.selection, SelectionLabel::Val);
        assert!((rb.test.summary.all.success - 0.2).abs() < 1e-12);
        assert_eq!(rb.test.set_hash, "abcd1234");
        assert_eq!(found.baselines.len(), 1);
        assert_eq!(found.baselines[0].policy, "random");
        let why = |end: &str| {
            found
                .skipped
                .iter()
                .find(|s| s.path.ends_with(end))
                .map(|s| s.reason.clone())
                .unwrap_or_default()
        };
        assert!(
            why("sweep/c").contains("no test result"),
            "{:?}",
            found.skipped
        );
        assert!(
            why("sweep/d").contains("config.toml"),
            "{:?}",
            found.skipped
        );
        assert!(why("sweep/e").contains("model.kind"), "{:?}", found.skipped);
        assert!(why("sweep/f").contains("select"), "{:?}", found.skipped);
        assert!(why("model.json").contains("policy"), "{:?}", found.skipped);
        assert!(why("missing").contains("not a folder"));
        assert!(found.notes.iter().any(|n| n.reason.contains("line 3")));
        assert!(
            found
                .notes
                .iter()
                .any(|n| n.path.ends_with("a/eval/ep3.json")
                    && n.reason.contains("another result at 200")),
            "{:?}",
            found.notes
        );
        assert!(
            found
                .notes
                .iter()
                .any(|n| n.path.ends_with("b/train.jsonl"))
        );
    }
}

//! A finished run's small record: what a study keeps in git so that `objnav report` can
//! regenerate its tables and curves on any clone, and a sweep continued on another machine
//! never trains a recorded run again.
//!
//! A record is a folder with the run's `config.toml`, `manifest.json`, `train.jsonl` and, once
//! the run was evaluated, its `selection.json` and the test result that file names, with every
//! episode's trajectory left out (the per-episode results stay). Checkpoints and the
//! validation scores' result files are left out: `selection.json` holds each candidate's
//! scores. A record of a compact run is a few hundred KB at most (docs/EXPERIMENTS.md,
//! "Records").
//!
//! [`write()`] copies the files into the record folder, each atomically, `selection.json` last;
//! [`is_done`] says whether a record holds the planned run, trained to its planned episodes
//! (and evaluated, when the sweep evaluates).
//!
//! ```no_run
//! # fn main() -> trainer::Result<()> {
//! use std::path::Path;
//! let run = Path::new("runs/compact-text/model.kind=gcn,reward.kind=binary,train.seed=1");
//! let record = Path::new("results/compact-text/model.kind=gcn,reward.kind=binary,train.seed=1");
//! let written = trainer::record::write(run, record)?;
//! println!("{} files, {} bytes", written.files.len(), written.bytes);
//! # Ok(()) }
//! ```

use std::path::{Path, PathBuf};

use crate::config::RunConfig;
use crate::io::write_atomic;
use crate::manifest::Manifest;
use crate::select::{SELECTION_FILE, Selection};
use crate::{Error, Result};

/// The files copied as they are, in the order written (`selection.json` comes after them).
pub const COPIED: [&str; 3] = ["config.toml", "manifest.json", "train.jsonl"];

/// What [`write()`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// The files written, relative to the record folder, in order.
    pub files: Vec<PathBuf>,
    /// Their size in bytes.
    pub bytes: u64,
}

/// Copies the record of the run in `run` into `record` (created if missing), replacing the
/// files an earlier record had. `train.jsonl` and `selection.json` are optional (a run
/// stopped before its first log line; a run not evaluated); `config.toml` and
/// `manifest.json` are required.
///
/// # Errors
/// [`Error::NotARun`] for a folder without `config.toml`; [`Error::Io`] naming the file that
/// could not be read or written; [`Error::Checkpoint`] for a `selection.json` or test result
/// that is not valid JSON.
pub fn write(run: &Path, record: &Path) -> Result<Written> {
    if !run.join("config.toml").is_file() {
        return Err(Error::NotARun(run.to_owned()));
    }
    std::fs::create_dir_all(record).map_err(Error::io(record))?;
    let mut written = Written {
        files: Vec::new(),
        bytes: 0,
    };
    let mut put = |rel: &Path, bytes: &[u8]| -> Result<()> {
        let to = record.join(rel);
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent).map_err(Error::io(parent))?;
        }
        write_atomic(&to, bytes)?;
        written.files.push(rel.to_owned());
        written.bytes += bytes.len() as u64;
        Ok(())
    };
    for name in COPIED {
        let from = run.join(name);
        match std::fs::read(&from) {
            Ok(bytes) => put(Path::new(name), &bytes)?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && name == "train.jsonl" => {}
            Err(e) => return Err(Error::io(&from)(e)),
        }
    }
    if let Some(selection) = Selection::load(run)? {
        let rel = &selection.test.result;
        let from = run.join(rel);
        let text = std::fs::read_to_string(&from).map_err(Error::io(&from))?;
        put(rel, &without_trajectories(&text, &from)?)?;
        let from = run.join(SELECTION_FILE);
        let bytes = std::fs::read(&from).map_err(Error::io(&from))?;
        put(Path::new(SELECTION_FILE), &bytes)?;
    }
    Ok(written)
}

/// A result file's JSON with the `trajectory` of every entry of `results` removed.
fn without_trajectories(text: &str, path: &Path) -> Result<Vec<u8>> {
    let bad = |e: serde_json::Error| Error::Checkpoint(format!("{}: {e}", path.display()));
    let mut value: serde_json::Value = serde_json::from_str(text).map_err(bad)?;
    if let Some(results) = value
        .get_mut("results")
        .and_then(serde_json::Value::as_array_mut)
    {
        for r in results {
            if let Some(o) = r.as_object_mut() {
                o.remove("trajectory");
            }
        }
    }
    let mut bytes = serde_json::to_vec_pretty(&value).map_err(bad)?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// Whether the record in `record` holds the run `planned` describes (the same configuration
/// but for what a resume may change, [`crate::sweep::same_run`]), trained to its planned
/// episodes, and, when `evaluated` is asked, with a selection that saw the final checkpoint.
/// A folder without a record is not done; a record of another configuration is an error, so
/// that a changed sweep file never passes an old result off as its own.
///
/// # Errors
/// [`Error::Config`] for a record of another configuration; the errors of reading its
/// `config.toml`, `manifest.json` or `selection.json`.
pub fn is_done(record: &Path, planned: &RunConfig, evaluated: bool) -> Result<bool> {
    if !record.join("config.toml").is_file() {
        return Ok(false);
    }
    let saved = RunConfig::load_run(record)?;
    if !crate::sweep::same_run(&saved, planned) {
        return Err(Error::Config(format!(
            "{}: records a run of another configuration than the sweep plans for it; move \
             the folder away or restore the sweep file",
            record.display()
        )));
    }
    let episodes = planned.train.episodes;
    let trained = Manifest::load(record)?
        .and_then(|m| m.sessions.last().and_then(|s| s.episodes_to))
        .unwrap_or(0);
    if trained < episodes {
        return Ok(false);
    }
    if !evaluated {
        return Ok(true);
    }
    Ok(Selection::load(record)?.is_some_and(|s| s.saw(episodes)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectories_are_removed_and_the_rest_kept() {
        let text = r#"{"summary": 1, "results": [{"scene": "a", "trajectory": {"steps": []}},
            {"scene": "b"}]}"#;
        let out = without_trajectories(text, Path::new("x.json")).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(
            v,
            serde_json::json!({"summary": 1, "results": [{"scene": "a"}, {"scene": "b"}]})
        );
        let err = without_trajectories("{", Path::new("x.json")).unwrap_err();
        assert!(err.to_string().contains("x.json"), "{err}");
    }

    #[test]
    fn a_folder_without_config_is_not_a_run_and_not_a_record() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            write(dir.path(), &dir.path().join("rec")),
            Err(Error::NotARun(_))
        ));
        let cfg = RunConfig::default();
        assert!(!is_done(&dir.path().join("rec"), &cfg, false).unwrap());
    }

    #[test]
    fn a_record_is_done_when_its_manifest_reached_the_planned_episodes() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        std::fs::create_dir_all(&run).unwrap();
        let mut cfg = RunConfig::default();
        cfg.train.episodes = 100;
        std::fs::write(run.join("config.toml"), cfg.to_toml()).unwrap();
        let mut manifest = Manifest::default();
        manifest.sessions.push(crate::manifest::Session {
            episodes_to: Some(60),
            ..crate::manifest::Session::default()
        });
        manifest.save(&run).unwrap();
        let rec = dir.path().join("rec");
        let w = write(&run, &rec).unwrap();
        assert_eq!(
            w.files,
            [PathBuf::from("config.toml"), PathBuf::from("manifest.json")]
        );
        assert!(!is_done(&rec, &cfg, false).unwrap(), "60 of 100 episodes");
        manifest.sessions[0].episodes_to = Some(100);
        manifest.save(&run).unwrap();
        write(&run, &rec).unwrap();
        assert!(is_done(&rec, &cfg, false).unwrap());
        assert!(!is_done(&rec, &cfg, true).unwrap(), "no selection yet");
        // What a resume may change does not matter; the seed does.
        let mut longer_log = cfg.clone();
        longer_log.train.log_every = 7;
        assert!(is_done(&rec, &longer_log, false).unwrap());
        let mut other = cfg.clone();
        other.train.seed = 9;
        let err = is_done(&rec, &other, false).unwrap_err();
        assert!(err.to_string().contains("another configuration"), "{err}");
    }
}

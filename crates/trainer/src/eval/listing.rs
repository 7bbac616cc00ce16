//! What a run folder holds (`objnav eval --list`): its checkpoints and evaluation results.

use super::*;

/// What a run folder holds: its checkpoints and its evaluation results ([`list_run`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RunListing {
    /// The run folder.
    pub run: PathBuf,
    /// Its checkpoints, oldest first.
    pub checkpoints: Vec<CheckpointEntry>,
    /// Its evaluation results, by file name.
    pub results: Vec<ResultEntry>,
    /// Files under `checkpoints/` or `eval/` that could not be read, with the reason.
    pub unreadable: Vec<(PathBuf, String)>,
}

/// One checkpoint of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointEntry {
    /// Its folder name, `ep-000008003`.
    pub name: String,
    /// Its counters.
    pub state: TrainState,
    /// Whether `latest.json` names it.
    pub latest: bool,
}

/// One evaluation result of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultEntry {
    /// The result file.
    pub file: PathBuf,
    /// Episodes trained at the checkpoint evaluated.
    pub trained_episodes: u64,
    /// The episode set's short label (its file stem; for files of older versions, the stem of
    /// the recorded episode set).
    pub set_label: String,
    /// The episode set's [`set_hash`] (empty for files of older versions).
    pub set_hash: String,
    /// The policy mode ([`EvalReport::mode`]).
    pub mode: String,
    /// The headline scores ([`EvalReport::headline`]).
    pub summary: Summary,
}

/// Lists the checkpoints and evaluation results of run folder `run` (episode sets saved in
/// `eval/` are skipped; files that are neither are listed as unreadable).
///
/// # Errors
/// [`Error::NotARun`] when `run` has no `config.toml`; [`Error::Io`] when a folder cannot be
/// listed.
pub fn list_run(run: &Path) -> Result<RunListing> {
    if !run.join("config.toml").is_file() {
        return Err(Error::NotARun(run.to_owned()));
    }
    let mut listing = RunListing {
        run: run.to_owned(),
        checkpoints: Vec::new(),
        results: Vec::new(),
        unreadable: Vec::new(),
    };
    let latest = checkpoint::latest(run).ok().flatten().map(|f| f.dir);
    for dir in sorted_entries(&run.join("checkpoints"))? {
        let name = dir
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        if !dir.is_dir() || name.starts_with('.') {
            continue;
        }
        let path = dir.join("state.json");
        let state = std::fs::read_to_string(&path)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str::<TrainState>(&t).map_err(|e| e.to_string()));
        match state {
            Ok(state) => listing.checkpoints.push(CheckpointEntry {
                latest: latest.as_deref() == Some(dir.as_path()),
                name,
                state,
            }),
            Err(e) => listing.unreadable.push((path, e)),
        }
    }
    listing
        .checkpoints
        .sort_by(|a, b| (a.state.episodes, &a.name).cmp(&(b.state.episodes, &b.name)));
    for file in sorted_entries(&run.join("eval"))? {
        if file.extension().is_none_or(|e| e != "json") || !file.is_file() {
            continue;
        }
        let text = match std::fs::read_to_string(&file) {
            Ok(t) => t,
            Err(e) => {
                listing.unreadable.push((file, e.to_string()));
                continue;
            }
        };
        match serde_json::from_str::<EvalReport>(&text) {
            Ok(r) => {
                let set_label = if r.set_label.is_empty() {
                    Path::new(r.episodes.trim_end_matches(')'))
                        .file_stem()
                        .map_or_else(String::new, |s| s.to_string_lossy().into_owned())
                } else {
                    r.set_label.clone()
                };
                listing.results.push(ResultEntry {
                    trained_episodes: r.trained_episodes,
                    set_label,
                    set_hash: r.set_hash.clone(),
                    mode: r.mode(),
                    summary: r.headline().clone(),
                    file,
                });
            }
            Err(e) => {
                if EpisodeSet::load(&file).is_err() {
                    listing.unreadable.push((file, e.to_string()));
                }
            }
        }
    }
    Ok(listing)
}

/// The entries of `dir` sorted by name; none when it does not exist.
fn sorted_entries(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(dir)(e)),
    };
    let mut paths = entries
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<Vec<_>>>()
        .map_err(Error::io(dir))?;
    paths.sort();
    Ok(paths)
}

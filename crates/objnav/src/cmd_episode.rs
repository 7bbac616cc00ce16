//! `objnav episode RUN --episode K --png OUT.png [--result FILE]`: draws one episode of an
//! evaluation result from above (path, heading arrows, start, target instances, the parents
//! that paid partial rewards) with a strip chart of its reward terms per step. The result file
//! holds the trajectory (`EpisodeResult::trajectory`), so nothing is played again.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use scene_core::SceneId;
use trainer::eval::EvalReport;

use crate::data::Data;

/// Arguments of `objnav episode`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The run folder whose evaluation to draw (its `eval/` folder holds the result files).
    run: PathBuf,
    /// The episode's index in the result file (0-based, the order of the episode file).
    #[arg(long)]
    episode: usize,
    /// Where to write the PNG.
    #[arg(long)]
    png: PathBuf,
    /// The result file (default: the newest evaluation result in RUN/eval/).
    #[arg(long)]
    result: Option<PathBuf>,
}

/// Runs `objnav episode`.
pub(crate) fn run(args: Args, data: &Data) -> anyhow::Result<()> {
    let file = match &args.result {
        Some(f) => f.clone(),
        None => newest_result(&args.run)?,
    };
    let text = std::fs::read_to_string(&file)
        .with_context(|| format!("cannot read {}", file.display()))?;
    let report: EvalReport = serde_json::from_str(&text)
        .with_context(|| format!("{} is not an evaluation result", file.display()))?;
    let n = report.results.len();
    let result = report.results.get(args.episode).with_context(|| {
        if n == 0 {
            format!("{} holds no episodes", file.display())
        } else {
            format!(
                "episode {} is out of range: {} holds {n} episodes (0..={})",
                args.episode,
                file.display(),
                n - 1
            )
        }
    })?;
    let id: SceneId = result
        .scene
        .parse()
        .with_context(|| format!("`{}` is not an iTHOR scene name", result.scene))?;
    let scene = data
        .get()?
        .load_scene(id)
        .with_context(|| format!("cannot load {id}"))?;
    let source = file.file_name().map_or_else(
        || file.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    );
    let img = crate::map::draw_episode(&scene, result, args.episode, &source)?;
    perception::png::save_png(&img, &args.png)
        .with_context(|| format!("cannot write {}", args.png.display()))?;
    writeln!(
        std::io::stdout().lock(),
        "wrote {} (episode {} of {})",
        args.png.display(),
        args.episode,
        file.display()
    )?;
    Ok(())
}

/// The most recently written evaluation result in `run/eval/` (generated episode sets, named
/// `episodes-….json`, are not results).
fn newest_result(run: &Path) -> anyhow::Result<PathBuf> {
    let dir = run.join("eval");
    let entries = std::fs::read_dir(&dir).with_context(|| {
        format!(
            "{}: no evaluation results (run `objnav eval {}` first)",
            dir.display(),
            run.display()
        )
    })?;
    let mut best: Option<(std::time::SystemTime, PathBuf)> = None;
    for e in entries {
        let e = e.with_context(|| format!("cannot list {}", dir.display()))?;
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.ends_with(".json") || name.starts_with("episodes-") {
            continue;
        }
        let modified = e
            .metadata()
            .and_then(|m| m.modified())
            .with_context(|| format!("cannot read {}", path.display()))?;
        if best
            .as_ref()
            .is_none_or(|(t, p)| (modified, &path) > (*t, p))
        {
            best = Some((modified, path));
        }
    }
    best.map(|(_, p)| p).with_context(|| {
        format!(
            "{} holds no evaluation results (run `objnav eval {}` first)",
            dir.display(),
            run.display()
        )
    })
}

//! Asynchronous advantage actor-critic (A3C) training, as the reference runs it (docs/PROTOCOL.md §3),
//! with lockstep environments per worker as an option.
//!
//! N worker threads each hold their own environments and a local copy of the model, forked from
//! the shared one before every rollout (`fork` gives the copy its own autodiff graph and keeps
//! the parameter ids). A worker acts with an inference copy, re-runs the rollout once with the
//! autodiff graph, computes the A3C loss, clips the global gradient norm and applies the
//! gradients to the shared model through one mutex-guarded Adam (AMSGrad). The main thread
//! gathers episode and update records, reports progress, writes the JSONL log and the
//! checkpoints.
//!
//! - `worker`: one worker's loop over its lockstep [`nav_env::VecEnv`];
//! - `monitor`: the log ([`LogLine`]), progress and periodic checkpoints.

mod monitor;
#[cfg(test)]
mod tests;
mod worker;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use agents::burn::optim::ModuleOptimizer;
use agents::burn::prelude::*;
use agents::{AnyModel, Encoder, Priors};
use nav_env::SceneSet;
use nav_env::metrics::EpisodeResult;
use reward_shaping::{AnyReward, RewardTerms};
use scene_core::{DataDir, Progress};
use serde::{Deserialize, Serialize};

use crate::checkpoint::{self, Carried, TrainState};
use crate::config::RunConfig;
use crate::io::{read_if_exists, write_atomic};
use crate::manifest::{MANIFEST_FILE, Manifest, Provenance, SessionStart};
use crate::setup::{load_scenes, reward_for};
use crate::{Error, Result};

/// What a finished training run reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Episodes trained in all (this run and earlier runs it resumed).
    pub episodes: u64,
    /// Environment steps in all.
    pub frames: u64,
    /// Gradient updates in all.
    pub updates: u64,
    /// Wall-clock seconds of this invocation.
    pub seconds: f64,
    /// Seconds spent in the training loop itself (without loading and preparing scenes).
    pub train_seconds: f64,
    /// Environment steps per second of this invocation.
    pub steps_per_second: f64,
    /// Success rate over the last logging window.
    pub recent_success: f64,
    /// The final checkpoint.
    pub checkpoint: PathBuf,
}

/// The training log's file name in a run folder.
const LOG_FILE: &str = "train.jsonl";

pub use monitor::{LogLine, TermMeans};

pub(crate) enum Event {
    Episode(Box<EpisodeResult>, RewardTerms),
    Update {
        loss: [f32; 4],
        steps: usize,
        grad_norm: f32,
        /// Largest difference between a value of the acting pass and the same value of the
        /// batched re-forward (zero up to rounding when the re-forward starts from the right
        /// state, resets the right rows and reuses the acting pass's dropout masks).
        value_gap: f32,
    },
}

pub(crate) struct Shared {
    pub(crate) model: AnyModel,
    pub(crate) opt: ModuleOptimizer,
    pub(crate) updates: u64,
    /// The workers' visited lists as of each one's last update, saved with the checkpoints.
    pub(crate) carried: Carried,
}

pub(crate) struct Counters {
    /// Episodes finished.
    pub(crate) episodes: AtomicU64,
    /// Environment steps.
    pub(crate) frames: AtomicU64,
    pub(crate) stop: AtomicBool,
}

/// Everything a worker reads.
pub(crate) struct Ctx<'a> {
    pub(crate) cfg: &'a RunConfig,
    pub(crate) scenes: &'a SceneSet,
    pub(crate) reward: &'a AnyReward,
    pub(crate) encoder: &'a Encoder,
    pub(crate) device: Device,
    pub(crate) total: u64,
    /// How often the run was resumed, this invocation included (moves the workers' seeds).
    pub(crate) resumes: u64,
}

/// Trains a model as `cfg` says, writing the run into `out`: `config.toml` (resolved),
/// `manifest.json`, `train.jsonl`, `checkpoints/`.
///
/// The manifest records this process's command line and a digest of the data folder's file
/// list; [`train_with`] takes them from the caller.
///
/// # Errors
/// Configuration, data, preparation and I/O errors; [`Error::Config`] when `out` is not empty
/// (a run with a checkpoint: use [`resume`]; any other content: see [`Existing`]); [`Error::Diverged`] when a loss is not finite (the last good checkpoint stays
/// in place).
pub fn train(
    cfg: &RunConfig,
    data: &DataDir,
    out: &Path,
    progress: &dyn Progress,
) -> Result<TrainReport> {
    train_with(
        cfg,
        data,
        out,
        &Provenance::default(),
        Existing::Refuse,
        progress,
    )
}

/// What a fresh run does with a run folder that is not empty.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Existing {
    /// Refuses to start ([`Error::Config`] naming what the folder holds): nothing is lost.
    #[default]
    Refuse,
    /// Empties the folder first (`objnav train --overwrite`), when it is a run folder (holds
    /// a `config.toml`); any other non-empty folder is still refused.
    Overwrite,
}

/// [`train`], with the data's identifier and the command line for the run manifest
/// ([`crate::manifest`]) given by the caller, and what to do with a non-empty `out`.
///
/// # Errors
/// As [`train`]; with [`Existing::Refuse`], [`Error::Config`] when `out` holds anything
/// (a run with a checkpoint, a log of a run killed before its first checkpoint, other files).
pub fn train_with(
    cfg: &RunConfig,
    data: &DataDir,
    out: &Path,
    provenance: &Provenance,
    existing: Existing,
    progress: &dyn Progress,
) -> Result<TrainReport> {
    cfg.validate()?;
    if existing == Existing::Refuse && checkpoint::latest(out)?.is_some() {
        return Err(Error::Config(format!(
            "{} already holds a run; resume it (objnav train --resume --out {0}), start it \
             over (--overwrite: its checkpoints and log are deleted) or choose another --out",
            out.display()
        )));
    }
    run(
        cfg.clone(),
        Start::Fresh(existing),
        data,
        out,
        provenance,
        progress,
    )
}

/// How a session of a run starts.
enum Start {
    Fresh(Existing),
    Resume(checkpoint::Found),
}

/// Makes `out` ready for a fresh run under its lock: an empty folder is fine; a non-empty one
/// is refused, or emptied under [`Existing::Overwrite`] when it is a run folder.
fn clear_for_fresh_run(out: &Path, existing: Existing) -> Result<()> {
    let mut held: Vec<String> = std::fs::read_dir(out)
        .map_err(Error::io(out))?
        .filter_map(std::result::Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name != crate::lock::LOCK_FILE)
        .collect();
    if held.is_empty() {
        return Ok(());
    }
    held.sort();
    let listed = held.iter().take(6).cloned().collect::<Vec<_>>().join(", ");
    let more = if held.len() > 6 { ", …" } else { "" };
    let is_run = out.join("config.toml").is_file();
    match existing {
        Existing::Refuse => Err(Error::Config(format!(
            "{} is not empty (holds {listed}{more}); {}",
            out.display(),
            if is_run {
                "it holds a run without a checkpoint: start it over with --overwrite (its \
                 files are deleted) or choose another --out"
            } else {
                "choose another --out"
            }
        ))),
        Existing::Overwrite if !is_run => Err(Error::Config(format!(
            "{} is not a run folder (no config.toml) and not empty (holds {listed}{more}); \
             --overwrite empties only run folders: choose another --out",
            out.display()
        ))),
        Existing::Overwrite => {
            for name in held {
                let path = out.join(&name);
                let removed = if path.is_dir() && !path.is_symlink() {
                    std::fs::remove_dir_all(&path)
                } else {
                    std::fs::remove_file(&path)
                };
                removed.map_err(Error::io(&path))?;
            }
            Ok(())
        }
    }
}

/// Continues the run in `out` from its last checkpoint, with its saved configuration; a
/// larger `episodes` raises the run's total.
///
/// # Errors
/// [`Error::NotARun`] when `out` holds no run, [`Error::Checkpoint`] when it has no
/// checkpoint; otherwise as [`train`].
pub fn resume(
    data: &DataDir,
    out: &Path,
    episodes: Option<u64>,
    progress: &dyn Progress,
) -> Result<TrainReport> {
    resume_with(
        data,
        out,
        &ResumeOverrides {
            episodes,
            ..ResumeOverrides::default()
        },
        progress,
    )
}

/// What a resumed run may change in its saved configuration; everything else (model,
/// reward, scenes, A3C settings) stays as the run was started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ResumeOverrides {
    /// Raises the run's total of training episodes (a smaller value is ignored).
    pub episodes: Option<u64>,
    /// `train.log_every`.
    pub log_every: Option<u64>,
    /// `train.checkpoint_every`.
    pub checkpoint_every: Option<u64>,
    /// `train.progress`.
    pub progress: Option<bool>,
}

/// [`resume`] with overrides of the saved configuration's bookkeeping settings.
///
/// # Errors
/// As [`resume`]; [`Error::Config`] when an override is invalid.
pub fn resume_with(
    data: &DataDir,
    out: &Path,
    o: &ResumeOverrides,
    progress: &dyn Progress,
) -> Result<TrainReport> {
    resume_with_provenance(data, out, o, &Provenance::default(), progress)
}

/// [`resume_with`], with the data's identifier and the command line for the run manifest
/// given by the caller; the session is appended to the run's `manifest.json`.
///
/// # Errors
/// As [`resume_with`].
pub fn resume_with_provenance(
    data: &DataDir,
    out: &Path,
    o: &ResumeOverrides,
    provenance: &Provenance,
    progress: &dyn Progress,
) -> Result<TrainReport> {
    let mut cfg = RunConfig::load_run(out)?;
    if let Some(n) = o.episodes {
        cfg.train.episodes = cfg.train.episodes.max(n);
    }
    if let Some(n) = o.log_every {
        cfg.train.log_every = n;
    }
    if let Some(n) = o.checkpoint_every {
        cfg.train.checkpoint_every = n;
    }
    if let Some(p) = o.progress {
        cfg.train.progress = p;
    }
    cfg.validate()?;
    let state = checkpoint::latest(out)?.ok_or_else(|| {
        Error::Checkpoint(format!(
            "{}: no checkpoint to resume from (the run was stopped before its first one; start it over with objnav train --overwrite)",
            out.display()
        ))
    })?;
    run(cfg, Start::Resume(state), data, out, provenance, progress)
}

/// The seed of worker `rank`'s streams (episodes, dropout, actions): `seed + rank` as the
/// reference, moved by a large offset per resume so that a resumed run draws fresh episodes
/// rather than replaying its first ones.
pub(crate) fn worker_seed(seed: u64, rank: usize, resumes: u64) -> u64 {
    seed.wrapping_add(rank as u64)
        .wrapping_add(resumes.wrapping_mul(1_000_003))
}

/// Keeps the lines of a run's log up to the checkpoint a resume starts from (a killed run may
/// have logged past it, and its last line may be cut short), so the log reads as one run.
fn trim_log(path: &Path, episodes: u64) -> Result<()> {
    let Some(text) = read_if_exists(path)? else {
        return Ok(());
    };
    let mut kept = String::with_capacity(text.len());
    for line in text.lines() {
        let ok = serde_json::from_str::<serde_json::Value>(line)
            .ok()
            .and_then(|v| v.get("episodes").and_then(serde_json::Value::as_u64))
            .is_some_and(|e| e <= episodes);
        if ok {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    if kept.len() != text.len() {
        write_atomic(path, kept.as_bytes())?;
    }
    Ok(())
}

/// The run's manifest at the start of a session: the saved one for a resume (a manifest that
/// cannot be read is set aside as `manifest.json.unreadable`), a new one for a fresh run.
fn open_manifest(out: &Path, resume: bool) -> Result<Manifest> {
    if !resume {
        return Ok(Manifest::default());
    }
    match Manifest::load(out) {
        Ok(m) => Ok(m.unwrap_or_default()),
        Err(Error::Config(_)) => {
            let path = out.join(MANIFEST_FILE);
            let aside = out.join(format!("{MANIFEST_FILE}.unreadable"));
            std::fs::rename(&path, &aside).map_err(Error::io(&path))?;
            Ok(Manifest::default())
        }
        Err(e) => Err(e),
    }
}

/// One session of a run: opens it in the manifest, trains, and closes it (with the error that
/// stopped it, if any). A killed process leaves the session open.
fn run(
    cfg: RunConfig,
    start: Start,
    data: &DataDir,
    out: &Path,
    provenance: &Provenance,
    progress_to: &dyn Progress,
) -> Result<TrainReport> {
    let started = Instant::now();
    let (state, existing) = match start {
        Start::Fresh(existing) => (None, Some(existing)),
        Start::Resume(found) => (Some(found), None),
    };
    let resume = state.is_some();
    // Opened before anything is written, so a missing backend leaves no run folder behind.
    let device = provenance.compute.device()?;
    // One owner per run folder, before anything is written (crate::lock); held to the end.
    let _lock = crate::lock::RunLock::acquire(out, &provenance.command_line())?;
    // What killed sessions of this run left half-written (the owner's lock makes them stale).
    for dir in [out.to_owned(), out.join("checkpoints")] {
        scene_core::temp::remove_stale(&dir, "").map_err(Error::io(&dir))?;
    }
    if let Some(existing) = existing {
        clear_for_fresh_run(out, existing)?;
    }
    if let Some(s) = &state {
        // Another process may have checkpointed between the caller's look and the lock.
        let now = checkpoint::latest(out)?.map(|f| f.state.episodes);
        if now != Some(s.state.episodes) {
            return Err(Error::Checkpoint(format!(
                "{}: the latest checkpoint changed while the resume started (another process \
                 trained it meanwhile); resume again",
                out.display()
            )));
        }
    }
    write_atomic(&out.join("config.toml"), cfg.to_toml().as_bytes())?;
    let from = state.as_ref().map_or(0, |s| s.state.episodes);
    // As `run_session` counts them: this invocation's resume included.
    let resumes = state.as_ref().map_or(0, |s| s.state.resumes) + u64::from(resume);
    let mut manifest = open_manifest(out, resume)?;
    manifest.begin(SessionStart {
        cfg: &cfg,
        data_root: data.root(),
        provenance,
        worker_seeds: (0..cfg.workers())
            .map(|rank| worker_seed(cfg.train.seed, rank, resumes))
            .collect(),
        episodes_from: from,
        resumed: resume,
    });
    manifest.save(out)?;
    let outcome = run_session(cfg, state, data, out, device, started, progress_to);
    let (to, error) = match &outcome {
        Ok(r) => (r.episodes, None),
        Err(e) => {
            let to = checkpoint::latest(out)
                .ok()
                .flatten()
                .map_or(from, |f| f.state.episodes);
            (to, Some(e.to_string()))
        }
    };
    manifest.end(started.elapsed().as_secs_f64(), to, error);
    let saved = manifest.save(out);
    let report = outcome?;
    saved?;
    Ok(report)
}

fn run_session(
    cfg: RunConfig,
    state: Option<checkpoint::Found>,
    data: &DataDir,
    out: &Path,
    device: Device,
    started: Instant,
    progress_to: &dyn Progress,
) -> Result<TrainReport> {
    let resume = state.is_some();
    let priors = Arc::new(Priors::load(data)?);
    let reward = reward_for(&cfg, data)?;
    let scenes = load_scenes(&cfg, data, &cfg.scenes.train_scenes(), progress_to)?;
    let device = device.autodiff();
    let checkpoint::Loaded {
        model,
        opt,
        state: mut progress,
        carried,
    } = match &state {
        Some(s) => checkpoint::load(s, &device, &cfg)?,
        None => checkpoint::Loaded {
            model: cfg.model_config().init(&priors, &device)?,
            opt: adam_for(&cfg),
            state: TrainState::default(),
            carried: Carried::default(),
        },
    };
    let log_path = out.join(LOG_FILE);
    // A fresh run starts in an empty folder (`clear_for_fresh_run`), so only a resume has a log.
    if let Some(s) = &state {
        trim_log(&log_path, s.state.episodes)?;
    }
    let encoder = Encoder::for_config(priors.clone(), &model.config());
    let shared = Mutex::new(Shared {
        model,
        opt,
        updates: progress.updates,
        carried,
    });
    let counters = Counters {
        episodes: AtomicU64::new(progress.episodes),
        frames: AtomicU64::new(progress.frames),
        stop: AtomicBool::new(false),
    };
    // Counted before the streams are seeded, so the first resume already draws fresh ones.
    progress.resumes += u64::from(resume);
    let ctx = Ctx {
        cfg: &cfg,
        scenes: &scenes,
        reward: &reward,
        encoder: &encoder,
        device,
        total: cfg.train.episodes,
        resumes: progress.resumes,
    };
    let loop_started = Instant::now();
    let start_frames = progress.frames;
    let outcome = spawn_and_monitor(
        &ctx,
        &shared,
        &counters,
        out,
        &mut progress,
        started,
        progress_to,
    );
    outcome?;
    let train_seconds = loop_started.elapsed().as_secs_f64();
    // Final checkpoint.
    progress.episodes = counters.episodes.load(Ordering::SeqCst);
    progress.frames = counters.frames.load(Ordering::SeqCst);
    let ckpt = {
        let g = shared
            .lock()
            .expect("no worker panicked while holding the lock");
        progress.updates = g.updates;
        checkpoint::save_keeping(
            out,
            &g.model,
            &g.opt,
            &progress,
            &g.carried,
            cfg.train.keep_checkpoints,
        )?
    };
    let seconds = started.elapsed().as_secs_f64();
    Ok(TrainReport {
        episodes: progress.episodes,
        frames: progress.frames,
        updates: progress.updates,
        seconds,
        train_seconds,
        steps_per_second: (progress.frames - start_frames) as f64 / train_seconds.max(1e-9),
        recent_success: progress.recent_success,
        checkpoint: ckpt,
    })
}

/// Runs the workers on scoped threads and the monitor on this one until every worker stopped;
/// the first error of any of them is the run's.
fn spawn_and_monitor(
    ctx: &Ctx<'_>,
    shared: &Mutex<Shared>,
    counters: &Counters,
    out: &Path,
    progress: &mut TrainState,
    started: Instant,
    progress_to: &dyn Progress,
) -> Result<()> {
    let (tx, rx) = mpsc::channel();
    std::thread::scope(|scope| {
        let mut handles = Vec::new();
        for rank in 0..ctx.cfg.workers() {
            let tx = tx.clone();
            handles.push(scope.spawn(move || {
                let r = worker::worker(rank, ctx, shared, counters, &tx);
                if r.is_err() {
                    counters.stop.store(true, Ordering::SeqCst);
                }
                r
            }));
        }
        drop(tx);
        let monitored = monitor::monitor(
            ctx,
            shared,
            counters,
            rx,
            out,
            progress,
            started,
            progress_to,
        );
        if monitored.is_err() {
            // The log or a checkpoint could not be written: stop the workers rather than
            // train on without them.
            counters.stop.store(true, Ordering::SeqCst);
        }
        let mut first_err = monitored.err();
        for h in handles {
            let r = h
                .join()
                .unwrap_or_else(|_| Err(Error::Worker("a worker panicked".into())));
            if let Err(e) = r {
                first_err.get_or_insert(e);
            }
        }
        match first_err {
            Some(e) => Err(e),
            None => Ok(()),
        }
    })
}

/// The shared optimiser: Adam with the run's settings (AMSGrad, ε = 1e-3 by default).
pub(crate) fn adam_for(cfg: &RunConfig) -> ModuleOptimizer {
    let a = &cfg.a3c;
    crate::optim::adam(
        a.beta1,
        a.beta2,
        a.adam_eps,
        a.amsgrad,
        a.adam_eps_placement,
    )
}

pub(crate) fn scalar(t: &Tensor<1>) -> f32 {
    agents::to_vec(t.clone())
        .first()
        .copied()
        .unwrap_or(f32::NAN)
}

pub(crate) fn poisoned<T>(_: T) -> Error {
    Error::Worker("the shared model's lock is poisoned (a worker panicked)".into())
}

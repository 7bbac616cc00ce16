//! The error type of the trainer.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while configuring, training or evaluating.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A folder that should hold a run (from `objnav train --out`) does not.
    #[error(
        "{path}: not a run folder (it has no config.toml; `objnav train --out {path}` creates one)",
        path = .0.display()
    )]
    NotARun(PathBuf),
    /// Another process owns the run folder (it trains or resumes it): a run folder has one
    /// owner at a time ([`crate::lock`]).
    #[error(
        "{}: in use by another objnav session ({holder}); wait for it to end or stop it: a run \
         folder is trained by one process at a time",
        run.display()
    )]
    Busy {
        /// The run folder.
        run: PathBuf,
        /// What its lock file says of the holder (process id, start, command line).
        holder: String,
    },
    /// An evaluation finished but its result file could not be written (a read-only run
    /// folder, a full disk): the result is kept here, so the caller can still show it.
    #[error(
        "the evaluation finished, but its result could not be written to {}: {source}",
        path.display()
    )]
    Unsaved {
        /// The result file that was not written.
        path: PathBuf,
        /// The result.
        report: Box<crate::eval::EvalReport>,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The configuration is invalid.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// A checkpoint is missing, broken or does not match the run.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A loss or gradient became NaN or infinite; the last good checkpoint is kept.
    #[error("training diverged: {0}; the last good checkpoint is kept")]
    Diverged(String),
    /// A worker thread failed.
    #[error("worker: {0}")]
    Worker(String),
    /// The environment, an episode set or the evaluation protocol failed.
    #[error(transparent)]
    Env(#[from] nav_env::Error),
    /// A scene failed to load.
    #[error(transparent)]
    Scene(#[from] scene_core::Error),
    /// Perception failed (preparing or reading a scene).
    #[error(transparent)]
    Perception(#[from] perception::Error),
    /// The reward or its prior is misconfigured.
    #[error(transparent)]
    Reward(#[from] reward_shaping::Error),
    /// A model, its priors or a checkpoint failed.
    #[error(transparent)]
    Agents(#[from] agents::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Turns an I/O error on `path` into [`Error::Io`]: `.map_err(Error::io(path))`.
    pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + Copy + '_ {
        move |source| Error::Io {
            path: path.to_owned(),
            source,
        }
    }
}

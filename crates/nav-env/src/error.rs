//! The error type of the navigation environment.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while building scene sets, reading episodes or evaluating.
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
    /// An episode file or episode set is invalid.
    #[error("episodes: {0}")]
    Episodes(String),
    /// The environment's configuration is invalid (a scene set, a batch size).
    #[error("invalid configuration: {0}")]
    Config(String),
    /// A policy failed to choose actions.
    #[error("policy: {0}")]
    Policy(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// A scene failed to load.
    #[error(transparent)]
    Scene(#[from] scene_core::Error),
    /// Perception failed (preparing or reading a scene).
    #[error(transparent)]
    Perception(#[from] perception::Error),
    /// The reward or its prior is misconfigured.
    #[error(transparent)]
    Reward(#[from] reward_shaping::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Turns an I/O error on `path` into [`Error::Io`]: `.map_err(Error::io(path))`.
    pub fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + Copy + '_ {
        move |source| Error::Io {
            path: path.to_owned(),
            source,
        }
    }

    /// Wraps any error of a policy implementation.
    pub fn policy(e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Error {
        Error::Policy(e.into())
    }
}

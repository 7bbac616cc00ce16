//! The error type of perception.

use std::path::PathBuf;

/// Everything that can go wrong in perception: configuration, data files and prepared scenes.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is out of range.
    #[error("invalid perception config: {0}")]
    Config(String),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The vocabulary file is malformed.
    #[error("{}: {reason}", path.display())]
    Vocabulary {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A prepared-scene file is corrupt, truncated, of another format version, or was made
    /// for other settings or other scene data.
    #[error("{}: prepared scene not usable: {reason}", path.display())]
    Prepared {
        /// The file.
        path: PathBuf,
        /// Why it was rejected.
        reason: String,
    },
    /// The scene cannot be rendered (too many objects for 16-bit instance ids, or no floor).
    #[error("scene {scene}: {reason}")]
    Scene {
        /// The scene's name.
        scene: String,
        /// What is wrong.
        reason: String,
    },
    /// An image could not be encoded or written.
    #[error("{}: cannot write image: {source}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
    /// An error from scene-core (for example an invalid navigation config).
    #[error(transparent)]
    SceneCore(#[from] scene_core::Error),
}

/// The result type of perception.
pub type Result<T, E = Error> = std::result::Result<T, E>;

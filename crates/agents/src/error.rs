//! The error type of the agents crate.

use std::path::PathBuf;

/// Everything that can go wrong while reading priors, encoding targets or handling checkpoints.
///
/// Forward passes are infallible: shapes are checked when inputs are built.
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
    /// A priors file or checkpoint sidecar is not the JSON this crate expects.
    #[error("{}: invalid JSON: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A priors file parses but its content is inconsistent (wrong vector length, unknown
    /// object in the adjacency, ...).
    #[error("{}: {reason}", path.display())]
    Priors {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// No GloVe vector is known for a target (neither through its MJOLNIR node nor by its own
    /// name).
    #[error("no GloVe vector for target `{0}`")]
    UnknownTarget(scene_core::Target),
    /// An unknown model kind name.
    #[error("unknown model kind `{0}` (expected {expected})", expected = crate::ModelKind::expected())]
    UnknownKind(String),
    /// An unknown preset name.
    #[error("unknown preset `{0}` (expected {expected})", expected = crate::Preset::expected())]
    UnknownPreset(String),
    /// A configuration is inconsistent (for example a node count that does not match the
    /// priors).
    #[error("invalid model configuration: {0}")]
    Config(String),
    /// A checkpoint has no sidecar, a sidecar of another format, or weights that do not match
    /// its sidecar.
    #[error("{}: not a loadable checkpoint: {reason}", path.display())]
    Checkpoint {
        /// The weights or sidecar file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A checkpoint's weights could not be written (a full disk, a read-only folder).
    #[error("{}: cannot write the checkpoint's weights: {reason}", path.display())]
    Save {
        /// The weights file.
        path: PathBuf,
        /// The cause, as the recorder reports it.
        reason: String,
    },
    /// A checkpoint holds another model than the caller asked for.
    #[error(
        "{}: checkpoint holds a `{found}` model, expected `{expected}`",
        path.display()
    )]
    KindMismatch {
        /// The checkpoint.
        path: PathBuf,
        /// The kind the caller asked for.
        expected: crate::ModelKind,
        /// The kind stored in the sidecar.
        found: crate::ModelKind,
    },
    /// Scene data could not be located or read.
    #[error(transparent)]
    SceneCore(#[from] scene_core::Error),
    /// The perception vocabulary could not be read.
    #[error(transparent)]
    Perception(#[from] perception::Error),
}

/// The result type of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

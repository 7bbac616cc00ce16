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
        reason: PrepIssue,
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

/// Why a prepared-scene file was rejected: the `reason` of [`Error::Prepared`], and what
/// [`crate::PreparedScene::load_or_build`] reports (as text) when it rebuilds a file.
///
/// Every kind but [`PrepIssue::Mismatch`] means the file is damaged, of another format or
/// unreadable; `Mismatch` means it is intact but stale.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PrepIssue {
    /// The file is shorter than the fixed header.
    #[error("truncated header ({len} bytes)")]
    TruncatedHeader {
        /// The file's length in bytes.
        len: usize,
    },
    /// The payload ends inside a field (`what`: "payload" or "string").
    #[error("truncated {what}")]
    Truncated {
        /// What was being read.
        what: &'static str,
    },
    /// The file does not start with the prepared-scene magic.
    #[error("not a prepared-scene file (bad magic)")]
    BadMagic,
    /// The file is of another format version than [`crate::FORMAT_VERSION`].
    #[error("format version {found}, this build reads {}", crate::FORMAT_VERSION)]
    Version {
        /// The file's version.
        found: u32,
    },
    /// The payload's length differs from the one the header records.
    #[error("payload is {found} bytes, header says {expected}")]
    Length {
        /// The payload's actual length.
        found: u64,
        /// The length in the header.
        expected: u64,
    },
    /// The CRC-32 over the header and the payload does not match (a damaged byte).
    #[error("checksum mismatch (corrupted file)")]
    Checksum,
    /// The payload is intact but does not parse as a prepared scene (an index out of range,
    /// invalid settings, trailing bytes ...); the text says what.
    #[error("{0}")]
    Malformed(String),
    /// The file is intact but was made from other scene data, settings or vocabulary.
    #[error("stale: made from other {field}")]
    Mismatch {
        /// The fingerprint that differs.
        field: Fingerprint,
    },
    /// The file exists but could not be read.
    #[error("cannot be read: {message}")]
    Io {
        /// The I/O error's kind.
        kind: std::io::ErrorKind,
        /// The I/O error's message.
        message: String,
    },
}

impl From<&std::io::Error> for PrepIssue {
    fn from(e: &std::io::Error) -> Self {
        PrepIssue::Io {
            kind: e.kind(),
            message: e.to_string(),
        }
    }
}

/// One of the three fingerprints a prepared scene is tied to ([`crate::Fingerprints`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fingerprint {
    /// The scene data ([`crate::scene_fingerprint`]).
    Scene,
    /// The perception settings ([`crate::PerceptionConfig::fingerprint`]).
    Config,
    /// The vocabulary ([`crate::vocab::Vocabulary::fingerprint`]).
    Vocabulary,
}

impl std::fmt::Display for Fingerprint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Fingerprint::Scene => "scene data",
            Fingerprint::Config => "perception settings",
            Fingerprint::Vocabulary => "vocabulary",
        })
    }
}

/// The result type of perception.
pub type Result<T, E = Error> = std::result::Result<T, E>;

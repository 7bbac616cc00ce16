//! The error type of ithor-data.

use std::path::PathBuf;

/// Everything that can go wrong while reading the packed data or a materialized copy of it.
///
/// Every variant about one file names it: by its name in the archive (`ithor/objects/FloorPlan1.json`)
/// for in-memory reads, by its full path for files of a materialized folder.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file's bytes do not have the SHA-256 its checksum list gives.
    #[error("{}: SHA-256 mismatch: expected {expected}, found {actual}", file.display())]
    Checksum {
        /// The file: its archive name, or its path in a materialized folder.
        file: PathBuf,
        /// The digest in the checksum list (64 lowercase hex digits).
        expected: String,
        /// The digest of the bytes found (64 lowercase hex digits).
        actual: String,
    },
    /// A name that is not one of the packed files (see [`files`](crate::files)).
    #[error("{name}: no such file in ithor-data (ithor_data::files() lists them)")]
    UnknownFile {
        /// The name asked for.
        name: String,
    },
    /// A file of the checksum list is not in the archive.
    #[error("{file}: listed in SHA256SUMS but absent from the archive")]
    Missing {
        /// The file's archive name.
        file: String,
    },
    /// An archive entry that the checksum list does not name.
    #[error("{file}: in the archive but not listed in SHA256SUMS")]
    Unlisted {
        /// The entry's name.
        file: String,
    },
    /// The archive cannot be decoded (broken compressed stream or tar structure).
    #[error("cannot decode the ithor-data archive: {message}")]
    Archive {
        /// What went wrong.
        message: String,
    },
    /// A file or folder of the cache could not be read, written or renamed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// The result type of ithor-data.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.into();
        move |source| Error::Io { path, source }
    }
}

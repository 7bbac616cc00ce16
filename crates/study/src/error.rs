//! The error type of the study report.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while reading run folders or writing a report.
///
/// Reading a run folder never fails the report: a run whose files cannot be used is listed as
/// skipped with the message of one of these errors ([`crate::runs::Skipped`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file or folder could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A file does not hold what it should: a field is missing, of the wrong type or invalid.
    #[error("{}: {}{reason}", path.display(), field_prefix(field))]
    Field {
        /// The file.
        path: PathBuf,
        /// The field (dotted), or `-` for the file as a whole.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A figure could not be drawn.
    #[error("{}: cannot draw: {reason}", path.display())]
    Plot {
        /// The figure's file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

/// `field: `, or nothing for the file as a whole (`-`).
fn field_prefix(field: &str) -> String {
    if field == "-" {
        String::new()
    } else {
        format!("{field}: ")
    }
}

impl Error {
    /// A constructor of [`Error::Io`] for `path`, for `map_err`.
    pub fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
        move |source| Error::Io {
            path: path.to_owned(),
            source,
        }
    }

    /// An [`Error::Field`].
    pub fn field(path: &Path, field: &str, reason: impl std::fmt::Display) -> Error {
        Error::Field {
            path: path.to_owned(),
            field: field.to_owned(),
            reason: reason.to_string(),
        }
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_file_the_field_and_the_reason() {
        let e = Error::field(
            Path::new("runs/a/selection.json"),
            "select",
            "`best`: expected val, test or last",
        );
        assert_eq!(
            e.to_string(),
            "runs/a/selection.json: select: `best`: expected val, test or last"
        );
        let whole = Error::field(Path::new("x.json"), "-", "not JSON");
        assert_eq!(whole.to_string(), "x.json: not JSON");
        let io = Error::io(Path::new("gone"))(std::io::Error::from(std::io::ErrorKind::NotFound));
        assert!(io.to_string().starts_with("gone: "), "{io}");
    }
}

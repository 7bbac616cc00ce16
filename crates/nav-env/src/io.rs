//! Atomic file writes (a temporary file beside the target, then a rename), and reads and
//! removals of files that may not exist.

use std::path::Path;

use crate::{Error, Result};

/// Writes `bytes` to `path` atomically: readers see the old file or the new one, never a
/// partial write, even if the process is killed.
///
/// # Errors
/// [`Error::Io`] naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    scene_core::temp::write_atomic(path, bytes).map_err(Error::io(path))
}

/// The text of `path`, or `None` when there is no such file.
///
/// # Errors
/// [`Error::Io`] naming the file for any other failure.
pub fn read_if_exists(path: &Path) -> Result<Option<String>> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(Some(text)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(path)(e)),
    }
}

/// Removes the file `path` if there is one.
///
/// # Errors
/// [`Error::Io`] naming the file for any failure but its absence.
pub fn remove_if_exists(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::io(path)(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub").join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let n = std::fs::read_dir(p.parent().unwrap()).unwrap().count();
        assert_eq!(n, 1);
    }

    #[test]
    fn missing_files_are_not_errors_but_other_failures_are() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        assert_eq!(read_if_exists(&p).unwrap(), None);
        remove_if_exists(&p).unwrap();
        std::fs::write(&p, "x").unwrap();
        assert_eq!(read_if_exists(&p).unwrap().as_deref(), Some("x"));
        remove_if_exists(&p).unwrap();
        assert!(!p.exists());
        // A folder is neither readable as text nor removable as a file.
        let err = read_if_exists(dir.path()).unwrap_err().to_string();
        assert!(err.contains(&dir.path().display().to_string()), "{err}");
        assert!(remove_if_exists(dir.path()).is_err());
    }
}

//! One owner per run folder: the exclusive lock a training session holds on `RUN/.lock`.
//!
//! `train` and `--resume` take the lock before they write anything into the folder, and hold
//! it to the end of the session. The lock is the operating system's (`flock` on Unix, through
//! [`std::fs::File::try_lock`]), so it is released when the process ends in any way, a
//! `kill -9` included: a stale lock cannot outlive its holder. The file itself stays and says
//! who held it last (process id, start time, command line); a second process that finds the
//! folder locked stops with [`Error::Busy`] naming that holder, before touching any file.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read as _, Seek as _, Write as _};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use crate::manifest::rfc3339;
use crate::{Error, Result};

/// The lock file's name inside a run folder.
pub const LOCK_FILE: &str = ".lock";

/// A held lock on a run folder; dropping it releases the lock.
#[derive(Debug)]
pub struct RunLock {
    file: File,
    path: PathBuf,
}

impl RunLock {
    /// Takes the lock of the run folder `run` (created if missing) without waiting, and
    /// records this process as its holder.
    ///
    /// # Errors
    /// [`Error::Busy`] when another process (or another lock in this one) holds it;
    /// [`Error::Io`] when the folder or the lock file cannot be created or written.
    pub fn acquire(run: &Path, command_line: &[String]) -> Result<RunLock> {
        std::fs::create_dir_all(run).map_err(Error::io(run))?;
        let path = run.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(Error::io(&path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                return Err(Error::Busy {
                    run: run.to_owned(),
                    holder: if holder.is_empty() {
                        "a process that has not written its name yet".to_owned()
                    } else {
                        holder.replace('\n', ", ")
                    },
                });
            }
            Err(TryLockError::Error(e)) => return Err(Error::io(&path)(e)),
        }
        let holder = format!(
            "process {}\nsince {}\ncommand {}\n",
            std::process::id(),
            rfc3339(SystemTime::now()),
            if command_line.is_empty() {
                "(library call)".to_owned()
            } else {
                command_line.join(" ")
            }
        );
        let write = |file: &mut File| -> std::io::Result<()> {
            file.set_len(0)?;
            file.rewind()?;
            file.write_all(holder.as_bytes())?;
            file.sync_data()
        };
        write(&mut file).map_err(Error::io(&path))?;
        Ok(RunLock { file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Closing the file releases the lock too; unlocking first makes it immediate.
        let _ = self.file.unlock();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_owner_is_refused_with_the_holder_named_until_the_first_lets_go() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let first = RunLock::acquire(&run, &["objnav".into(), "train".into()]).unwrap();
        assert!(first.path().is_file());
        let err = RunLock::acquire(&run, &[]).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, Error::Busy { .. }), "{text}");
        assert!(
            text.contains(&format!("process {}", std::process::id()))
                && text.contains("objnav train")
                && text.contains("run"),
            "{text}"
        );
        drop(first);
        let again = RunLock::acquire(&run, &[]).unwrap();
        let holder = std::fs::read_to_string(again.path()).unwrap();
        assert!(holder.contains("(library call)"), "{holder}");
        assert!(
            !holder.contains("objnav train"),
            "the old holder is replaced"
        );
    }

    #[test]
    fn a_folder_that_cannot_be_created_is_an_io_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("plain-file");
        std::fs::write(&file, b"x").unwrap();
        let err = RunLock::acquire(&file.join("run"), &[]).unwrap_err();
        assert!(matches!(err, Error::Io { .. }), "{err}");
        assert!(err.to_string().contains("plain-file"), "{err}");
    }
}

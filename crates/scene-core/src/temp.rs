//! Temporary files left behind by killed writers.
//!
//! objnav's atomic writers write `.NAME.N.tmpPID` (earlier versions `NAME.tmpPID`) beside
//! their target and rename it into place; a writer killed in between leaves that file. The next run of the
//! same folder removes the ones whose process no longer runs ([`remove_stale`]); a live
//! writer's file (another process preparing the same cache) is never touched.

use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: to `.NAME.N.tmpPID` beside it (`N` counts this
/// process's writes, so concurrent writers of one file never share it), flushed to disk, then
/// renamed over `path`, so readers see the old file or the new one and never a partial one,
/// even if the process is killed or the disk fills. Every failure is returned (a full disk
/// fails the write or the flush, and the temporary file is removed); the folder is created
/// when missing.
///
/// # Errors
/// The I/O error of creating the folder, writing, flushing or renaming.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    // Unique per write, not only per process: two threads of one process writing the same
    // file (a sweep's parallel runs preparing one scene) must not share a temporary file.
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.{n}.tmp{}", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// The process id in `name` if it is a temporary file name of objnav's writers: anything,
/// then `.tmp` and the writer's process id (digits only) at the end.
pub fn temp_pid(name: &str) -> Option<u32> {
    let (_, digits) = name.rsplit_once(".tmp")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// Whether process `pid` is running: `Some` where the system tells (Linux's `/proc`),
/// `None` elsewhere.
pub fn process_alive(pid: u32) -> Option<bool> {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return None;
    }
    Some(proc.join(pid.to_string()).exists())
}

/// Removes from `dir` (not from its subfolders) the temporary files of writers that no
/// longer run whose name, without a leading `.`, starts with `prefix` (`""`: all of them),
/// and returns their paths. This process's own files and the files of processes whose state
/// cannot be told are kept; a missing `dir` holds nothing.
///
/// # Errors
/// The I/O error of listing `dir` or of removing a file.
pub fn remove_stale(dir: &Path, prefix: &str) -> std::io::Result<Vec<PathBuf>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let me = std::process::id();
    let mut removed = Vec::new();
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(pid) = temp_pid(name) else { continue };
        let bare = name.strip_prefix('.').unwrap_or(name);
        if pid == me || !bare.starts_with(prefix) || !entry.file_type()?.is_file() {
            continue;
        }
        if process_alive(pid) == Some(false) {
            match std::fs::remove_file(entry.path()) {
                Ok(()) => removed.push(entry.path()),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
    }
    removed.sort();
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A write replaces the file whole; a failed one (here the rename onto a folder) is an
    /// error and leaves neither a temporary file nor a changed target.
    #[test]
    fn atomic_writes_replace_whole_files_or_fail_cleanly() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/out.txt");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        let folder = dir.path().join("sub/taken");
        std::fs::create_dir_all(folder.join("inner")).unwrap();
        assert!(write_atomic(&folder, b"x").is_err());
        let names: Vec<_> = std::fs::read_dir(dir.path().join("sub"))
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert!(names.iter().all(|n| temp_pid(n).is_none()), "{names:?}");
        // Threads of one process writing one file at once: every write succeeds.
        let shared = dir.path().join("sub/shared.bin");
        std::thread::scope(|s| {
            for k in 0..8u8 {
                let shared = &shared;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_atomic(shared, &[k; 4096]).unwrap();
                    }
                });
            }
        });
        assert_eq!(std::fs::read(&shared).unwrap().len(), 4096);
    }

    #[test]
    fn temporary_names_carry_their_writers_pid() {
        assert_eq!(temp_pid(".latest.json.tmp1234"), Some(1234));
        assert_eq!(temp_pid("FloorPlan1-300px-ab.prep.tmp77"), Some(77));
        assert_eq!(temp_pid(".ep-000000010.tmp"), None);
        assert_eq!(temp_pid("notes.tmpx1"), None);
        assert_eq!(temp_pid("config.toml"), None);
    }

    #[test]
    fn only_files_of_dead_writers_with_the_prefix_go() {
        if process_alive(std::process::id()) != Some(true) {
            return; // No /proc here: nothing can be told, nothing is removed.
        }
        // A process that has ended: its pid is free (reuse within the test is unlikely).
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        assert_eq!(process_alive(dead), Some(false));
        let dir = tempfile::tempdir().unwrap();
        let me = std::process::id();
        let put = |n: &str| std::fs::write(dir.path().join(n), b"x").unwrap();
        for n in [
            format!(".latest.json.tmp{dead}"),
            format!("a.prep.tmp{dead}"),
            format!("b.prep.tmp{dead}"),
            format!("a.prep.tmp{me}"),
            ".ep-1.tmp".to_owned(),
            "a.prep".to_owned(),
        ] {
            put(&n);
        }
        let gone = remove_stale(dir.path(), "a.prep").unwrap();
        assert_eq!(gone, [dir.path().join(format!("a.prep.tmp{dead}"))]);
        let gone = remove_stale(dir.path(), "").unwrap();
        assert_eq!(gone.len(), 2, "{gone:?}");
        let mut left: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [
                ".ep-1.tmp".to_owned(),
                "a.prep".into(),
                format!("a.prep.tmp{me}")
            ]
        );
        assert!(
            remove_stale(&dir.path().join("missing"), "")
                .unwrap()
                .is_empty()
        );
    }
}

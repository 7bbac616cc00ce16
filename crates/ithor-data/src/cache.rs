//! Writing the packed files into a cache folder, atomically, and checking them on reuse.

use std::ffi::OsString;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::archive::{decoder, files, scan};
use crate::{Error, Result, archive_id};

/// Environment variable naming the cache folder (see [`default_cache_dir`]).
pub const CACHE_DIR_ENV: &str = "OBJNAV_CACHE_DIR";

/// The cache folder to pass to [`materialize`]: `$OBJNAV_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/objnav` (when absolute), else `$HOME/.cache/objnav`, else `objnav` in the
/// system's temporary folder. Empty variables count as unset. Nothing is created.
pub fn default_cache_dir() -> PathBuf {
    cache_dir_from(|k| std::env::var_os(k))
}

pub(crate) fn cache_dir_from(var: impl Fn(&str) -> Option<OsString>) -> PathBuf {
    let set = |k: &str| var(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    set(CACHE_DIR_ENV)
        .or_else(|| {
            set("XDG_CACHE_HOME")
                .filter(|p| p.is_absolute())
                .map(|p| p.join("objnav"))
        })
        .or_else(|| set("HOME").map(|h| h.join(".cache").join("objnav")))
        .unwrap_or_else(|| std::env::temp_dir().join("objnav"))
}

/// The shipped data, materialized into [`default_cache_dir`] (see [`materialize`]): the data
/// root objnav uses when no other data folder is named.
///
/// # Errors
/// As [`materialize`].
pub fn shipped() -> Result<PathBuf> {
    materialize(&default_cache_dir())
}

/// Writes every packed file into `cache_dir/<archive id>/` unless a valid copy is already
/// there, and returns that folder: a data root laid out as scene-core's `DataDir` expects
/// (`ithor/objects/FloorPlan{N}.json`, `ithor/layouts/FloorPlan{N}-layout.npy`,
/// `ithor/assets/asset-database.json`, `priors/…`, and the licences in `licenses/`).
///
/// The folder is filled under a temporary name inside `cache_dir` and renamed into place, so it
/// is never seen half written. A folder already present is checked with [`verify`] first; a
/// damaged one is moved aside and rewritten. Processes (or threads) racing on a first use each
/// write their own temporary folder; the first rename wins and the others check and use the
/// winner's folder.
///
/// # Errors
/// [`Error::Io`] if `cache_dir` cannot be created or written, and the archive's errors
/// ([`Error::Checksum`] naming the file, [`Error::Archive`]) if the embedded data is damaged.
pub fn materialize(cache_dir: &Path) -> Result<PathBuf> {
    let root = cache_dir.join(archive_id());
    if root.exists() {
        if verify(&root).is_ok() {
            return Ok(root);
        }
        set_aside(cache_dir, &root)?;
    }
    fs::create_dir_all(cache_dir).map_err(Error::io(cache_dir))?;
    let tmp = TempDir::new(cache_dir, "tmp")?;
    scan(decoder()?, None, |entry, bytes| {
        let path = tmp.path.join(entry.name());
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).map_err(Error::io(parent))?;
        }
        fs::write(&path, bytes).map_err(Error::io(path))
    })?;
    match fs::rename(&tmp.path, &root) {
        Ok(()) => {
            tmp.keep();
            Ok(root)
        }
        // Lost a race: another writer's folder is in place (`tmp` is removed on drop).
        Err(_) if root.is_dir() => verify(&root).map(|()| root),
        Err(e) => Err(Error::Io {
            path: root,
            source: e,
        }),
    }
}

/// Checks that every packed file is present under `root` with its listed SHA-256 (about 25 MB
/// hashed; see the crate docs for timings). Extra files are ignored.
///
/// # Errors
/// [`Error::Io`] naming a file that is missing or unreadable, [`Error::Checksum`] naming a file
/// whose bytes differ.
pub fn verify(root: &Path) -> Result<()> {
    for entry in files() {
        let path = root.join(entry.name());
        let bytes = fs::read(&path).map_err(Error::io(&path))?;
        entry.check(path, &bytes)?;
    }
    Ok(())
}

/// Moves a damaged `root` out of the way and deletes it (best effort); someone else having
/// moved it already is fine.
fn set_aside(cache_dir: &Path, root: &Path) -> Result<()> {
    let stale = TempDir::name(cache_dir, "stale");
    match fs::rename(root, &stale) {
        Ok(()) => {
            let _ = fs::remove_dir_all(&stale);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::Io {
            path: root.to_owned(),
            source: e,
        }),
    }
}

/// A folder of our own in the cache, removed on drop unless kept.
struct TempDir {
    path: PathBuf,
    keep: bool,
}

impl TempDir {
    /// A fresh, unique name: process id, a per-process counter and the clock.
    fn name(cache_dir: &Path, what: &str) -> PathBuf {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        cache_dir.join(format!(
            ".{what}-{}-{}-{n}-{nanos}",
            archive_id(),
            std::process::id()
        ))
    }

    fn new(cache_dir: &Path, what: &str) -> Result<TempDir> {
        loop {
            let path = TempDir::name(cache_dir, what);
            match fs::create_dir(&path) {
                Ok(()) => return Ok(TempDir { path, keep: false }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(Error::Io { path, source: e }),
            }
        }
    }

    fn keep(mut self) {
        self.keep = true;
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !self.keep {
            let _ = fs::remove_dir_all(&self.path);
        }
    }
}

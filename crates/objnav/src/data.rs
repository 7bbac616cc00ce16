//! Which data folder a command reads: `--data-dir` / `OBJNAV_DATA_DIR` (a user's own AI2-THOR
//! dumps, laid out as the shipped data), else the data shipped inside objnav (crate
//! `ithor-data`), unpacked once into the cache folder and checked on every use. Only the binary
//! chooses; the libraries take paths.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::Context as _;
use scene_core::DataDir;

/// The environment variable naming a data folder (the same as `--data-dir`).
pub(crate) const DATA_DIR_ENV: &str = "OBJNAV_DATA_DIR";

/// The data folder of this invocation, resolved on first use (commands that need no data, such
/// as `train --print-config`, never unpack it).
pub(crate) struct Data {
    flag: Option<PathBuf>,
    dir: OnceLock<DataDir>,
}

impl Data {
    /// The data named by `flag` (`--data-dir` or `OBJNAV_DATA_DIR`), else the shipped data.
    pub(crate) fn new(flag: Option<PathBuf>) -> Data {
        Data {
            flag,
            dir: OnceLock::new(),
        }
    }

    /// The data folder; the first call resolves it and, for the shipped data, says so once on
    /// stderr.
    ///
    /// # Errors
    /// When the named folder holds no data, or the shipped data cannot be unpacked.
    pub(crate) fn get(&self) -> anyhow::Result<&DataDir> {
        if let Some(d) = self.dir.get() {
            return Ok(d);
        }
        let dir = resolve(self.flag.as_deref())?;
        Ok(self.dir.get_or_init(|| dir))
    }
}

fn resolve(flag: Option<&Path>) -> anyhow::Result<DataDir> {
    if let Some(p) = flag {
        return DataDir::new(p)
            .with_context(|| format!("the data folder given by --data-dir or {DATA_DIR_ENV}"));
    }
    let cache = ithor_data::default_cache_dir();
    let root = ithor_data::materialize(&cache).with_context(|| {
        format!(
            "unpacking the shipped iTHOR data into {} (set {} to another folder)",
            cache.display(),
            ithor_data::CACHE_DIR_ENV
        )
    })?;
    eprintln!(
        "objnav: using the iTHOR data shipped with objnav ({}); --data-dir or {DATA_DIR_ENV} reads your own",
        root.display()
    );
    Ok(DataDir::new(&root)?)
}

//! The real iTHOR scene data and priors that objnav reads, shipped inside the repository.
//!
//! One archive, `data/ithor-data.tar.zst` (zstd over ustar, 1.8 MB for 24.5 MB of files),
//! is compiled into the crate with its checksum list `data/SHA256SUMS`. It holds:
//!
//! - `ithor/objects/FloorPlan{N}.json`: AI2-THOR 5.0 object metadata of all 120 iTHOR scenes;
//! - `ithor/layouts/FloorPlan{N}-layout.npy`: ALFRED's reachable 0.25 m grid points;
//! - `ithor/assets/asset-database.json`: ProcTHOR's unrotated asset sizes;
//! - `priors/…`: the GloVe vectors, MJOLNIR graph and parent-probability table the models and
//!   rewards read;
//! - `licenses/…`: the licences of all of the above.
//!
//! Where each file comes from, under which licence, and how to rebuild the archive (`pack.py`)
//! is in the crate's `PROVENANCE.md`.
//!
//! Main entry points:
//!
//! - [`materialize`] writes the files once into a cache folder (atomically) and returns a data
//!   root that scene-core's `DataDir::new` accepts; later calls check and reuse it;
//! - [`default_cache_dir`] picks that cache folder from the environment, and [`shipped`]
//!   materializes there;
//! - [`files`], [`read`] and [`read_all`] list the files and decompress them in memory;
//! - [`verify`] checks a materialized folder.
//!
//! Every byte handed out is checked against its SHA-256 first; a mismatch is
//! [`Error::Checksum`], naming the file and both digests.
//!
//! Costs, measured on the development machine (release build, best of several runs): decoding
//! and checking the whole archive takes about 70 ms, a first [`materialize`] about 85 ms, and
//! reusing a materialized folder (hashing its 24.5 MB again) about 20 ms;
//! `cargo run --release -p ithor-data --example measure` prints the figures for yours.
//!
//! # Example
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let cache = tempfile::tempdir()?; // usually `ithor_data::default_cache_dir()`
//! let root = ithor_data::materialize(cache.path())?;
//! assert!(root.join("ithor/objects/FloorPlan1.json").is_file());
//! assert!(root.join("ithor/layouts/FloorPlan430-layout.npy").is_file());
//! // `root` is a data directory: `scene_core::DataDir::new(&root)` loads scenes from it.
//!
//! // Reusing the folder only checks it.
//! assert_eq!(ithor_data::materialize(cache.path())?, root);
//!
//! // Single files without touching the disk.
//! let words = ithor_data::read("priors/mjolnir_v1_objects.txt")?;
//! assert_eq!(String::from_utf8(words)?.lines().count(), 101);
//! # Ok(())
//! # }
//! ```

mod archive;
mod cache;
mod error;
#[cfg(test)]
mod tests;

pub use archive::{Entry, archive, archive_id, files, read, read_all};
pub use cache::{CACHE_DIR_ENV, default_cache_dir, materialize, shipped, verify};
pub use error::{Error, Result};

//! The study report of objnav: run folders (of `objnav train` or `objnav sweep`) read through
//! minimal views of their files, grouped into cells that differ only in `train.seed`, and
//! written as the paper's Tables 1 and 2 (ours beside the paper's), per-room tables, learning
//! curves and the paper's claims tested over seeds (`objnav report`, docs/EXPERIMENTS.md,
//! "Reports").
//!
//! The crate depends on nav-env and scene-core, never on the trainer, so it builds without
//! burn (`cargo tree -p study -e normal | grep burn` prints nothing).
//!
//! - [`runs`]: finding run folders and reading them ([`views`] are the serde views).
//! - [`study`]: readings, variants, cells.
//! - [`table`], [`claims`], [`plot`]: the outputs; [`report`] writes them all.
//! - [`stats`]: Welch's t-test and the seeded bootstrap; [`paper`]: the paper's numbers.

pub mod claims;
pub mod error;
pub mod paper;
pub mod plot;
pub mod report;
pub mod runs;
pub mod stats;
pub mod study;
pub mod table;
pub mod views;

pub use error::{Error, Result};

//! A3C training and the evaluation protocol of objnav.
//!
//! - [`config::RunConfig`]: the run's TOML configuration, every field defaulted.
//! - [`mod@env`]: the navigation environment over perception's prepared scenes, with
//!   reward-shaping's rewards.
//! - [`episodes`]: the reference's training sampler, fixed evaluation sets and the episode file.
//! - [`train::train`]: asynchronous A3C with N workers sharing one model and one Adam, progress
//!   bar, JSONL log, atomic checkpoints and `--resume`.
//! - [`eval`]: replays an episode set and scores it ([`metrics`]: SR, SPL, `L ≥ 5`, per room
//!   type, mean and standard deviation over runs).
//!
//! ```no_run
//! use trainer::config::RunConfig;
//! let mut cfg = RunConfig::default();
//! cfg.train.episodes = 1000;
//! let data = scene_core::DataDir::discover(None)?;
//! let report = trainer::train::train(&cfg, &data, std::path::Path::new("runs/x"))?;
//! println!("{} episodes at {:.0} steps/s", report.episodes, report.steps_per_second);
//! # Ok::<(), trainer::Error>(())
//! ```

pub mod checkpoint;
pub mod config;
pub mod env;
pub mod episodes;
mod error;
pub mod eval;
pub mod grads;
pub mod io;
pub mod metrics;
pub mod rollout;
pub mod train;
pub mod world;

pub use error::{Error, Result};

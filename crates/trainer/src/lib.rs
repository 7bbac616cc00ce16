//! A3C training of objnav's networks, and their evaluation through nav-env's protocol.
//!
//! The environment, the episode sets, the evaluation protocol and the metrics live in the
//! burn-free `nav-env` crate; this crate holds what needs a network:
//!
//! - [`config::RunConfig`]: the run's TOML configuration, every field defaulted.
//! - [`train::train`]: asynchronous A3C with N workers sharing one model and one Adam, each
//!   stepping a lockstep [`nav_env::VecEnv`]; JSONL log, atomic checkpoints and `--resume`;
//!   progress reported through [`scene_core::Progress`].
//! - [`rollout`], [`grads`]: GAE returns and advantages, global-norm clipping.
//! - [`checkpoint`]: run checkpoints (model, optimiser, counters, and [`carried`]: what the
//!   workers' environments carry across episodes, the `reference-code` reward's visited lists).
//! - [`manifest`]: the run manifest (version, revision, configuration, command line, seeds,
//!   data, machine, one session per invocation).
//! - [`eval`]: a trained model as a [`nav_env::Policy`] ([`eval::ModelPolicy`]), and the
//!   evaluation of a run folder's checkpoints ([`eval::RunEvaluator`]).
//! - [`select`]: model selection (`eval.select`: the best checkpoint on validation, on the
//!   test set as the reference does, or the latest) and `RUN/selection.json`.
//!
//! ```no_run
//! use trainer::config::RunConfig;
//! let mut cfg = RunConfig::default();
//! cfg.train.episodes = 1000;
//! let data = scene_core::DataDir::new(ithor_data::shipped()?)?;
//! let report = trainer::train::train(&cfg, &data, std::path::Path::new("runs/x"), &scene_core::Silent)?;
//! println!("{} episodes at {:.0} steps/s", report.episodes, report.steps_per_second);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bounds;
pub mod carried;
pub mod checkpoint;
pub mod compute;
pub mod config;
mod error;
pub mod eval;
pub mod grads;
pub use nav_env::io;
pub mod lock;
pub mod manifest;
pub mod optim;
pub mod record;
pub mod rollout;
pub mod select;
pub mod setup;
pub mod sweep;
pub mod train;

pub use error::{Error, Result};

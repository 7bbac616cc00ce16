//! A3C training and the evaluation protocol of objnav (work in progress: metrics, returns,
//! episodes).

pub mod env;
pub mod episodes;
mod error;
pub mod io;
pub mod metrics;
pub mod rollout;

pub use error::{Error, Result};

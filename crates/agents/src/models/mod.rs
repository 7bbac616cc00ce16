//! The five models.

pub(crate) mod a3c;
pub(crate) mod gcn;
pub(crate) mod mjolnir;
pub(crate) mod savn;

pub use a3c::{A3c, A3cConfig};
pub use gcn::{Gcn, GcnConfig};
pub use mjolnir::{MjolnirO, MjolnirOConfig, MjolnirR, MjolnirRConfig};
pub use savn::{InnerGradient, Savn, SavnConfig, Tcn};

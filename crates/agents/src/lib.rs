//! The policy networks of objnav: the non-adaptive A3C baseline, GCN "scene priors", SAVN,
//! MJOLNIR-O and MJOLNIR-R, on burn 0.22 (CPU `flex` backend by default).
//!
//! - Models follow burn's convention, `XxxConfig` (`paper()` / `compact()` presets) →
//!   `init(..)` → a [`Module`](burn::module::Module): [`A3c`], [`Gcn`], [`Savn`],
//!   [`MjolnirO`], [`MjolnirR`]; [`AnyConfig`] / [`AnyModel`] choose one by [`ModelKind`]
//!   name at run time. [`MODELS`] is the table of kinds (name, help), generated with those
//!   enums from the one registration list in `kinds.rs`.
//! - [`ActorCritic`] is what the trainer calls: a step over a batch of lockstep environments
//!   ([`ActorCritic::forward`]), the batched re-forward of a rollout for the update
//!   ([`ActorCritic::unroll`]), and SAVN's inner-loop hook ([`ActorCritic::adapt`]).
//! - [`Encoder`] turns perception's [`Observation`](perception::Observation)s into
//!   [`Inputs`]; [`Rollout`] stacks steps with their episode starts.
//! - [`A3cLossConfig::loss`] is the reference's A3C loss; [`checkpoint`] saves and loads
//!   models with a JSON sidecar.
//!
//! `docs/MODELS.md` describes every layer, its source, the presets and each deviation from the
//! reference.
//!
//! ```no_run
//! use agents::{ActorCritic, AnyConfig, Inputs, ModelKind, Preset, Priors};
//! use burn::prelude::*;
//!
//! let device = Device::flex();
//! // The shipped data (crate `ithor-data`), or any folder with `priors/`.
//! let priors = Priors::load(&scene_core::DataDir::new(ithor_data::shipped()?)?)?;
//! let model = AnyConfig::preset("mjolnir-o".parse::<ModelKind>()?, Preset::Compact)
//!     .init(&priors, &device)?;
//! let inputs = Inputs::zeros(model.info().layout, 8);
//! let out = model.forward(&inputs, model.initial_state(8));
//! assert_eq!(out.logits.dims(), [8, 6]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

/// The burn version the models are built on (0.22.1), for crates that do not depend on it.
pub use burn;

mod blocks;
pub mod checkpoint;
mod error;
mod init;
mod inputs;
mod kinds;
mod loss;
mod model;
mod models;
mod params;
mod priors;
mod recurrent;

pub use blocks::{
    Flops, Heads, LstmCell, NUM_ACTIONS, ObjectGraph, ObjectGraphConfig, SceneGraph,
    SceneGraphConfig, VisualBranch, VisualConfig,
};
pub use error::{Error, Result};
pub use inputs::{DropoutLayout, Encoder, InputLayout, Inputs, OBJSTATE_COLS, Rollout, TargetCode};
pub use kinds::{AnyConfig, AnyModel, MODELS, ModelKind, ModelSpec, Preset};
pub use loss::{A3cLoss, A3cLossConfig, LossTargets, sample_actions};
pub use model::{ActorCritic, Adaptation, ModelInfo, PolicyOutput, RecurrentState, Unrolled};
pub use models::{
    A3c, A3cConfig, Gcn, GcnConfig, InnerGradient, MjolnirO, MjolnirOConfig, MjolnirR,
    MjolnirRConfig, Savn, SavnConfig, Tcn,
};
pub use params::{ParamEntry, all_finite, parameters};
pub use priors::{
    ADJACENCY_FILE, GCN_PROXIES, GLOVE_DIM, GLOVE_GCN_FILE, GLOVE_V1_FILE, Graph, GraphKind,
    Priors, cosine, normalize_adj,
};

/// A tensor's values on the host as `f32` (whatever the device's float type).
///
/// # Panics
/// Only if burn's conversion to `f32` fails, which it does not for float tensors.
pub fn to_vec<const D: usize>(t: burn::tensor::Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .expect("converted to f32")
}

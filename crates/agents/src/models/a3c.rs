//! The non-adaptive A3C baseline, SAVN's `models/basemodel.py` (protocol §4.1).

use burn::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::blocks::{Flops, Heads, LstmCell, VisualBranch, VisualConfig};
use crate::inputs::{DropoutLayout, InputLayout, Inputs, Rollout};
use crate::model::{
    self, ActorCritic, InputTensors, ModelInfo, PolicyOutput, Recurrent, RecurrentState, Unrolled,
};
use crate::priors::GLOVE_DIM;

/// Sizes of [`A3c`].
#[derive(Config, Debug, PartialEq)]
pub struct A3cConfig {
    /// The visual branch.
    #[config(default = "VisualConfig::new()")]
    pub visual: VisualConfig,
    /// LSTM hidden size, reference 512.
    #[config(default = 512)]
    pub hidden: usize,
    /// Seed of the weight initialisation.
    #[config(default = 1)]
    pub seed: u64,
}

impl A3cConfig {
    /// The reference sizes (LSTM 3136 → 512).
    pub fn paper() -> Self {
        Self::new()
    }

    /// The CPU preset (see `docs/MODELS.md`): the same layers with a 16-channel `conv1`, an
    /// 8-channel pointwise convolution (LSTM input 392), a 32-wide target embedding and LSTM 64.
    pub fn compact() -> Self {
        Self::new()
            .with_visual(VisualConfig::compact())
            .with_hidden(64)
    }

    /// Builds the model on `device` from [`seed`](Self::seed).
    pub fn init(&self, device: &Device) -> A3c {
        self.build(&mut ChaCha8Rng::seed_from_u64(self.seed), device)
    }

    /// Builds the model drawing from `rng` (SAVN continues the stream for its loss network).
    pub(crate) fn build(&self, rng: &mut ChaCha8Rng, device: &Device) -> A3c {
        let visual = self.visual.init(rng, device);
        let lstm = LstmCell::new(rng, &[self.visual.output_dim()], self.hidden, device);
        let heads = Heads::new(rng, self.hidden, device);
        A3c {
            visual,
            lstm,
            heads,
            config: self.clone(),
        }
    }

    pub(crate) fn flops(&self) -> Flops {
        self.visual.flops()
            + LstmCell::flops(&[self.visual.output_dim()], self.hidden)
            + Heads::flops(self.hidden)
    }
}

impl VisualConfig {
    /// The visual branch of the compact presets: a 16-channel `conv1`, an 8-channel pointwise
    /// convolution (flattened output 392), a 32-wide target embedding and the reference's
    /// 10-wide action embedding.
    pub fn compact() -> Self {
        Self::new()
            .with_conv_width(16)
            .with_target_width(32)
            .with_pointwise_width(8)
    }

    pub(crate) fn layout(&self) -> InputLayout {
        InputLayout {
            visual_channels: self.channels,
            target_dim: GLOVE_DIM,
            nodes: 0,
            dropout: (self.dropout > 0.0).then_some(DropoutLayout {
                first: self.conv_width,
                second: self.pointwise_width,
                p: self.dropout,
            }),
        }
    }
}

/// Non-adaptive A3C: visual branch → LSTM cell → actor and critic.
#[derive(Module, Debug)]
pub struct A3c {
    pub(crate) visual: VisualBranch,
    pub(crate) lstm: LstmCell,
    pub(crate) heads: Heads,
    #[module(skip)]
    pub(crate) config: A3cConfig,
}

/// The visual branch's state-independent activations and the second dropout mask.
#[derive(Clone)]
pub(crate) struct VisualPre {
    pub(crate) pre: Tensor<3>,
    pub(crate) mask2: Option<Tensor<3>>,
}

impl VisualPre {
    pub(crate) fn new(visual: &VisualBranch, x: &InputTensors) -> Self {
        VisualPre {
            pre: visual.precompute(
                x.visual.clone().expect("visual inputs"),
                x.target.clone().expect("target inputs"),
                x.mask1.clone(),
            ),
            mask2: x.mask2.clone(),
        }
    }

    pub(crate) fn narrow(&self, start: usize, len: usize) -> Self {
        VisualPre {
            pre: self.pre.clone().narrow(0, start, len),
            mask2: model::rows(&self.mask2, start, len),
        }
    }

    pub(crate) fn constant(&self) -> Self {
        VisualPre {
            pre: self.pre.clone().without_autodiff(),
            mask2: self.mask2.clone().map(Tensor::without_autodiff),
        }
    }
}

impl A3c {
    /// The configuration the model was built from.
    pub fn config(&self) -> &A3cConfig {
        &self.config
    }
}

impl Recurrent for A3c {
    type Pre = VisualPre;

    fn layout(&self) -> InputLayout {
        self.config.visual.layout()
    }

    fn precompute(&self, x: &InputTensors) -> VisualPre {
        VisualPre::new(&self.visual, x)
    }

    fn narrow(pre: &VisualPre, start: usize, len: usize) -> VisualPre {
        pre.narrow(start, len)
    }

    fn constant(pre: &VisualPre) -> VisualPre {
        pre.constant()
    }

    fn step(
        &self,
        pre: VisualPre,
        state: RecurrentState,
        carrier: Option<Tensor<2>>,
    ) -> (Tensor<2>, RecurrentState, Option<Tensor<2>>) {
        let v = self.visual.step(pre.pre, state.probs, pre.mask2);
        let xproj = self
            .lstm
            .project_recurrent(0, v.x.clone(), carrier.is_some());
        let gates = self.lstm.gates_deferred(xproj, state.h, carrier);
        let s = LstmCell::cell(gates, state.c);
        let logits = self.heads.actor.forward(s.h.clone());
        let probs = model::probs(&logits);
        (
            logits,
            RecurrentState {
                h: s.h,
                c: s.c,
                probs,
                savn: state.savn,
            },
            Some(v.x),
        )
    }

    fn lstm(&self) -> &LstmCell {
        &self.lstm
    }

    fn recurrent_block(&self) -> Option<usize> {
        Some(0)
    }

    fn critic(&self, h: Tensor<2>) -> Tensor<2> {
        self.heads.critic.forward(h)
    }
}

impl ActorCritic for A3c {
    fn forward(&self, inputs: &Inputs, state: RecurrentState) -> PolicyOutput {
        model::forward_recurrent(self, inputs, state)
    }

    fn info(&self) -> ModelInfo {
        ModelInfo {
            layout: Recurrent::layout(self),
            hidden: self.config.hidden,
            flops: self.config.flops(),
        }
    }

    fn unroll(&self, rollout: &Rollout, state: RecurrentState) -> Unrolled {
        model::unroll_recurrent(self, rollout, state)
    }
}

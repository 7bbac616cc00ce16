//! The non-adaptive A3C baseline, SAVN's `models/basemodel.py` (docs/PROTOCOL.md §4.1).

use burn::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::Result;
use crate::blocks::{Flops, Heads, LstmCell, VisualBranch, VisualConfig};
use crate::inputs::{DropoutLayout, InputLayout};
use crate::kinds::{ModelConfig, Preset};
use crate::model::ModelInfo;
use crate::priors::{GLOVE_DIM, Priors};
use crate::recurrent::{self, Activations, InputTensors, LstmInput, RecurrentCore};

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
}

impl Activations for VisualPre {
    fn narrow(&self, start: usize, len: usize) -> Self {
        VisualPre {
            pre: self.pre.clone().narrow(0, start, len),
            mask2: recurrent::rows(&self.mask2, start, len),
        }
    }

    fn constant(&self) -> Self {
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

impl RecurrentCore for A3c {
    type Pre = VisualPre;
    const RECURRENT_BLOCK: Option<usize> = Some(0);

    fn model_info(&self) -> ModelInfo {
        ModelInfo {
            layout: self.config.visual.layout(),
            hidden: self.config.hidden,
            flops: self.config.flops(),
        }
    }

    fn precompute(&self, x: &InputTensors) -> VisualPre {
        VisualPre::new(&self.visual, x)
    }

    fn encode(&self, pre: VisualPre, probs: Tensor<2>) -> LstmInput {
        let v = self.visual.step(pre.pre, probs, pre.mask2);
        LstmInput {
            recurrent: Some(v.x),
            projected: None,
        }
    }

    fn lstm(&self) -> &LstmCell {
        &self.lstm
    }

    fn heads(&self) -> &Heads {
        &self.heads
    }
}

impl ModelConfig for A3cConfig {
    type Model = A3c;
    const NEEDS_PRIORS: bool = false;

    fn for_preset(preset: Preset) -> Self {
        match preset {
            Preset::Paper => Self::paper(),
            Preset::Compact => Self::compact(),
        }
    }

    fn init_seed(&self) -> u64 {
        self.seed
    }

    fn reseed(self, seed: u64) -> Self {
        self.with_seed(seed)
    }

    fn input_layout(&self) -> InputLayout {
        self.visual.layout()
    }

    fn depth_scale(&self) -> f32 {
        self.visual.depth_scale
    }

    fn build_model(&self, _priors: &Priors, device: &Device) -> Result<A3c> {
        Ok(self.init(device))
    }

    fn build_shell(&self, device: &Device) -> A3c {
        self.init(device)
    }

    fn config_of(model: &A3c) -> &Self {
        model.config()
    }
}

//! MJOLNIR-O and MJOLNIR-R (`models/mjolnir_o.py`, `models/mjolnir_r.py`; docs/PROTOCOL.md §4.4–4.5).

use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::relu;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::blocks::{
    Flops, Heads, LstmCell, NUM_ACTIONS, ObjectGraph, ObjectGraphConfig, VisualBranch, VisualConfig,
};
use crate::init;
use crate::inputs::{InputLayout, OBJSTATE_COLS};
use crate::kinds::{ModelConfig, Preset};
use crate::model::ModelInfo;
use crate::models::a3c::VisualPre;
use crate::models::gcn::{GraphPre, graph_input};
use crate::priors::{Graph, GraphKind, Priors};
use crate::recurrent::{InputTensors, LstmInput, RecurrentCore};
use crate::{Error, Result};

fn mjolnir_graph(priors: &Priors, cfg: &ObjectGraphConfig) -> Result<Graph> {
    let g = priors.graph(GraphKind::Mjolnir101);
    if g.len() != cfg.nodes {
        return Err(Error::Config(format!(
            "the MJOLNIR graph has {} nodes, the configuration {}",
            g.len(),
            cfg.nodes
        )));
    }
    Ok(g)
}

/// Sizes of [`MjolnirO`].
#[derive(Config, Debug, PartialEq)]
pub struct MjolnirOConfig {
    /// The object graph network.
    #[config(default = "ObjectGraphConfig::new()")]
    pub graph: ObjectGraphConfig,
    /// Width of the previous-action embedding, reference 10.
    #[config(default = 10)]
    pub action_width: usize,
    /// LSTM hidden size, reference 512.
    #[config(default = 512)]
    pub hidden: usize,
    /// Seed of the weight initialisation.
    #[config(default = 1)]
    pub seed: u64,
}

impl MjolnirOConfig {
    /// The reference sizes (LSTM 505 + 10 + 512 = 1027 → 512, graph 401 wide).
    pub fn paper() -> Self {
        Self::new()
    }

    /// The CPU preset: 32-wide graph convolutions, 64-d graph embedding, LSTM 64.
    pub fn compact() -> Self {
        Self::new()
            .with_graph(ObjectGraphConfig::compact())
            .with_hidden(64)
    }

    /// Builds the model from the priors' MJOLNIR graph.
    ///
    /// # Errors
    /// [`Error::Config`] when the configured node count is not the graph's.
    pub fn init(&self, priors: &Priors, device: &Device) -> Result<MjolnirO> {
        Ok(self.build(Some(&mjolnir_graph(priors, &self.graph)?), device))
    }

    pub(crate) fn build(&self, graph: Option<&Graph>, device: &Device) -> MjolnirO {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let embed_action = init::weights_init(
            &mut rng,
            NUM_ACTIONS,
            self.action_width,
            (NUM_ACTIONS, self.action_width),
            1.0,
            true,
        )
        .into_linear(device);
        let lstm = LstmCell::new(&mut rng, &self.blocks(), self.hidden, device);
        let heads = Heads::new(&mut rng, self.hidden, device);
        let graph = self.graph.init(graph, &mut rng, device);
        MjolnirO {
            embed_action,
            graph,
            lstm,
            heads,
            config: self.clone(),
        }
    }

    fn blocks(&self) -> [usize; 3] {
        [
            self.graph.nodes * OBJSTATE_COLS,
            self.action_width,
            self.graph.output,
        ]
    }

    pub(crate) fn layout(&self) -> InputLayout {
        InputLayout {
            visual_channels: 0,
            target_dim: 0,
            nodes: self.graph.nodes,
            dropout: None,
        }
    }

    pub(crate) fn flops(&self) -> Flops {
        Flops::row_mm(1, NUM_ACTIONS, self.action_width)
            + self.graph.flops()
            + LstmCell::flops(&self.blocks(), self.hidden)
            + Heads::flops(self.hidden)
    }
}

impl ObjectGraphConfig {
    /// The object graph of the compact presets: 32-wide convolutions, 64-d embedding.
    pub fn compact() -> Self {
        Self::new().with_hidden(32).with_output(64)
    }
}

/// MJOLNIR-O: no visual features; the LSTM reads the flattened node state, the previous
/// action embedding and the graph embedding.
#[derive(Module, Debug)]
pub struct MjolnirO {
    pub(crate) embed_action: Linear,
    pub(crate) graph: ObjectGraph,
    pub(crate) lstm: LstmCell,
    pub(crate) heads: Heads,
    #[module(skip)]
    pub(crate) config: MjolnirOConfig,
}

impl MjolnirO {
    /// The configuration the model was built from.
    pub fn config(&self) -> &MjolnirOConfig {
        &self.config
    }
}

impl RecurrentCore for MjolnirO {
    /// LSTM projection `[R, 4H]` of the node state and the graph embedding.
    type Pre = Tensor<2>;
    // The recurrent input (the 10-d action embedding) is small; only `W_hh` is deferred.
    const RECURRENT_BLOCK: Option<usize> = None;

    fn model_info(&self) -> ModelInfo {
        ModelInfo {
            layout: self.config.layout(),
            hidden: self.config.hidden,
            flops: self.config.flops(),
        }
    }

    fn precompute(&self, x: &InputTensors) -> Tensor<2> {
        let objstate = x.objstate.clone().expect("object state inputs");
        let [r, n, c] = objstate.dims();
        let flat = objstate.clone().reshape([r, n * c]);
        self.lstm.project(0, flat) + self.lstm.project(2, self.graph.forward(objstate))
    }

    fn encode(&self, pre: Tensor<2>, probs: Tensor<2>) -> LstmInput {
        let a = relu(self.embed_action.forward(probs));
        LstmInput {
            recurrent: None,
            projected: Some(pre + self.lstm.project(1, a)),
        }
    }

    fn lstm(&self) -> &LstmCell {
        &self.lstm
    }

    fn heads(&self) -> &Heads {
        &self.heads
    }
}

impl ModelConfig for MjolnirOConfig {
    type Model = MjolnirO;
    const NEEDS_PRIORS: bool = true;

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
        self.layout()
    }

    /// The default: MJOLNIR-O reads no map.
    fn depth_scale(&self) -> f32 {
        crate::Encoder::DEFAULT_DEPTH_SCALE
    }

    fn build_model(&self, priors: &Priors, device: &Device) -> Result<MjolnirO> {
        self.init(priors, device)
    }

    fn build_shell(&self, device: &Device) -> MjolnirO {
        self.build(None, device)
    }

    fn config_of(model: &MjolnirO) -> &Self {
        model.config()
    }
}

/// Sizes of [`MjolnirR`].
#[derive(Config, Debug, PartialEq)]
pub struct MjolnirRConfig {
    /// The visual branch (as A3C's).
    #[config(default = "VisualConfig::new()")]
    pub visual: VisualConfig,
    /// The object graph network (as MJOLNIR-O's).
    #[config(default = "ObjectGraphConfig::new()")]
    pub graph: ObjectGraphConfig,
    /// LSTM hidden size, reference 512.
    #[config(default = 512)]
    pub hidden: usize,
    /// Seed of the weight initialisation.
    #[config(default = 1)]
    pub seed: u64,
}

impl MjolnirRConfig {
    /// The reference sizes (LSTM 3136 + 512 = 3648 → 512).
    pub fn paper() -> Self {
        Self::new()
    }

    /// The CPU preset: compact visual branch and object graph, LSTM 64.
    pub fn compact() -> Self {
        Self::new()
            .with_visual(VisualConfig::compact())
            .with_graph(ObjectGraphConfig::compact())
            .with_hidden(64)
    }

    /// Builds the model from the priors' MJOLNIR graph.
    ///
    /// # Errors
    /// [`Error::Config`] when the configured node count is not the graph's.
    pub fn init(&self, priors: &Priors, device: &Device) -> Result<MjolnirR> {
        Ok(self.build(Some(&mjolnir_graph(priors, &self.graph)?), device))
    }

    pub(crate) fn build(&self, graph: Option<&Graph>, device: &Device) -> MjolnirR {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let visual = self.visual.init(&mut rng, device);
        let lstm = LstmCell::new(
            &mut rng,
            &[self.visual.output_dim(), self.graph.output],
            self.hidden,
            device,
        );
        let heads = Heads::new(&mut rng, self.hidden, device);
        let graph = self.graph.init(graph, &mut rng, device);
        MjolnirR {
            visual,
            graph,
            lstm,
            heads,
            config: self.clone(),
        }
    }

    pub(crate) fn layout(&self) -> InputLayout {
        InputLayout {
            nodes: self.graph.nodes,
            ..self.visual.layout()
        }
    }

    pub(crate) fn flops(&self) -> Flops {
        self.visual.flops()
            + self.graph.flops()
            + LstmCell::flops(&[self.visual.output_dim(), self.graph.output], self.hidden)
            + Heads::flops(self.hidden)
    }
}

/// MJOLNIR-R: A3C's visual branch concatenated with MJOLNIR-O's graph embedding (the node
/// state itself is not fed to the LSTM).
#[derive(Module, Debug)]
pub struct MjolnirR {
    pub(crate) visual: VisualBranch,
    pub(crate) graph: ObjectGraph,
    pub(crate) lstm: LstmCell,
    pub(crate) heads: Heads,
    #[module(skip)]
    pub(crate) config: MjolnirRConfig,
}

impl MjolnirR {
    /// The configuration the model was built from.
    pub fn config(&self) -> &MjolnirRConfig {
        &self.config
    }
}

impl RecurrentCore for MjolnirR {
    type Pre = GraphPre;
    const RECURRENT_BLOCK: Option<usize> = Some(0);

    fn model_info(&self) -> ModelInfo {
        ModelInfo {
            layout: self.config.layout(),
            hidden: self.config.hidden,
            flops: self.config.flops(),
        }
    }

    fn precompute(&self, x: &InputTensors) -> GraphPre {
        let objstate = x.objstate.clone().expect("object state inputs");
        GraphPre {
            visual: VisualPre::new(&self.visual, x),
            graph: self.lstm.project(1, self.graph.forward(objstate)),
        }
    }

    fn encode(&self, pre: GraphPre, probs: Tensor<2>) -> LstmInput {
        graph_input(&self.visual, pre, probs)
    }

    fn lstm(&self) -> &LstmCell {
        &self.lstm
    }

    fn heads(&self) -> &Heads {
        &self.heads
    }
}

impl ModelConfig for MjolnirRConfig {
    type Model = MjolnirR;
    const NEEDS_PRIORS: bool = true;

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
        self.layout()
    }

    fn depth_scale(&self) -> f32 {
        self.visual.depth_scale
    }

    fn build_model(&self, priors: &Priors, device: &Device) -> Result<MjolnirR> {
        self.init(priors, device)
    }

    fn build_shell(&self, device: &Device) -> MjolnirR {
        self.build(None, device)
    }

    fn config_of(model: &MjolnirR) -> &Self {
        model.config()
    }
}

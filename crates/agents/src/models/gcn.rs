//! The GCN / "scene priors" baseline as implemented in SAVN's `models/gcn.py` (docs/PROTOCOL.md §4.2).

use burn::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::blocks::{
    Flops, Heads, LstmCell, SceneGraph, SceneGraphConfig, VisualBranch, VisualConfig,
};
use crate::inputs::InputLayout;
use crate::kinds::{ModelConfig, Preset};
use crate::model::ModelInfo;
use crate::models::a3c::VisualPre;
use crate::priors::{Graph, Priors};
use crate::recurrent::{Activations, InputTensors, LstmInput, RecurrentCore};
use crate::{Error, Result};

/// Sizes of [`Gcn`].
#[derive(Config, Debug, PartialEq)]
pub struct GcnConfig {
    /// The visual branch (as A3C's).
    #[config(default = "VisualConfig::new()")]
    pub visual: VisualConfig,
    /// The graph network.
    #[config(default = "SceneGraphConfig::new()")]
    pub graph: SceneGraphConfig,
    /// LSTM hidden size, reference 512.
    #[config(default = 512)]
    pub hidden: usize,
    /// Seed of the weight initialisation.
    #[config(default = 1)]
    pub seed: u64,
}

impl GcnConfig {
    /// The reference sizes (LSTM 3136 + 512 → 512, graph 1024 wide).
    pub fn paper() -> Self {
        Self::new()
    }

    /// The CPU preset: compact visual branch, 32-wide word and view embeddings (node features
    /// 64), 32-wide graph convolutions, 64-d graph embedding, LSTM 64.
    pub fn compact() -> Self {
        Self::new()
            .with_visual(VisualConfig::compact())
            .with_graph(
                SceneGraphConfig::new()
                    .with_embed(32)
                    .with_hidden(32)
                    .with_output(64),
            )
            .with_hidden(64)
    }

    /// Builds the model from the priors' graph.
    ///
    /// # Errors
    /// Never for the built-in graphs; kept fallible for user graphs of another size.
    pub fn init(&self, priors: &Priors, device: &Device) -> Result<Gcn> {
        let g = priors.graph(self.graph.graph);
        if g.len() != self.graph.graph.nodes() {
            return Err(Error::Config(format!(
                "graph of {} nodes, expected {}",
                g.len(),
                self.graph.graph.nodes()
            )));
        }
        Ok(self.build(Some(&g), device))
    }

    /// The model with zero graph constants, to be overwritten by a checkpoint.
    pub(crate) fn build(&self, graph: Option<&Graph>, device: &Device) -> Gcn {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let visual = self.visual.init(&mut rng, device);
        let lstm = LstmCell::new(
            &mut rng,
            &[self.visual.output_dim(), self.graph.output],
            self.hidden,
            device,
        );
        let heads = Heads::new(&mut rng, self.hidden, device);
        let graph = self
            .graph
            .init(self.visual.channels, graph, &mut rng, device);
        Gcn {
            visual,
            graph,
            lstm,
            heads,
            config: self.clone(),
        }
    }

    pub(crate) fn flops(&self) -> Flops {
        let blocks = [self.visual.output_dim(), self.graph.output];
        self.visual.flops()
            + self.graph.flops(self.visual.channels)
            + LstmCell::flops(&blocks, self.hidden)
            + Heads::flops(self.hidden)
    }
}

/// Scene priors: A3C's visual branch, plus a graph embedding of the object graph whose node
/// features are word embeddings and (broadcast) view features; both feed the LSTM.
///
/// View features: the mean over the 49 cells of the input map (the fraction of the view each
/// node type covers, "other", scaled depth), a substitute for the reference's
/// `sigmoid(fc(avgpool(ResNet-18)))` ImageNet scores (see `docs/MODELS.md`).
#[derive(Module, Debug)]
pub struct Gcn {
    pub(crate) visual: VisualBranch,
    pub(crate) graph: SceneGraph,
    pub(crate) lstm: LstmCell,
    pub(crate) heads: Heads,
    #[module(skip)]
    pub(crate) config: GcnConfig,
}

impl Gcn {
    /// The configuration the model was built from.
    pub fn config(&self) -> &GcnConfig {
        &self.config
    }
}

/// Visual activations plus the graph embedding's LSTM projection `[R, 4H]`.
#[derive(Clone)]
pub(crate) struct GraphPre {
    pub(crate) visual: VisualPre,
    pub(crate) graph: Tensor<2>,
}

impl Activations for GraphPre {
    fn narrow(&self, start: usize, len: usize) -> Self {
        GraphPre {
            visual: self.visual.narrow(start, len),
            graph: self.graph.clone().narrow(0, start, len),
        }
    }

    fn constant(&self) -> Self {
        GraphPre {
            visual: self.visual.constant(),
            graph: self.graph.clone().without_autodiff(),
        }
    }
}

/// The LSTM input shared by GCN and MJOLNIR-R: the visual branch's step (the recurrent
/// block 0) plus the graph embedding's projection.
pub(crate) fn graph_input(visual: &VisualBranch, pre: GraphPre, probs: Tensor<2>) -> LstmInput {
    let v = visual.step(pre.visual.pre, probs, pre.visual.mask2);
    LstmInput {
        recurrent: Some(v.x),
        projected: Some(pre.graph),
    }
}

impl RecurrentCore for Gcn {
    type Pre = GraphPre;
    const RECURRENT_BLOCK: Option<usize> = Some(0);

    fn model_info(&self) -> ModelInfo {
        ModelInfo {
            layout: self.config.visual.layout(),
            hidden: self.config.hidden,
            flops: self.config.flops(),
        }
    }

    fn precompute(&self, x: &InputTensors) -> GraphPre {
        let visual = x.visual.clone().expect("visual inputs");
        let [r, _, c] = visual.dims();
        let view = visual.mean_dim(1).reshape([r, c]);
        GraphPre {
            visual: VisualPre::new(&self.visual, x),
            graph: self.lstm.project(1, self.graph.forward(view)),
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

impl ModelConfig for GcnConfig {
    type Model = Gcn;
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
        self.visual.layout()
    }

    fn depth_scale(&self) -> f32 {
        self.visual.depth_scale
    }

    fn build_model(&self, priors: &Priors, device: &Device) -> Result<Gcn> {
        self.init(priors, device)
    }

    fn build_shell(&self, device: &Device) -> Gcn {
        self.build(None, device)
    }

    fn config_of(model: &Gcn) -> &Self {
        model.config()
    }
}

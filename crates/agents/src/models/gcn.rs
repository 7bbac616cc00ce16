//! The GCN / "scene priors" baseline as implemented in SAVN's `models/gcn.py` (protocol §4.2).

use burn::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::blocks::{
    Flops, Heads, LstmCell, SceneGraph, SceneGraphConfig, VisualBranch, VisualConfig,
};
use crate::inputs::{InputLayout, Inputs, Rollout};
use crate::model::{
    self, ActorCritic, InputTensors, ModelInfo, PolicyOutput, Recurrent, RecurrentState, Unrolled,
};
use crate::models::a3c::VisualPre;
use crate::priors::{Graph, Priors};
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

impl GraphPre {
    pub(crate) fn narrow(&self, start: usize, len: usize) -> Self {
        GraphPre {
            visual: self.visual.narrow(start, len),
            graph: self.graph.clone().narrow(0, start, len),
        }
    }

    pub(crate) fn constant(&self) -> Self {
        GraphPre {
            visual: self.visual.constant(),
            graph: self.graph.clone().without_autodiff(),
        }
    }
}

/// The visual + graph recurrent step shared by GCN and MJOLNIR-R.
pub(crate) fn graph_step(
    visual: &VisualBranch,
    lstm: &LstmCell,
    heads: &Heads,
    pre: GraphPre,
    state: RecurrentState,
    carrier: Option<Tensor<2>>,
) -> (Tensor<2>, RecurrentState, Option<Tensor<2>>) {
    let v = visual.step(pre.visual.pre, state.probs, pre.visual.mask2);
    let xproj = lstm.project_recurrent(0, v.x.clone(), carrier.is_some()) + pre.graph;
    let gates = lstm.gates_deferred(xproj, state.h, carrier);
    let s = LstmCell::cell(gates, state.c);
    let logits = heads.actor.forward(s.h.clone());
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

impl Recurrent for Gcn {
    type Pre = GraphPre;

    fn layout(&self) -> InputLayout {
        self.config.visual.layout()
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

    fn narrow(pre: &GraphPre, start: usize, len: usize) -> GraphPre {
        pre.narrow(start, len)
    }

    fn constant(pre: &GraphPre) -> GraphPre {
        pre.constant()
    }

    fn step(
        &self,
        pre: GraphPre,
        state: RecurrentState,
        carrier: Option<Tensor<2>>,
    ) -> (Tensor<2>, RecurrentState, Option<Tensor<2>>) {
        graph_step(&self.visual, &self.lstm, &self.heads, pre, state, carrier)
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

impl ActorCritic for Gcn {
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

//! Layers shared by the models: the visual branch of SAVN's `BaseModel`, a hand-written LSTM
//! cell, the actor-critic heads and the two graph networks.

use burn::module::Param;
use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid, tanh};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::init;
use crate::priors::{GLOVE_DIM, Graph};

/// Cells of the 7×7 map.
pub(crate) const CELLS: usize = perception::CELLS;

/// Number of actions (`scene_core::NUM_ACTIONS`).
pub const NUM_ACTIONS: usize = scene_core::NUM_ACTIONS;

/// Floating-point operations of a forward step: a part paid per batch row and a part paid once
/// per call whatever the batch (graph terms that depend only on parameters).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Flops {
    /// Per environment (batch row).
    pub per_row: u64,
    /// Per forward call.
    pub per_call: u64,
}

impl Flops {
    /// A product of an `m×k` and a `k×n` matrix (2·m·k·n operations) per row.
    pub(crate) fn row_mm(m: usize, k: usize, n: usize) -> Self {
        Flops {
            per_row: 2 * (m * k * n) as u64,
            per_call: 0,
        }
    }

    /// A product per call.
    pub(crate) fn call_mm(m: usize, k: usize, n: usize) -> Self {
        Flops {
            per_row: 0,
            per_call: 2 * (m * k * n) as u64,
        }
    }

    /// Operations of one step of `batch` environments, per environment.
    pub fn per_env(&self, batch: usize) -> f64 {
        self.per_row as f64 + self.per_call as f64 / batch.max(1) as f64
    }
}

impl std::ops::Add for Flops {
    type Output = Flops;
    fn add(self, o: Flops) -> Flops {
        Flops {
            per_row: self.per_row + o.per_row,
            per_call: self.per_call + o.per_call,
        }
    }
}

/// Sizes of the visual branch of SAVN's `BaseModel` (docs/PROTOCOL.md §4.1), whose input is the
/// perception crate's 7×7 semantic map instead of ResNet-18 features.
#[derive(Config, Debug, PartialEq)]
pub struct VisualConfig {
    /// Channels `C` of the input map (perception: 101 nodes + "other" + depth).
    #[config(default = 103)]
    pub channels: usize,
    /// Output channels of `conv1` (1×1), reference 64.
    #[config(default = 64)]
    pub conv_width: usize,
    /// Width of the target (GloVe) embedding, reference 64.
    #[config(default = 64)]
    pub target_width: usize,
    /// Width of the previous-action embedding, reference 10.
    #[config(default = 10)]
    pub action_width: usize,
    /// Output channels of the pointwise convolution, reference 64 (the LSTM input is
    /// `49 · pointwise_width`, reference 3136).
    #[config(default = 64)]
    pub pointwise_width: usize,
    /// Dropout probability after `conv1` and after the pointwise convolution, reference 0.25.
    #[config(default = 0.25)]
    pub dropout: f64,
    /// Factor the encoder applies to perception's depth channel (metres).
    #[config(default = 0.2)]
    pub depth_scale: f32,
}

impl VisualConfig {
    /// Width of the flattened output (`49 · pointwise_width`).
    pub fn output_dim(&self) -> usize {
        CELLS * self.pointwise_width
    }

    pub(crate) fn init(&self, rng: &mut impl Rng, device: &Device) -> VisualBranch {
        let (c, v, te, ae, p) = (
            self.channels,
            self.conv_width,
            self.target_width,
            self.action_width,
            self.pointwise_width,
        );
        let gain = std::f32::consts::SQRT_2;
        // The pointwise conv (138 → 64 in the reference) is split into three blocks by input
        // (conv1 channels, tiled target, tiled action) with the fans of the whole layer.
        let pw_in = v + te + ae;
        VisualBranch {
            conv1: init::weights_init(rng, c, v, (c, v), gain, true).into_linear(device),
            embed_glove: init::weights_init(rng, GLOVE_DIM, te, (GLOVE_DIM, te), 1.0, true)
                .into_linear(device),
            embed_action: init::weights_init(rng, NUM_ACTIONS, ae, (NUM_ACTIONS, ae), 1.0, true)
                .into_linear(device),
            pw_visual: init::weights_init(rng, v, p, (pw_in, p), 1.0, true).into_linear(device),
            pw_target: init::weights_init(rng, te, p, (pw_in, p), 1.0, false).into_linear(device),
            pw_action: init::weights_init(rng, ae, p, (pw_in, p), 1.0, false).into_linear(device),
        }
    }

    pub(crate) fn flops(&self) -> Flops {
        let p = self.pointwise_width;
        Flops::row_mm(CELLS, self.channels, self.conv_width)
            + Flops::row_mm(1, GLOVE_DIM, self.target_width)
            + Flops::row_mm(1, NUM_ACTIONS, self.action_width)
            + Flops::row_mm(CELLS, self.conv_width, p)
            + Flops::row_mm(1, self.target_width + self.action_width, p)
    }
}

/// conv1 → ReLU → dropout; target and previous-action embeddings; the pointwise convolution
/// over their concatenation → ReLU → dropout. The pointwise convolution is computed as the
/// sum of its three input blocks, so the tiled target and action terms cost one `[B, 64]`
/// product instead of 49.
#[derive(Module, Debug)]
pub struct VisualBranch {
    pub(crate) conv1: Linear,
    pub(crate) embed_glove: Linear,
    pub(crate) embed_action: Linear,
    pub(crate) pw_visual: Linear,
    pub(crate) pw_target: Linear,
    pub(crate) pw_action: Linear,
}

/// What one recurrent step of the visual branch produces.
pub(crate) struct VisualStep {
    /// Flattened output `[B, 49·P]` (the LSTM input).
    pub(crate) x: Tensor<2>,
    /// Pre-activation of the pointwise convolution `[B, 49, P]`.
    pub(crate) q: Tensor<3>,
    /// Pre-activation of the action embedding `[B, Ae]`.
    pub(crate) a_pre: Tensor<2>,
}

impl VisualBranch {
    /// The part that does not depend on the recurrent state, for any number of rows:
    /// `pw_visual(drop(relu(conv1(s)))) + pw_target(relu(embed_glove(t)))`, `[R, 49, P]`.
    pub(crate) fn precompute(
        &self,
        visual: Tensor<3>,
        target: Tensor<2>,
        mask1: Option<Tensor<3>>,
    ) -> Tensor<3> {
        // 1×1 convolutions as one matrix product over all `R·49` cells.
        let [r, cells, c] = visual.dims();
        let mut v = relu(self.conv1.forward(visual.reshape([r * cells, c])));
        if let Some(m) = mask1 {
            let w = m.dims()[2];
            v = v * m.reshape([r * cells, w]);
        }
        let g = relu(self.embed_glove.forward(target));
        let gt = self.pw_target.forward(g);
        let pv = self.pw_visual.forward(v);
        let p = pv.dims()[1];
        pv.reshape([r, cells, p]) + gt.unsqueeze_dim::<3>(1)
    }

    /// The recurrent part: adds the previous-action term and applies ReLU and dropout.
    pub(crate) fn step(
        &self,
        pre: Tensor<3>,
        probs: Tensor<2>,
        mask2: Option<Tensor<3>>,
    ) -> VisualStep {
        let a_pre = self.embed_action.forward(probs);
        let a = relu(a_pre.clone());
        let q = pre + self.pw_action.forward(a).unsqueeze_dim::<3>(1);
        let mut r = relu(q.clone());
        if let Some(m) = mask2 {
            r = r * m;
        }
        let [b, cells, p] = r.dims();
        VisualStep {
            x: r.reshape([b, cells * p]),
            q,
            a_pre,
        }
    }
}

/// An `LSTMCell` written as matrix products (docs/BURN.md §3: faster than burn's `Lstm` for one
/// step at a time). The input-to-hidden matrix is split into blocks by input part (the first
/// block carries `bias_ih`), so parts that do not depend on the recurrent state can be
/// projected for all steps of a rollout at once. PyTorch's gate order (i, f, g, o).
#[derive(Module, Debug)]
pub struct LstmCell {
    pub(crate) inputs: Vec<Linear>,
    pub(crate) hh: Linear,
}

/// Gates and states of one LSTM step.
pub(crate) struct LstmStep {
    pub(crate) h: Tensor<2>,
    pub(crate) c: Tensor<2>,
    pub(crate) i: Tensor<2>,
    pub(crate) f: Tensor<2>,
    pub(crate) g: Tensor<2>,
    pub(crate) o: Tensor<2>,
}

impl LstmCell {
    pub(crate) fn new(
        rng: &mut impl Rng,
        blocks: &[usize],
        hidden: usize,
        device: &Device,
    ) -> Self {
        let inputs = blocks
            .iter()
            .enumerate()
            .map(|(k, d)| init::lstm_weights(rng, *d, hidden, k == 0).into_linear(device))
            .collect();
        let hh = init::lstm_weights(rng, hidden, hidden, true).into_linear(device);
        LstmCell { inputs, hh }
    }

    /// Input projection of block `k` (with `bias_ih` for block 0).
    pub(crate) fn project<const D: usize>(&self, k: usize, x: Tensor<D>) -> Tensor<D> {
        self.inputs[k].forward(x)
    }

    /// Gates pre-activation from the summed input projections.
    pub(crate) fn gates(&self, xproj: Tensor<2>, h: Tensor<2>) -> Tensor<2> {
        xproj + self.hh.forward(h)
    }

    /// Input projection of block `k` of a recurrent input; with `deferred`, the weight is used
    /// as a constant (its gradient then flows through the carrier of
    /// [`Self::gates_deferred`]). `without_autodiff`, not `detach`: a detached parameter is a
    /// new leaf that still requires a gradient, whose outer products burn would compute and
    /// discard at every step.
    pub(crate) fn project_recurrent(&self, k: usize, x: Tensor<2>, deferred: bool) -> Tensor<2> {
        if !deferred {
            return self.project(k, x);
        }
        let l = &self.inputs[k];
        let y = x.matmul(l.weight.val().without_autodiff());
        match &l.bias {
            Some(b) => y + b.val().unsqueeze_dim::<2>(0),
            None => y,
        }
    }

    /// [`Self::gates`], or with a carrier: `W_hh` used detached and the carrier (value zero)
    /// added, which carries the gradient of `W_hh` and of the deferred input block.
    pub(crate) fn gates_deferred(
        &self,
        xproj: Tensor<2>,
        h: Tensor<2>,
        carrier: Option<Tensor<2>>,
    ) -> Tensor<2> {
        match carrier {
            None => self.gates(xproj, h),
            Some(c) => {
                let hh = h.matmul(self.hh.weight.val().without_autodiff());
                let hh = match &self.hh.bias {
                    Some(b) => hh + b.val().unsqueeze_dim::<2>(0),
                    None => hh,
                };
                xproj + hh + c
            }
        }
    }

    /// The cell update from pre-activation gates.
    pub(crate) fn cell(gates: Tensor<2>, c: Tensor<2>) -> LstmStep {
        let mut parts = gates.chunk(4, 1).into_iter();
        let mut next = || parts.next().expect("four gates");
        let i = sigmoid(next());
        let f = sigmoid(next());
        let g = tanh(next());
        let o = sigmoid(next());
        let c = f.clone() * c + i.clone() * g.clone();
        let h = o.clone() * tanh(c.clone());
        LstmStep { h, c, i, f, g, o }
    }

    pub(crate) fn flops(blocks: &[usize], hidden: usize) -> Flops {
        let d: usize = blocks.iter().sum();
        Flops::row_mm(1, d + hidden, 4 * hidden)
    }
}

/// Actor (logits over the six actions) and critic (value) heads over the LSTM output.
#[derive(Module, Debug)]
pub struct Heads {
    pub(crate) actor: Linear,
    pub(crate) critic: Linear,
}

impl Heads {
    pub(crate) fn new(rng: &mut impl Rng, hidden: usize, device: &Device) -> Self {
        Heads {
            actor: init::norm_rows(rng, hidden, NUM_ACTIONS, 0.01).into_linear(device),
            critic: init::norm_rows(rng, hidden, 1, 1.0).into_linear(device),
        }
    }

    pub(crate) fn flops(hidden: usize) -> Flops {
        Flops::row_mm(1, hidden, NUM_ACTIONS + 1)
    }
}

/// Sizes of the "scene priors" graph network of SAVN's `models/gcn.py` (docs/PROTOCOL.md §4.2).
#[derive(Config, Debug, PartialEq)]
pub struct SceneGraphConfig {
    /// Which object graph (default: SAVN's 83 nodes with the substitute adjacency).
    #[config(default = "crate::priors::GraphKind::Savn83")]
    pub graph: crate::priors::GraphKind,
    /// Width of the word and view embeddings, reference 512 (node features are `2·embed`).
    #[config(default = 512)]
    pub embed: usize,
    /// Width of the first two graph convolutions, reference 1024.
    #[config(default = 1024)]
    pub hidden: usize,
    /// Width of the graph embedding fed to the LSTM (`final_mapping`), reference 512.
    #[config(default = 512)]
    pub output: usize,
}

impl SceneGraphConfig {
    pub(crate) fn init(
        &self,
        view_dim: usize,
        graph: Option<&Graph>,
        rng: &mut impl Rng,
        device: &Device,
    ) -> SceneGraph {
        let n = self.graph.nodes();
        let (e, k) = (self.embed, self.hidden);
        let td =
            |rng: &mut _, i, o, fan, b| init::torch_default(rng, i, o, fan, b).into_linear(device);
        let (adj, glove) = graph_params(graph, n, device);
        SceneGraph {
            adj,
            glove,
            word_embed: td(rng, GLOVE_DIM, e, GLOVE_DIM, true),
            class_embed: td(rng, view_dim, e, view_dim, true),
            w0_class: td(rng, e, k, 2 * e, false),
            w0_word: td(rng, e, k, 2 * e, false),
            w1: td(rng, k, k, k, false),
            w2: td(rng, k, 1, k, false),
            final_mapping: td(rng, n, self.output, n, true),
        }
    }

    pub(crate) fn flops(&self, view_dim: usize) -> Flops {
        let n = self.graph.nodes();
        let (e, k) = (self.embed, self.hidden);
        Flops::row_mm(1, view_dim, e)
            + Flops::row_mm(1, e, k)
            + Flops::row_mm(n, n, k)
            + Flops::row_mm(n, k, k)
            + Flops::row_mm(n, n, k)
            + Flops::row_mm(n, k, 1)
            + Flops::row_mm(1, n, self.output)
            + Flops::call_mm(n, GLOVE_DIM, e)
            + Flops::call_mm(n, e, k)
            + Flops::call_mm(n, n, k)
    }
}

fn graph_params(
    graph: Option<&Graph>,
    n: usize,
    device: &Device,
) -> (Param<Tensor<2>>, Param<Tensor<2>>) {
    match graph {
        Some(g) => {
            assert_eq!(g.len(), n, "the graph has the configured node count");
            (
                init::param(g.normalized.clone(), [n, n], device),
                init::frozen(g.glove.clone(), [n, GLOVE_DIM], device),
            )
        }
        // A shell for loading a checkpoint: values come from the record.
        None => (
            init::param(vec![0.0; n * n], [n, n], device),
            init::frozen(vec![0.0; n * GLOVE_DIM], [n, GLOVE_DIM], device),
        ),
    }
}

/// Scene priors: node features `[view embedding (broadcast) ‖ word embedding]`, three graph
/// convolutions `X ← ReLU(Â X W)` (1024, 1024, 1), then `final_mapping` (n → 512).
///
/// The first convolution is computed exactly but cheaply: its input's view half is the same
/// row for every node, so `Â X W0 = (Â 1) ⊗ (v W0_view) + Â (E W0_word)`, and the second term
/// depends only on parameters.
#[derive(Module, Debug)]
pub struct SceneGraph {
    /// The normalised adjacency, trainable (as the reference's `nn.Parameter`).
    pub(crate) adj: Param<Tensor<2>>,
    /// Node GloVe vectors `[n, 300]`, frozen.
    pub(crate) glove: Param<Tensor<2>>,
    pub(crate) word_embed: Linear,
    pub(crate) class_embed: Linear,
    pub(crate) w0_class: Linear,
    pub(crate) w0_word: Linear,
    pub(crate) w1: Linear,
    pub(crate) w2: Linear,
    pub(crate) final_mapping: Linear,
}

impl SceneGraph {
    /// Graph embedding `[R, output]` from view features `[R, view_dim]`.
    pub(crate) fn forward(&self, view: Tensor<2>) -> Tensor<2> {
        let a = self.adj.val();
        let [n, _] = a.dims();
        let rows = view.dims()[0];
        let s = a.clone().sum_dim(1).unsqueeze_dim::<3>(0); // [1, n, 1]
        let we = self.word_embed.forward(self.glove.val());
        let aw = a
            .clone()
            .matmul(self.w0_word.forward(we))
            .unsqueeze_dim::<3>(0); // [1, n, K]
        let cw = self
            .w0_class
            .forward(self.class_embed.forward(view))
            .unsqueeze_dim::<3>(1);
        let l1 = relu(s * cw + aw); // [R, n, K]
        let a3 = a.unsqueeze_dim::<3>(0);
        let l2 = relu(self.w1.forward(a3.clone().matmul(l1)));
        let l3 = relu(self.w2.forward(a3.matmul(l2))); // [R, n, 1]
        self.final_mapping.forward(l3.reshape([rows, n]))
    }
}

/// Sizes of MJOLNIR's object graph network (`models/mjolnir_o.py`, docs/PROTOCOL.md §4.4).
#[derive(Config, Debug, PartialEq)]
pub struct ObjectGraphConfig {
    /// Graph nodes (MJOLNIR's 101).
    #[config(default = 101)]
    pub nodes: usize,
    /// Width of the first two graph convolutions (reference `n + 300` = 401).
    #[config(default = 401)]
    pub hidden: usize,
    /// Width of the third graph convolution, concatenated with the 5-column node state
    /// (reference 5).
    #[config(default = 5)]
    pub features: usize,
    /// Width of the graph embedding (`final_mapping`), reference 512.
    #[config(default = 512)]
    pub output: usize,
}

impl ObjectGraphConfig {
    pub(crate) fn init(
        &self,
        graph: Option<&Graph>,
        rng: &mut impl Rng,
        device: &Device,
    ) -> ObjectGraph {
        let n = self.nodes;
        let k = self.hidden;
        let cols = crate::inputs::OBJSTATE_COLS;
        let td =
            |rng: &mut _, i, o, fan, b| init::torch_default(rng, i, o, fan, b).into_linear(device);
        let (adj, glove) = graph_params(graph, n, device);
        ObjectGraph {
            adj,
            glove,
            w0_onehot: td(rng, n, k, n + GLOVE_DIM, false),
            w0_glove: td(rng, GLOVE_DIM, k, n + GLOVE_DIM, false),
            w1: td(rng, k, k, k, false),
            w2: td(rng, k, self.features, k, false),
            w3_features: td(rng, self.features, 1, self.features + cols, false),
            w3_state: td(rng, cols, 1, self.features + cols, false),
            final_mapping: td(rng, n, self.output, n, true),
        }
    }

    pub(crate) fn flops(&self) -> Flops {
        let (n, k, f) = (self.nodes, self.hidden, self.features);
        let cols = crate::inputs::OBJSTATE_COLS;
        Flops::row_mm(1, n, k)
            + Flops::row_mm(n, n, k)
            + Flops::row_mm(n, k, k)
            + Flops::row_mm(n, n, k)
            + Flops::row_mm(n, k, f)
            + Flops::row_mm(n, f + cols, 1)
            + Flops::row_mm(n, n, 1)
            + Flops::row_mm(1, n, self.output)
            + Flops::call_mm(n, GLOVE_DIM, k)
            + Flops::call_mm(n, n, k)
    }
}

/// MJOLNIR's graph: `X0 = [class one-hot row (broadcast) ‖ node GloVe]`, three graph
/// convolutions (401, 401, 5), concatenation with the node state, a fourth convolution to one
/// feature per node, then `final_mapping` (n → 512). The first convolution uses the same
/// exact factorisation as [`SceneGraph`].
#[derive(Module, Debug)]
pub struct ObjectGraph {
    /// The normalised adjacency, trainable.
    pub(crate) adj: Param<Tensor<2>>,
    /// Node GloVe vectors `[n, 300]`, frozen.
    pub(crate) glove: Param<Tensor<2>>,
    pub(crate) w0_onehot: Linear,
    pub(crate) w0_glove: Linear,
    pub(crate) w1: Linear,
    pub(crate) w2: Linear,
    pub(crate) w3_features: Linear,
    pub(crate) w3_state: Linear,
    pub(crate) final_mapping: Linear,
}

impl ObjectGraph {
    /// Graph embedding `[R, output]` from the node state `[R, n, 5]`.
    pub(crate) fn forward(&self, objstate: Tensor<3>) -> Tensor<2> {
        let a = self.adj.val();
        let [rows, n, _] = objstate.dims();
        let onehot = objstate.clone().narrow(2, 0, 1).reshape([rows, n]);
        let s = a.clone().sum_dim(1).unsqueeze_dim::<3>(0);
        let ag = a
            .clone()
            .matmul(self.w0_glove.forward(self.glove.val()))
            .unsqueeze_dim::<3>(0);
        let oh = self.w0_onehot.forward(onehot).unsqueeze_dim::<3>(1);
        let l1 = relu(s * oh + ag);
        let a3 = a.unsqueeze_dim::<3>(0);
        let l2 = relu(self.w1.forward(a3.clone().matmul(l1)));
        let l3 = relu(self.w2.forward(a3.clone().matmul(l2)));
        let l4 = relu(a3.matmul(self.w3_features.forward(l3) + self.w3_state.forward(objstate)));
        self.final_mapping.forward(l4.reshape([rows, n]))
    }
}

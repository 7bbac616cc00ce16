//! SAVN, self-adaptive visual navigation (Wortsman et al. 2019; SAVN's `models/savn.py`,
//! `models/tcn.py`, `runners/savn_train.py`; protocol §4.3).
//!
//! # The policy and the learned interaction loss
//! The policy is A3C's ([`A3c`], the same layers and initialisation). Each step records
//! `[h_t ‖ π_t]` (LSTM output and action probabilities, `H + 6` values). Every `window` = 6
//! steps the last six are stacked into `X` (`6 × (H+6)`, the six steps as the **channels** of
//! a 1-D convolution over the `H + 6` features, as the reference does) and the learned loss is
//! `L_int = ‖ lrelu(conv_1(lrelu(conv_0(X)))) ‖₂` with `conv_0` 6 → 10 channels (kernel 2,
//! dilation 1) and `conv_1` 10 → 1 (kernel 2, dilation 2), both causal (padded and chomped),
//! leaky-ReLU slope 0.01 ([`Tcn`]).
//!
//! # The inner loop, written out by hand
//! burn's autodiff is first-order only, so `θ' = θ − α ∇_θ L_int` is computed with tensor
//! expressions of the hand-derived gradient; the outer (meta) gradient of the episode's A3C
//! loss then differentiates through those expressions exactly, second-order terms included,
//! and the loss network's parameters receive their gradient through them (they get none
//! otherwise). The gradient is exact back-propagation through the window's six steps for the
//! **adapted parameters**:
//! - the LSTM cell (`W_ih`, `W_hh`, `b_ih`, `b_hh`) and the actor head (`W_π`, `b_π`);
//! - the critic head is adapted in the reference too but receives no inner gradient there
//!   either (`L_int` does not depend on it);
//! - back-propagation runs through the recurrence (`h`, `c`) and through the previous action
//!   probabilities `π_{t-1}` → action embedding → pointwise convolution → ReLU → dropout →
//!   LSTM input, exactly as autograd does in the reference; the window's first step starts
//!   from the state the previous window left, a constant for these parameters (as in the
//!   reference, whose `autograd.grad` is taken w.r.t. the current parameters only).
//!
//! **Deviation**: the reference adapts every policy parameter; here the feature layers
//! (`conv1`, `embed_glove`, `embed_action`, the pointwise convolution) keep `θ₀` during the
//! episode. They still receive the exact meta-gradient.
//!
//! Each environment (batch row) adapts its own copy of the parameters. An update of a linear
//! map is a sum of six outer products, so it is kept in low-rank form (`W' = W + Σ lᵣ ⊗ rᵣ`)
//! and applied as two thin products, never materialised; this keeps SAVN batchable and cheap
//! at the paper's 3136 × 2048 input matrix.
//!
//! Schedule (`runners/savn_train.py`, `savn_val.py`): a row whose episode has run a multiple of
//! `window` steps, is not done, and has made fewer than `gradient_limit` = 4 updates, updates
//! before its next step (the reference updates right after the sixth step unless the episode
//! ended; waiting for the next step's episode-start flag is the same rule). `inner_lr` = 1e-4.
//! The same adaptation runs at test time (it needs no autodiff).

use std::collections::VecDeque;

use burn::module::Param;
use burn::prelude::*;
use burn::tensor::activation::{leaky_relu, tanh};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::blocks::{CELLS, Flops, LstmCell, NUM_ACTIONS};
use crate::init;
use crate::inputs::{InputLayout, Inputs, Rollout};
use crate::model::{
    self, ActorCritic, Adaptation, InputTensors, ModelInfo, PolicyOutput, Recurrent,
    RecurrentState, Unrolled,
};
use crate::models::a3c::{A3c, A3cConfig, VisualPre};

/// Leaky-ReLU slope of the TCN (PyTorch's default 0.01).
const SLOPE: f64 = 0.01;

/// Sizes and inner-loop settings of [`Savn`].
#[derive(Config, Debug, PartialEq)]
pub struct SavnConfig {
    /// The policy (A3C's sizes and seed).
    #[config(default = "A3cConfig::new()")]
    pub base: A3cConfig,
    /// Steps per inner-loop window (`num_steps`), reference 6; also the TCN's input channels.
    #[config(default = 6)]
    pub window: usize,
    /// Channels of the TCN's first block, reference 10.
    #[config(default = 10)]
    pub tcn_hidden: usize,
    /// Inner-loop updates per episode (`gradient_limit`), reference 4.
    #[config(default = 4)]
    pub gradient_limit: usize,
    /// Inner-loop learning rate (`inner_lr`), reference 1e-4.
    #[config(default = 1e-4)]
    pub inner_lr: f64,
}

impl SavnConfig {
    /// The reference sizes.
    pub fn paper() -> Self {
        Self::new()
    }

    /// A3C's compact policy with the reference's loss network and schedule.
    pub fn compact() -> Self {
        Self::new().with_base(A3cConfig::compact())
    }

    /// Builds the model: the policy exactly as [`A3cConfig::init`] with the same seed, then the
    /// loss network from the same stream.
    pub fn init(&self, device: &Device) -> Savn {
        let mut rng = ChaCha8Rng::seed_from_u64(self.base.seed);
        let base = self.base.build(&mut rng, device);
        let (w, k) = (self.window, self.tcn_hidden);
        let conv = |rng: &mut ChaCha8Rng, i: usize, o: usize| {
            // PyTorch's Conv1d default U(±1/√(in·kernel)) for weights and bias; the TCN is
            // created after `apply(weights_init)` (and its `init_weights` is never called).
            let d = init::torch_default(rng, i, 2 * o, 2 * i, true);
            let (t0, t1) = d.weight.split_at(i * o);
            let bias: Vec<f32> = d.bias.expect("with bias")[..o].to_vec();
            (
                init::param(t0.to_vec(), [o, i], device),
                init::param(t1.to_vec(), [o, i], device),
                init::param(bias, [o], device),
            )
        };
        let (b0_tap0, b0_tap1, b0_bias) = conv(&mut rng, w, k);
        let (b1_tap0, b1_tap1, b1_bias) = conv(&mut rng, k, 1);
        Savn {
            base,
            tcn: Tcn {
                b0_tap0,
                b0_tap1,
                b0_bias,
                b1_tap0,
                b1_tap1,
                b1_bias,
            },
            config: self.clone(),
        }
    }

    /// Operations per step, an upper bound: the policy, the low-rank overlay of
    /// `gradient_limit` updates in force, and one inner update (TCN forward and input gradient,
    /// back-propagation through the window) amortised over its `window` steps.
    pub(crate) fn flops(&self) -> Flops {
        let h = self.base.hidden;
        let d_in = self.base.visual.output_dim();
        let (k, ae, p) = (
            self.window,
            self.base.visual.action_width,
            self.base.visual.pointwise_width,
        );
        let l = h + NUM_ACTIONS;
        let overlay =
            2 * k * ((d_in + 4 * h) + (h + 4 * h) + (h + NUM_ACTIONS)) * self.gradient_limit;
        let tcn = 2 * (2 * self.tcn_hidden * self.window * l + 2 * self.tcn_hidden * l);
        let bptt = k * 2 * (4 * h * (d_in + h) + h * NUM_ACTIONS + p * ae + ae * NUM_ACTIONS);
        let factors = k * 2 * (d_in + 2 * h) * 4 * h / k.max(1);
        let inner = (2 * tcn + bptt + factors) / k.max(1);
        self.base.flops()
            + Flops {
                per_row: (overlay + inner) as u64,
                per_call: 0,
            }
    }
}

/// SAVN's learned interaction loss: two causal 1-D convolutions over `[window, H + 6]`.
///
/// Each kernel-2 convolution is stored as its two taps: `tap1` multiplies `x[l]`, `tap0`
/// multiplies `x[l − d]` (the reference's `weight[:, :, 1]` and `weight[:, :, 0]`).
#[derive(Module, Debug)]
pub struct Tcn {
    pub(crate) b0_tap0: Param<Tensor<2>>,
    pub(crate) b0_tap1: Param<Tensor<2>>,
    pub(crate) b0_bias: Param<Tensor<1>>,
    pub(crate) b1_tap0: Param<Tensor<2>>,
    pub(crate) b1_tap1: Param<Tensor<2>>,
    pub(crate) b1_bias: Param<Tensor<1>>,
}

fn shift_right(x: Tensor<3>, k: usize) -> Tensor<3> {
    let [b, c, l] = x.dims();
    let z = Tensor::zeros([b, c, k], &x.device());
    Tensor::cat(vec![z, x.narrow(2, 0, l - k)], 2)
}

fn shift_left(x: Tensor<3>, k: usize) -> Tensor<3> {
    let [b, c, l] = x.dims();
    let z = Tensor::zeros([b, c, k], &x.device());
    Tensor::cat(vec![x.narrow(2, k, l - k), z], 2)
}

fn lrelu_slope(u: &Tensor<3>) -> Tensor<3> {
    u.clone()
        .greater_elem(0.0)
        .float()
        .mul_scalar(1.0 - SLOPE)
        .add_scalar(SLOPE)
}

impl Tcn {
    fn conv(
        tap0: &Param<Tensor<2>>,
        tap1: &Param<Tensor<2>>,
        bias: &Param<Tensor<1>>,
        x: Tensor<3>,
        d: usize,
    ) -> Tensor<3> {
        let o = bias.dims()[0];
        tap1.val().unsqueeze_dim::<3>(0).matmul(x.clone())
            + tap0.val().unsqueeze_dim::<3>(0).matmul(shift_right(x, d))
            + bias.val().reshape([1, o, 1])
    }

    /// Gradient of the convolution's input from its output gradient.
    fn conv_input_grad(
        tap0: &Param<Tensor<2>>,
        tap1: &Param<Tensor<2>>,
        g: Tensor<3>,
        d: usize,
    ) -> Tensor<3> {
        tap1.val()
            .transpose()
            .unsqueeze_dim::<3>(0)
            .matmul(g.clone())
            + tap0
                .val()
                .transpose()
                .unsqueeze_dim::<3>(0)
                .matmul(shift_left(g, d))
    }

    /// The loss of each row `[B]` for `x` `[B, window, H + 6]`.
    pub(crate) fn loss(&self, x: Tensor<3>) -> Tensor<1> {
        self.loss_and_input_grad(x, false).0
    }

    /// The loss of each row and, when `grad`, its gradient w.r.t. `x`, as tensor expressions
    /// (so that autodiff can differentiate through the gradient).
    pub(crate) fn loss_and_input_grad(
        &self,
        x: Tensor<3>,
        grad: bool,
    ) -> (Tensor<1>, Option<Tensor<3>>) {
        let b = x.dims()[0];
        let u0 = Self::conv(&self.b0_tap0, &self.b0_tap1, &self.b0_bias, x, 1);
        let a0 = leaky_relu(u0.clone(), SLOPE);
        let u1 = Self::conv(&self.b1_tap0, &self.b1_tap1, &self.b1_bias, a0, 2);
        let y = leaky_relu(u1.clone(), SLOPE); // [B, 1, L]
        let norm = y.clone().powi_scalar(2).sum_dims(&[1, 2]).sqrt(); // [B, 1, 1]
        let loss = norm.clone().reshape([b]);
        if !grad {
            return (loss, None);
        }
        let gy = y / norm.clamp_min(1e-12);
        let gu1 = gy * lrelu_slope(&u1);
        let ga0 = Self::conv_input_grad(&self.b1_tap0, &self.b1_tap1, gu1, 2);
        let gu0 = ga0 * lrelu_slope(&u0);
        let gx = Self::conv_input_grad(&self.b0_tap0, &self.b0_tap1, gu0, 1);
        (loss, Some(gx))
    }
}

/// SAVN: A3C's policy adapted during each episode by gradient steps on a learned loss.
#[derive(Module, Debug)]
pub struct Savn {
    pub(crate) base: A3c,
    pub(crate) tcn: Tcn,
    #[module(skip)]
    pub(crate) config: SavnConfig,
}

/// An update of a linear map, `ΔW = Σᵣ leftᵣ ⊗ rightᵣ` per row (`left` `[B, R, in]`,
/// `right` `[B, R, out]`, burn's `x W` convention).
#[derive(Debug, Clone)]
pub(crate) struct LowRank {
    left: Tensor<3>,
    right: Tensor<3>,
}

impl LowRank {
    /// `x ΔW` for `x` `[B, in]`.
    fn apply(&self, x: Tensor<2>) -> Tensor<2> {
        let b = x.dims()[0];
        let out = self.right.dims()[2];
        x.unsqueeze_dim::<3>(1)
            .matmul(self.left.clone().swap_dims(1, 2))
            .matmul(self.right.clone())
            .reshape([b, out])
    }

    /// `g ΔWᵀ` for `g` `[B, out]`.
    fn apply_t(&self, g: Tensor<2>) -> Tensor<2> {
        let b = g.dims()[0];
        let d_in = self.left.dims()[2];
        g.unsqueeze_dim::<3>(1)
            .matmul(self.right.clone().swap_dims(1, 2))
            .matmul(self.left.clone())
            .reshape([b, d_in])
    }

    fn scale_rows(&mut self, keep: &Tensor<3>) {
        self.right = self.right.clone() * keep.clone();
    }

    fn cat(self, other: LowRank) -> LowRank {
        LowRank {
            left: Tensor::cat(vec![self.left, other.left], 1),
            right: Tensor::cat(vec![self.right, other.right], 1),
        }
    }

    /// Removes rank terms `start..start + len`.
    fn drop_terms(self, start: usize, len: usize) -> LowRank {
        let r = self.left.dims()[1];
        let cut = |t: Tensor<3>| {
            let mut parts = Vec::new();
            if start > 0 {
                parts.push(t.clone().narrow(1, 0, start));
            }
            if start + len < r {
                parts.push(t.narrow(1, start + len, r - start - len));
            }
            Tensor::cat(parts, 1)
        };
        LowRank {
            left: cut(self.left),
            right: cut(self.right),
        }
    }

    fn map(self, f: impl Fn(Tensor<3>) -> Tensor<3>) -> Self {
        LowRank {
            left: f(self.left),
            right: f(self.right),
        }
    }

    /// The dense update summed over rows, `[in, out]`.
    fn dense_sum(&self) -> Tensor<2> {
        let [_, _, d_in] = self.left.dims();
        let out = self.right.dims()[2];
        self.left
            .clone()
            .swap_dims(1, 2)
            .matmul(self.right.clone())
            .sum_dim(0)
            .reshape([d_in, out])
    }
}

/// The inner-loop updates in force, merged: every update adds `window` rank terms to each
/// adapted matrix, so applying any number of updates costs two thin products per matrix.
#[derive(Debug, Clone)]
pub(crate) struct Overlay {
    /// For each update (oldest first, `window` rank terms each), the rows it still changes.
    blocks: Vec<Vec<bool>>,
    /// Rank terms per update.
    terms: usize,
    ih: LowRank,
    hh: LowRank,
    actor: LowRank,
    /// Change of `b_ih + b_hh` `[B, 4H]`.
    gate_bias: Tensor<2>,
    /// Change of `b_π` `[B, 6]`.
    actor_bias: Tensor<2>,
}

impl Overlay {
    fn merge(self, new: Overlay) -> Overlay {
        let mut blocks = self.blocks;
        blocks.extend(new.blocks);
        Overlay {
            blocks,
            terms: self.terms,
            ih: self.ih.cat(new.ih),
            hh: self.hh.cat(new.hh),
            actor: self.actor.cat(new.actor),
            gate_bias: self.gate_bias + new.gate_bias,
            actor_bias: self.actor_bias + new.actor_bias,
        }
    }

    /// Drops the updates of rows whose episodes restart; `None` when no update is left.
    fn reset_rows(mut self, rows: &[bool], keep: &Tensor<2>) -> Option<Overlay> {
        let touched = self
            .blocks
            .iter()
            .any(|b| b.iter().zip(rows).any(|(alive, r)| *alive && *r));
        if !touched {
            return Some(self);
        }
        for b in &mut self.blocks {
            for (alive, r) in b.iter_mut().zip(rows) {
                *alive &= !*r;
            }
        }
        let keep3 = keep.clone().unsqueeze_dim::<3>(2);
        self.ih.scale_rows(&keep3);
        self.hh.scale_rows(&keep3);
        self.actor.scale_rows(&keep3);
        self.gate_bias = self.gate_bias * keep.clone();
        self.actor_bias = self.actor_bias * keep.clone();
        // Remove updates no row uses any more (newest first, so offsets stay valid).
        for k in (0..self.blocks.len()).rev() {
            if self.blocks[k].iter().all(|a| !*a) {
                if self.blocks.len() == 1 {
                    return None;
                }
                self.blocks.remove(k);
                let (start, len) = (k * self.terms, self.terms);
                self.ih = self.ih.drop_terms(start, len);
                self.hh = self.hh.drop_terms(start, len);
                self.actor = self.actor.drop_terms(start, len);
            }
        }
        Some(self)
    }

    fn map(self, f2: impl Fn(Tensor<2>) -> Tensor<2>, f3: impl Fn(Tensor<3>) -> Tensor<3>) -> Self {
        Overlay {
            blocks: self.blocks,
            terms: self.terms,
            ih: self.ih.map(&f3),
            hh: self.hh.map(&f3),
            actor: self.actor.map(&f3),
            gate_bias: f2(self.gate_bias),
            actor_bias: f2(self.actor_bias),
        }
    }
}

/// What one step leaves for the inner-loop gradient.
#[derive(Debug, Clone)]
pub(crate) struct WindowStep {
    x: Tensor<2>,
    h_prev: Tensor<2>,
    c_prev: Tensor<2>,
    i: Tensor<2>,
    f: Tensor<2>,
    g: Tensor<2>,
    o: Tensor<2>,
    c: Tensor<2>,
    h: Tensor<2>,
    probs: Tensor<2>,
    /// `dropout mask ⊙ 1[pointwise pre-activation > 0]` `[B, 49, P]`.
    k: Tensor<3>,
    /// `1[action embedding pre-activation > 0]` `[B, Ae]`.
    a_mask: Tensor<2>,
}

impl WindowStep {
    fn map(self, f2: impl Fn(Tensor<2>) -> Tensor<2>, f3: impl Fn(Tensor<3>) -> Tensor<3>) -> Self {
        WindowStep {
            x: f2(self.x),
            h_prev: f2(self.h_prev),
            c_prev: f2(self.c_prev),
            i: f2(self.i),
            f: f2(self.f),
            g: f2(self.g),
            o: f2(self.o),
            c: f2(self.c),
            h: f2(self.h),
            probs: f2(self.probs),
            k: f3(self.k),
            a_mask: f2(self.a_mask),
        }
    }
}

/// SAVN's part of the recurrent state.
#[derive(Debug, Clone)]
pub(crate) struct SavnState {
    /// Steps taken in each row's current episode.
    steps: Vec<usize>,
    /// Inner-loop updates made in each row's current episode.
    adapted: Vec<usize>,
    /// The last `window` steps (all rows).
    window: VecDeque<WindowStep>,
    /// The updates in force.
    overlay: Option<Overlay>,
}

impl SavnState {
    pub(crate) fn new(batch: usize) -> Self {
        SavnState {
            steps: vec![0; batch],
            adapted: vec![0; batch],
            window: VecDeque::new(),
            overlay: None,
        }
    }

    pub(crate) fn adaptations(&self) -> &[usize] {
        &self.adapted
    }

    pub(crate) fn reset_rows(&mut self, rows: &[bool], keep: &Tensor<2>) {
        for (b, r) in rows.iter().enumerate() {
            if *r {
                self.steps[b] = 0;
                self.adapted[b] = 0;
            }
        }
        self.overlay = self.overlay.take().and_then(|o| o.reset_rows(rows, keep));
    }

    fn map(self, f2: impl Fn(Tensor<2>) -> Tensor<2>, f3: impl Fn(Tensor<3>) -> Tensor<3>) -> Self {
        SavnState {
            steps: self.steps,
            adapted: self.adapted,
            window: self.window.into_iter().map(|w| w.map(&f2, &f3)).collect(),
            overlay: self.overlay.map(|o| o.map(&f2, &f3)),
        }
    }

    pub(crate) fn without_autodiff(self) -> Self {
        self.map(Tensor::without_autodiff, Tensor::without_autodiff)
    }

    pub(crate) fn detach(self) -> Self {
        self.map(Tensor::detach, Tensor::detach)
    }
}

/// The inner-loop gradient of the adapted parameters, summed over the batch rows, dense, in
/// burn's `[in, out]` layout (for checks and diagnostics; the model never materialises it).
#[derive(Debug, Clone)]
pub struct InnerGradient {
    /// Learned loss of each row `[B]`.
    pub loss: Tensor<1>,
    /// ∂L/∂W_ih `[49·P, 4H]`.
    pub w_ih: Tensor<2>,
    /// ∂L/∂W_hh `[H, 4H]`.
    pub w_hh: Tensor<2>,
    /// ∂L/∂b_ih (= ∂L/∂b_hh) `[4H]`.
    pub b_gates: Tensor<1>,
    /// ∂L/∂W_π `[H, 6]`.
    pub w_actor: Tensor<2>,
    /// ∂L/∂b_π `[6]`.
    pub b_actor: Tensor<1>,
}

/// The per-step factors of the inner gradient of all rows.
struct InnerFactors {
    loss: Tensor<1>,
    /// `[B, K, in]`, `[B, K, H]`, `[B, K, H]`.
    x: Tensor<3>,
    h_prev: Tensor<3>,
    h: Tensor<3>,
    /// ∂L/∂gates `[B, K, 4H]` and ∂L/∂logits `[B, K, 6]`.
    dg: Tensor<3>,
    dz: Tensor<3>,
}

fn stack(ts: Vec<Tensor<2>>) -> Tensor<3> {
    Tensor::stack::<3>(ts, 1)
}

impl Savn {
    /// The configuration the model was built from.
    pub fn config(&self) -> &SavnConfig {
        &self.config
    }

    /// Rows due for an inner-loop update.
    fn due(&self, s: &SavnState) -> Vec<bool> {
        let w = self.config.window;
        s.steps
            .iter()
            .zip(&s.adapted)
            .map(|(steps, adapted)| {
                *steps >= w
                    && steps % w == 0
                    && *adapted < self.config.gradient_limit
                    && *adapted + 1 == steps / w
                    && s.window.len() == w
            })
            .collect()
    }

    /// `g W_effᵀ` for the actor, `W_hh` and `W_ih` of each row.
    fn actor_t(&self, s: &SavnState, dz: Tensor<2>) -> Tensor<2> {
        let base = dz
            .clone()
            .matmul(self.base.heads.actor.weight.val().transpose());
        match &s.overlay {
            Some(o) => base + o.actor.apply_t(dz),
            None => base,
        }
    }

    fn hh_t(&self, s: &SavnState, dg: Tensor<2>) -> Tensor<2> {
        let base = dg
            .clone()
            .matmul(self.base.lstm.hh.weight.val().transpose());
        match &s.overlay {
            Some(o) => base + o.hh.apply_t(dg),
            None => base,
        }
    }

    fn ih_t(&self, s: &SavnState, dg: Tensor<2>) -> Tensor<2> {
        let base = dg
            .clone()
            .matmul(self.base.lstm.inputs[0].weight.val().transpose());
        match &s.overlay {
            Some(o) => base + o.ih.apply_t(dg),
            None => base,
        }
    }

    /// The learned loss input `[B, window, H + 6]` from the window.
    fn loss_input(s: &SavnState) -> Tensor<3> {
        stack(
            s.window
                .iter()
                .map(|w| Tensor::cat(vec![w.h.clone(), w.probs.clone()], 1))
                .collect(),
        )
    }

    /// Hand-written back-propagation of the learned loss through the window.
    fn inner_factors(&self, s: &SavnState) -> InnerFactors {
        let (loss, gx) = self.tcn.loss_and_input_grad(Self::loss_input(s), true);
        let gx = gx.expect("asked for the gradient");
        let steps: Vec<&WindowStep> = s.window.iter().collect();
        let k = steps.len();
        let [b, hidden] = steps[0].h.dims();
        let dev = steps[0].h.device();
        let p = self.config.base.visual.pointwise_width;
        let w_pa_t = self.base.visual.pw_action.weight.val().transpose();
        let w_ea_t = self.base.visual.embed_action.weight.val().transpose();
        let mut dh_next = Tensor::<2>::zeros([b, hidden], &dev);
        let mut dc_next = Tensor::<2>::zeros([b, hidden], &dev);
        let mut dpi_carry = Tensor::<2>::zeros([b, NUM_ACTIONS], &dev);
        let mut dgs = vec![None; k];
        let mut dzs = vec![None; k];
        for t in (0..k).rev() {
            let w = steps[t];
            let g_t = gx
                .clone()
                .narrow(1, t, 1)
                .reshape([b, hidden + NUM_ACTIONS]);
            let dh_direct = g_t.clone().narrow(1, 0, hidden);
            let dpi = g_t.narrow(1, hidden, NUM_ACTIONS) + dpi_carry.clone();
            // Softmax: dz = π ⊙ (dπ − ⟨dπ, π⟩).
            let dz = w.probs.clone() * (dpi.clone() - (dpi * w.probs.clone()).sum_dim(1));
            let dh = dh_direct + self.actor_t(s, dz.clone()) + dh_next;
            let tc = tanh(w.c.clone());
            let d_o = dh.clone() * tc.clone() * w.o.clone() * w.o.clone().neg().add_scalar(1.0);
            let dc = dh * w.o.clone() * tc.powi_scalar(2).neg().add_scalar(1.0) + dc_next;
            let d_i = dc.clone() * w.g.clone() * w.i.clone() * w.i.clone().neg().add_scalar(1.0);
            let d_g = dc.clone() * w.i.clone() * w.g.clone().powi_scalar(2).neg().add_scalar(1.0);
            let d_f =
                dc.clone() * w.c_prev.clone() * w.f.clone() * w.f.clone().neg().add_scalar(1.0);
            let dg = Tensor::cat(vec![d_i, d_f, d_g, d_o], 1);
            dh_next = self.hh_t(s, dg.clone());
            dc_next = dc * w.f.clone();
            if t > 0 {
                // Through the previous step's probabilities: LSTM input → dropout and ReLU of
                // the pointwise convolution → its action block → action embedding ReLU.
                let dx = self.ih_t(s, dg.clone()).reshape([b, CELLS, p]) * w.k.clone();
                let dq = dx.sum_dim(1).reshape([b, p]);
                let da = dq.matmul(w_pa_t.clone()) * w.a_mask.clone();
                dpi_carry = da.matmul(w_ea_t.clone());
            }
            dgs[t] = Some(dg);
            dzs[t] = Some(dz);
        }
        let take = |v: Vec<Option<Tensor<2>>>| {
            stack(v.into_iter().map(|t| t.expect("every step")).collect())
        };
        InnerFactors {
            loss,
            x: stack(steps.iter().map(|w| w.x.clone()).collect()),
            h_prev: stack(steps.iter().map(|w| w.h_prev.clone()).collect()),
            h: stack(steps.iter().map(|w| w.h.clone()).collect()),
            dg: take(dgs),
            dz: take(dzs),
        }
    }

    fn adapt_state(&self, s: &mut SavnState) -> Adaptation {
        let due = self.due(s);
        if !due.iter().any(|d| *d) {
            return Adaptation::default();
        }
        let f = self.inner_factors(s);
        let dev = f.x.device();
        let scale = model::row_mask3(&due, &dev).mul_scalar(-self.config.inner_lr);
        let b = due.len();
        let gate_bias = (f.dg.clone() * scale.clone()).sum_dim(1).mul_scalar(2.0);
        let actor_bias = (f.dz.clone() * scale.clone()).sum_dim(1);
        let gates = gate_bias.dims()[2];
        let update = Overlay {
            blocks: vec![due.clone()],
            terms: self.config.window,
            ih: LowRank {
                left: f.x,
                right: f.dg.clone() * scale.clone(),
            },
            hh: LowRank {
                left: f.h_prev,
                right: f.dg * scale.clone(),
            },
            actor: LowRank {
                left: f.h,
                right: f.dz * scale,
            },
            gate_bias: gate_bias.reshape([b, gates]),
            actor_bias: actor_bias.reshape([b, NUM_ACTIONS]),
        };
        s.overlay = Some(match s.overlay.take() {
            Some(o) => o.merge(update),
            None => update,
        });
        let mut rows = Vec::new();
        for (i, d) in due.iter().enumerate() {
            if *d {
                s.adapted[i] += 1;
                rows.push(i);
            }
        }
        Adaptation {
            rows,
            inner_loss: Some(f.loss),
        }
    }

    /// The learned loss of each row over the current window `[B]` (`None` until `window`
    /// steps were taken).
    pub fn interaction_loss(&self, state: &RecurrentState) -> Option<Tensor<1>> {
        let s = state.savn.as_ref()?;
        (s.window.len() == self.config.window).then(|| self.tcn.loss(Self::loss_input(s)))
    }

    /// The hand-written inner-loop gradient the next update would use, over the current
    /// window and summed over all rows, as dense matrices (`None` until `window` steps were
    /// taken). Used to check the derivation against finite differences.
    pub fn inner_gradient(&self, state: &RecurrentState) -> Option<InnerGradient> {
        let s = state.savn.as_ref()?;
        if s.window.len() != self.config.window {
            return None;
        }
        let f = self.inner_factors(s);
        let lr = |left: &Tensor<3>, right: &Tensor<3>| {
            LowRank {
                left: left.clone(),
                right: right.clone(),
            }
            .dense_sum()
        };
        let gates = f.dg.dims()[2];
        Some(InnerGradient {
            w_ih: lr(&f.x, &f.dg),
            w_hh: lr(&f.h_prev, &f.dg),
            b_gates: f.dg.clone().sum_dims(&[0, 1]).reshape([gates]),
            w_actor: lr(&f.h, &f.dz),
            b_actor: f.dz.sum_dims(&[0, 1]).reshape([NUM_ACTIONS]),
            loss: f.loss,
        })
    }
}

impl Recurrent for Savn {
    type Pre = VisualPre;

    fn layout(&self) -> InputLayout {
        self.config.base.visual.layout()
    }

    fn precompute(&self, x: &InputTensors) -> VisualPre {
        VisualPre::new(&self.base.visual, x)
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
        mut state: RecurrentState,
        carrier: Option<Tensor<2>>,
    ) -> (Tensor<2>, RecurrentState, Option<Tensor<2>>) {
        let batch = state.batch();
        let mut s = state.savn.take().unwrap_or_else(|| SavnState::new(batch));
        self.adapt_state(&mut s);
        let base = &self.base;
        let v = base.visual.step(pre.pre, state.probs, pre.mask2.clone());
        let xproj = base
            .lstm
            .project_recurrent(0, v.x.clone(), carrier.is_some());
        let mut gates = base.lstm.gates_deferred(xproj, state.h.clone(), carrier);
        if let Some(o) = &s.overlay {
            gates =
                gates + o.ih.apply(v.x.clone()) + o.hh.apply(state.h.clone()) + o.gate_bias.clone();
        }
        let l = LstmCell::cell(gates, state.c.clone());
        let mut logits = base.heads.actor.forward(l.h.clone());
        if let Some(o) = &s.overlay {
            logits = logits + o.actor.apply(l.h.clone()) + o.actor_bias.clone();
        }
        let probs = model::probs(&logits);
        let mut k = v.q.greater_elem(0.0).float();
        if let Some(m) = pre.mask2 {
            k = k * m;
        }
        let x = v.x.clone();
        s.window.push_back(WindowStep {
            x: v.x,
            h_prev: state.h,
            c_prev: state.c,
            i: l.i,
            f: l.f,
            g: l.g,
            o: l.o,
            c: l.c.clone(),
            h: l.h.clone(),
            probs: probs.clone(),
            k,
            a_mask: v.a_pre.greater_elem(0.0).float(),
        });
        while s.window.len() > self.config.window {
            s.window.pop_front();
        }
        for n in &mut s.steps {
            *n += 1;
        }
        (
            logits,
            RecurrentState {
                h: l.h,
                c: l.c,
                probs,
                savn: Some(s),
            },
            Some(x),
        )
    }

    fn lstm(&self) -> &LstmCell {
        &self.base.lstm
    }

    fn recurrent_block(&self) -> Option<usize> {
        Some(0)
    }

    fn critic(&self, h: Tensor<2>) -> Tensor<2> {
        self.base.heads.critic.forward(h)
    }
}

impl ActorCritic for Savn {
    fn forward(&self, inputs: &Inputs, state: RecurrentState) -> PolicyOutput {
        model::forward_recurrent(self, inputs, state)
    }

    fn info(&self) -> ModelInfo {
        ModelInfo {
            layout: Recurrent::layout(self),
            hidden: self.config.base.hidden,
            flops: self.config.flops(),
        }
    }

    fn unroll(&self, rollout: &Rollout, state: RecurrentState) -> Unrolled {
        model::unroll_recurrent(self, rollout, state)
    }

    fn adapt(&self, state: &mut RecurrentState) -> Adaptation {
        let batch = state.batch();
        let s = state.savn.get_or_insert_with(|| SavnState::new(batch));
        self.adapt_state(s)
    }

    fn initial_state(&self, batch: usize) -> RecurrentState {
        let mut s = RecurrentState::zeros(batch, self.config.base.hidden, &self.device());
        s.savn = Some(SavnState::new(batch));
        s
    }
}

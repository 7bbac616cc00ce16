//! SAVN, self-adaptive visual navigation (Wortsman et al. 2019; SAVN's `models/savn.py`,
//! `models/tcn.py`, `runners/savn_train.py`; docs/PROTOCOL.md §4.3).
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
//! at the paper's 3136 × 2048 input matrix. The updates in force sit in per-row slots (a row's
//! `k`-th update of its episode in slot `k`), so a step multiplies at most
//! `window · gradient_limit` = 24 rank terms however the rows' episodes are phased; the
//! updates of `W_ih` and `W_hh` have the same right factor (the gates' gradient) and are kept
//! stacked. What back-propagating through a window step needs besides the incoming gradient
//! is computed once per step and kept with it, since up to six updates use each step.
//!
//! Schedule (`runners/savn_train.py`, `savn_val.py`): a row whose episode has run a multiple of
//! `window` steps, is not done, and has made fewer than `gradient_limit` = 4 updates, updates
//! before its next step (the reference updates right after the sixth step unless the episode
//! ended; waiting for the next step's episode-start flag is the same rule). `inner_lr` = 1e-4.
//! The same adaptation runs at test time (it needs no autodiff).
//!
//! # Files
//! `tcn.rs` the loss network, `adaptation.rs` SAVN's part of the recurrent state (window,
//! low-rank updates), `inner_grad.rs` the inner loop and its diagnostics.

mod adaptation;
mod inner_grad;
mod tcn;

use burn::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use inner_grad::InnerGradient;
pub use tcn::Tcn;

use crate::blocks::{Flops, LstmCell, NUM_ACTIONS};
use crate::init;
use crate::inputs::{InputLayout, Inputs, Rollout};
use crate::kinds::{ModelConfig, Preset};
use crate::model::{ActorCritic, Adaptation, ModelInfo, PolicyOutput, RecurrentState, Unrolled};
use crate::models::a3c::{A3c, A3cConfig, VisualPre};
use crate::priors::Priors;
use crate::recurrent::{self, InputTensors, RecurrentStep, Step};
use adaptation::{SavnState, WindowStep};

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

/// SAVN: A3C's policy adapted during each episode by gradient steps on a learned loss.
#[derive(Module, Debug)]
pub struct Savn {
    pub(crate) base: A3c,
    pub(crate) tcn: Tcn,
    #[module(skip)]
    pub(crate) config: SavnConfig,
}

impl Savn {
    /// The configuration the model was built from.
    pub fn config(&self) -> &SavnConfig {
        &self.config
    }
}

/// Not a [`RecurrentCore`](crate::recurrent::RecurrentCore): the step adds the row's updates
/// to the gates and logits and records what the inner loop differentiates through.
impl RecurrentStep for Savn {
    type Pre = VisualPre;

    fn layout(&self) -> InputLayout {
        self.config.base.visual.layout()
    }

    fn precompute(&self, x: &InputTensors) -> VisualPre {
        VisualPre::new(&self.base.visual, x)
    }

    fn step(&self, pre: VisualPre, mut state: RecurrentState, carrier: Option<Tensor<2>>) -> Step {
        let mut s = SavnState::take(&mut state);
        self.adapt_state(&mut s);
        let base = &self.base;
        let v = base.visual.step(pre.pre, state.probs, pre.mask2.clone());
        let xproj = base
            .lstm
            .project_recurrent(0, v.x.clone(), carrier.is_some());
        let mut gates = base.lstm.gates_deferred(xproj, state.h.clone(), carrier);
        if let Some(o) = &s.overlay {
            let xh = Tensor::cat(vec![v.x.clone(), state.h.clone()], 1);
            gates = gates + o.lstm.apply(xh) + o.gate_bias.clone();
        }
        let l = LstmCell::cell(gates, state.c.clone());
        let mut logits = base.heads.actor.forward(l.h.clone());
        if let Some(o) = &s.overlay {
            logits = logits + o.actor.apply(l.h.clone()) + o.actor_bias.clone();
        }
        let probs = recurrent::probs_of(&logits);
        let mut k = v.q.greater_elem(0.0).float();
        if let Some(m) = pre.mask2 {
            k = k * m;
        }
        let x = v.x.clone();
        s.record(
            WindowStep {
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
                factors: None,
            },
            self.config.window,
        );
        let next = RecurrentState {
            h: l.h,
            c: l.c,
            probs,
            extension: None,
        };
        (logits, s.put(next), Some(x))
    }

    fn lstm_cell(&self) -> &LstmCell {
        &self.base.lstm
    }

    fn deferred_block(&self) -> Option<usize> {
        Some(0)
    }

    fn critic(&self, h: Tensor<2>) -> Tensor<2> {
        self.base.heads.critic.forward(h)
    }
}

/// By hand rather than through the blanket impl over `RecurrentCore`: the shared passes plus
/// the inner-loop hook and a state that starts with SAVN's part.
impl ActorCritic for Savn {
    fn forward(&self, inputs: &Inputs, state: RecurrentState) -> PolicyOutput {
        recurrent::forward_recurrent(self, inputs, state)
    }

    fn info(&self) -> ModelInfo {
        ModelInfo {
            layout: RecurrentStep::layout(self),
            hidden: self.config.base.hidden,
            flops: self.config.flops(),
        }
    }

    fn unroll(&self, rollout: &Rollout, state: RecurrentState) -> Unrolled {
        recurrent::unroll_recurrent(self, rollout, state)
    }

    fn adapt(&self, state: &mut RecurrentState) -> Adaptation {
        let mut s = SavnState::take(state);
        let report = self.adapt_state(&mut s);
        state.extension = Some(Box::new(s));
        report
    }

    fn initial_state(&self, batch: usize) -> RecurrentState {
        let s = RecurrentState::zeros(batch, self.config.base.hidden, &self.device());
        SavnState::new(batch).put(s)
    }
}

impl ModelConfig for SavnConfig {
    type Model = Savn;
    const NEEDS_PRIORS: bool = false;

    fn for_preset(preset: Preset) -> Self {
        match preset {
            Preset::Paper => Self::paper(),
            Preset::Compact => Self::compact(),
        }
    }

    fn init_seed(&self) -> u64 {
        self.base.seed
    }

    fn reseed(self, seed: u64) -> Self {
        let base = self.base.clone().with_seed(seed);
        self.with_base(base)
    }

    fn input_layout(&self) -> InputLayout {
        self.base.visual.layout()
    }

    fn depth_scale(&self) -> f32 {
        self.base.visual.depth_scale
    }

    fn build_model(&self, _priors: &Priors, device: &Device) -> crate::Result<Savn> {
        Ok(self.init(device))
    }

    fn build_shell(&self, device: &Device) -> Savn {
        self.init(device)
    }

    fn config_of(model: &Savn) -> &Self {
        model.config()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SAVN's schedule and sizes against the reference's flags (`utils/flag_parser.py` and
    /// `models/savn.py` at SAVN `0ce9300`; docs/PROTOCOL.md §4), written from those sources.
    #[test]
    fn the_paper_preset_is_the_reference_savn() {
        let c = SavnConfig::paper();
        assert_eq!(c.window, 6, "num_steps of the inner loop");
        assert_eq!(c.tcn_hidden, 10, "the loss network's first block");
        assert_eq!(c.gradient_limit, 4, "gradient_limit");
        assert!((c.inner_lr - 1e-4).abs() < 1e-12, "inner_lr");
        assert_eq!(c.base.hidden, 512, "hidden_state_sz");
        assert!((c.base.visual.dropout - 0.25).abs() < 1e-12, "dropout_rate");
        // The compact preset keeps the schedule and changes only the policy's sizes.
        let compact = SavnConfig::compact();
        assert_eq!(
            (compact.window, compact.gradient_limit, compact.tcn_hidden),
            (6, 4, 10)
        );
    }

    /// However the rows' episodes are phased, the updates in force take one slot per update
    /// of the row that has most, never more than `gradient_limit`.
    #[test]
    fn out_of_phase_rows_hold_at_most_gradient_limit_slots() {
        let dev = Device::flex();
        let m = SavnConfig::compact().init(&dev);
        let (batch, limit, window) = (8, m.config.gradient_limit, m.config.window);
        let mut i = Inputs::zeros(m.info().layout, batch);
        for (k, v) in i.visual.iter_mut().enumerate() {
            *v = (k % 13) as f32 * 0.01;
        }
        let mut state = m.initial_state(batch);
        let mut most = 0;
        for t in 0..90 {
            // Row r restarts every 7 + 4r steps (row 7 runs 35-step episodes), out of phase.
            let starts: Vec<bool> = (0..batch).map(|r| t > 0 && t % (7 + 4 * r) == r).collect();
            state.reset_rows(&starts);
            state = m.forward(&i, state).state;
            let s = SavnState::of(&state).expect("SAVN's state");
            let held = s.adapted.iter().copied().max().unwrap_or(0);
            match &s.overlay {
                Some(o) => {
                    assert_eq!(o.slots, held, "step {t}");
                    assert_eq!(o.lstm.left.dims()[1], window * held, "step {t}");
                    assert_eq!(o.actor.right.dims()[1], window * held, "step {t}");
                }
                None => assert_eq!(held, 0, "step {t}"),
            }
            most = most.max(held);
        }
        assert_eq!(most, limit, "some row reached the limit");
    }
}

//! The recurrent core every model shares, and the blanket [`ActorCritic`] implementation
//! over it.
//!
//! Two levels:
//! - [`RecurrentStep`] is what the per-step pass ([`forward_recurrent`]) and the batched
//!   re-forward ([`unroll_recurrent`]) need of a model: state-independent layers over any
//!   number of rows, then one recurrent step.
//! - [`RecurrentCore`] is the smaller trait a model implements when its step is "encode the
//!   step's input, then the shared LSTM cell and actor/critic heads" (A3C, GCN, MJOLNIR-O,
//!   MJOLNIR-R). Every `RecurrentCore` is a `RecurrentStep` and an [`ActorCritic`] (blanket
//!   impls below).
//!
//! SAVN implements `RecurrentStep` and `ActorCritic` itself: its step adds its per-row
//! parameter updates to the gates and logits and records the window its inner loop
//! differentiates through, and it owns its adaptation state (`adapt`, `initial_state`). Its
//! impls do not overlap the blanket ones because `Savn` is not a `RecurrentCore` (both
//! traits and the type are this crate's, so the compiler knows it).

use burn::prelude::*;
use burn::tensor::activation::softmax;

use crate::blocks::{CELLS, Heads, LstmCell};
use crate::inputs::{InputLayout, Inputs, OBJSTATE_COLS, Rollout};
use crate::model::{ActorCritic, ModelInfo, PolicyOutput, RecurrentState, Unrolled};

/// Host inputs as device tensors.
pub(crate) struct InputTensors {
    pub(crate) rows: usize,
    pub(crate) visual: Option<Tensor<3>>,
    pub(crate) target: Option<Tensor<2>>,
    pub(crate) objstate: Option<Tensor<3>>,
    pub(crate) mask1: Option<Tensor<3>>,
    pub(crate) mask2: Option<Tensor<3>>,
}

impl InputTensors {
    pub(crate) fn new(inputs: &Inputs, expected: &InputLayout, device: &Device) -> Self {
        assert_eq!(&inputs.layout, expected, "inputs built for another model");
        inputs.check();
        let l = inputs.layout;
        let r = inputs.rows;
        let t3 = |v: &[f32], s: [usize; 3]| {
            Tensor::<3>::from_data(TensorData::new(v.to_vec(), s), device)
        };
        let visual =
            (l.visual_channels > 0).then(|| t3(&inputs.visual, [r, CELLS, l.visual_channels]));
        let target = (l.target_dim > 0).then(|| {
            Tensor::<2>::from_data(
                TensorData::new(inputs.target.clone(), [r, l.target_dim]),
                device,
            )
        });
        let objstate = (l.nodes > 0).then(|| t3(&inputs.objstate, [r, l.nodes, OBJSTATE_COLS]));
        let (mask1, mask2) = match l.dropout {
            Some(d) if inputs.has_dropout() => {
                // Each row holds its first mask, then its second.
                let (n1, n2) = (CELLS * d.first, CELLS * d.second);
                let mut m1 = Vec::with_capacity(r * n1);
                let mut m2 = Vec::with_capacity(r * n2);
                for row in inputs.dropout.chunks_exact(n1 + n2) {
                    m1.extend_from_slice(&row[..n1]);
                    m2.extend_from_slice(&row[n1..]);
                }
                let t = |v: Vec<f32>, w: usize| {
                    Tensor::<3>::from_data(TensorData::new(v, [r, CELLS, w]), device)
                };
                (Some(t(m1, d.first)), Some(t(m2, d.second)))
            }
            _ => (None, None),
        };
        InputTensors {
            rows: r,
            visual,
            target,
            objstate,
            mask1,
            mask2,
        }
    }
}

/// Narrows an optional row-major tensor to rows `start..start + len`.
pub(crate) fn rows<const D: usize>(
    t: &Option<Tensor<D>>,
    start: usize,
    len: usize,
) -> Option<Tensor<D>> {
    t.as_ref().map(|t| t.clone().narrow(0, start, len))
}

/// State-independent activations of some rows (what [`RecurrentStep::precompute`] gives).
pub(crate) trait Activations: Clone {
    /// Rows `start..start + len`.
    fn narrow(&self, start: usize, len: usize) -> Self;
    /// The activations as constants without autodiff.
    fn constant(&self) -> Self;
}

impl Activations for Tensor<2> {
    fn narrow(&self, start: usize, len: usize) -> Self {
        self.clone().narrow(0, start, len)
    }

    fn constant(&self) -> Self {
        self.clone().without_autodiff()
    }
}

/// What one recurrent step gives: logits `[B, 6]`, the new state (with `probs` = softmax of
/// the logits), and the input of the deferred LSTM block
/// ([`RecurrentStep::deferred_block`]) when there is one.
pub(crate) type Step = (Tensor<2>, RecurrentState, Option<Tensor<2>>);

/// The split every model of this crate implements: state-independent layers over any number
/// of rows, then the recurrent step.
pub(crate) trait RecurrentStep: Module + Sized {
    /// The state-independent activations of some rows.
    type Pre: Activations;
    /// The model's layout.
    fn layout(&self) -> InputLayout;
    /// State-independent layers over all rows.
    fn precompute(&self, x: &InputTensors) -> Self::Pre;
    /// The recurrent step (see [`Step`]). With a `carrier`, the weights of the deferred block
    /// and of `W_hh` are used detached and the carrier is added to the gates (see
    /// [`unroll_recurrent`]).
    fn step(&self, pre: Self::Pre, state: RecurrentState, carrier: Option<Tensor<2>>) -> Step;
    /// The LSTM cell.
    fn lstm_cell(&self) -> &LstmCell;
    /// The LSTM input block whose input depends on the recurrent state (the visual branch's
    /// output, through the previous action), if any.
    fn deferred_block(&self) -> Option<usize>;
    /// Critic over hidden states `[R, H]`.
    fn critic(&self, h: Tensor<2>) -> Tensor<2>;
}

/// A step's LSTM input, as a [`RecurrentCore`] encodes it.
pub(crate) struct LstmInput {
    /// The input of block [`RecurrentCore::RECURRENT_BLOCK`], which depends on the recurrent
    /// state (projected by the core, deferred in the batched re-forward); `None` when the
    /// model has no such block.
    pub(crate) recurrent: Option<Tensor<2>>,
    /// The summed projections `[B, 4H]` of the other blocks, if any.
    pub(crate) projected: Option<Tensor<2>>,
}

/// A model whose step is: encode the step's input (from its precomputed activations and the
/// previous action probabilities), then the shared LSTM cell and actor/critic heads. Gives
/// [`RecurrentStep`] and [`ActorCritic`].
pub(crate) trait RecurrentCore: Module + Sized {
    /// The state-independent activations of some rows.
    type Pre: Activations;
    /// The LSTM block of [`LstmInput::recurrent`] (`None`: the model has none and `recurrent`
    /// is always `None`).
    const RECURRENT_BLOCK: Option<usize>;
    /// Sizes and costs.
    fn model_info(&self) -> ModelInfo;
    /// State-independent layers over all rows.
    fn precompute(&self, x: &InputTensors) -> Self::Pre;
    /// The LSTM input of one step from its activations and the previous step's action
    /// probabilities `[B, 6]`.
    fn encode(&self, pre: Self::Pre, probs: Tensor<2>) -> LstmInput;
    /// The LSTM cell.
    fn lstm(&self) -> &LstmCell;
    /// The actor and critic heads.
    fn heads(&self) -> &Heads;
}

impl<M: RecurrentCore> RecurrentStep for M {
    type Pre = <M as RecurrentCore>::Pre;

    fn layout(&self) -> InputLayout {
        self.model_info().layout
    }

    fn precompute(&self, x: &InputTensors) -> Self::Pre {
        RecurrentCore::precompute(self, x)
    }

    fn step(&self, pre: Self::Pre, state: RecurrentState, carrier: Option<Tensor<2>>) -> Step {
        let RecurrentState {
            h,
            c,
            probs,
            extension,
        } = state;
        let input = self.encode(pre, probs);
        let lstm = RecurrentCore::lstm(self);
        let recurrent = input.recurrent.as_ref().map(|x| {
            let k = M::RECURRENT_BLOCK.expect("a model with a recurrent input names its block");
            lstm.project_recurrent(k, x.clone(), carrier.is_some())
        });
        let xproj = match (recurrent, input.projected) {
            (Some(r), Some(p)) => r + p,
            (r, p) => r.or(p).expect("an LSTM input"),
        };
        let gates = lstm.gates_deferred(xproj, h, carrier);
        let s = LstmCell::cell(gates, c);
        let logits = self.heads().actor.forward(s.h.clone());
        let probs = probs_of(&logits);
        (
            logits,
            RecurrentState {
                h: s.h,
                c: s.c,
                probs,
                extension,
            },
            input.recurrent,
        )
    }

    fn lstm_cell(&self) -> &LstmCell {
        RecurrentCore::lstm(self)
    }

    fn deferred_block(&self) -> Option<usize> {
        M::RECURRENT_BLOCK
    }

    fn critic(&self, h: Tensor<2>) -> Tensor<2> {
        self.heads().critic.forward(h)
    }
}

impl<M: RecurrentCore> ActorCritic for M {
    fn forward(&self, inputs: &Inputs, state: RecurrentState) -> PolicyOutput {
        forward_recurrent(self, inputs, state)
    }

    fn info(&self) -> ModelInfo {
        self.model_info()
    }

    fn unroll(&self, rollout: &Rollout, state: RecurrentState) -> Unrolled {
        unroll_recurrent(self, rollout, state)
    }
}

/// The device of a model's parameters.
fn device_of<M: Module>(m: &M) -> Device {
    m.devices()
        .into_iter()
        .next()
        .expect("a model has parameters")
}

/// The per-step pass of [`ActorCritic::forward`].
pub(crate) fn forward_recurrent<M: RecurrentStep>(
    m: &M,
    inputs: &Inputs,
    state: RecurrentState,
) -> PolicyOutput {
    assert_eq!(
        inputs.rows,
        state.batch(),
        "inputs and state have different batches"
    );
    let x = InputTensors::new(inputs, &m.layout(), &device_of(m));
    let pre = m.precompute(&x);
    let (logits, state, _) = m.step(pre, state, None);
    PolicyOutput {
        value: m.critic(state.h.clone()),
        logits,
        state,
    }
}

/// Recurrent weights (`W_ih` of the recurrent block plus `W_hh`) from which the batched
/// re-forward defers their gradient (see [`unroll_recurrent`]): below this, `T` per-step outer
/// products cost less than the extra inference pass.
pub(crate) const DEFER_MIN_WEIGHTS: usize = 1 << 20;

/// The batched re-forward.
///
/// The state-independent layers run once over all `T·B` rows; the recurrent steps follow.
/// For large recurrent matrices on an autodiff device ([`DEFER_MIN_WEIGHTS`]) the steps run
/// twice: first without autodiff, to get the values of the recurrent LSTM inputs (`x_t` of
/// the recurrent block and `h_{t-1}`), then with autodiff, where the products with `W_ih`
/// (recurrent block) and `W_hh` use the weights as constants and a carrier `Z − sg(Z)`,
/// `Z = X·W_ih + H·W_hh` over all `T·B` rows, is added to the gates. The carrier's value is
/// exactly zero, so the outputs are unchanged; its gradient gives `∂L/∂W = Xᵀ ∂L/∂gates` as
/// one matrix product instead of `T` outer products of the size of `W`, while the gradients
/// w.r.t. `x_t` and `h_{t-1}` still flow through the per-step products. The gradients equal
/// those of stepping `forward` (checked by the tests).
pub(crate) fn unroll_recurrent<M: RecurrentStep>(
    m: &M,
    rollout: &Rollout,
    state: RecurrentState,
) -> Unrolled {
    let b = rollout.batch;
    let t_len = rollout.len();
    assert_eq!(b, state.batch(), "rollout and state have different batches");
    let device = device_of(m);
    let x = InputTensors::new(&rollout.inputs, &m.layout(), &device);
    debug_assert_eq!(x.rows, t_len * b);
    let pre = m.precompute(&x);
    let lstm = m.lstm_cell();
    let recurrent_weights = lstm.hh.weight.dims().iter().product::<usize>()
        + m.deferred_block()
            .map_or(0, |k| lstm.inputs[k].weight.dims().iter().product());
    let defer = device.is_autodiff() && recurrent_weights >= DEFER_MIN_WEIGHTS;
    let carrier = defer.then(|| {
        let plain = m.valid();
        let pre = pre.constant();
        let mut s = state.clone().without_autodiff();
        let (mut xs, mut hs) = (Vec::new(), Vec::new());
        for t in 0..t_len {
            s.reset_rows(rollout.starts_at(t));
            hs.push(s.h.clone());
            let (_, next, x) = plain.step(pre.narrow(t * b, b), s, None);
            xs.extend(x);
            s = next;
        }
        let mut z = Tensor::cat(hs, 0).matmul(lstm.hh.weight.val());
        if let Some(k) = m.deferred_block() {
            z = z + Tensor::cat(xs, 0).matmul(lstm.inputs[k].weight.val());
        }
        z.clone() - z.without_autodiff()
    });
    let mut state = state;
    let (mut logits, mut hs) = (Vec::new(), Vec::new());
    for t in 0..t_len {
        state.reset_rows(rollout.starts_at(t));
        let c = carrier.as_ref().map(|c| c.clone().narrow(0, t * b, b));
        let (l, s, _) = m.step(pre.narrow(t * b, b), state, c);
        logits.push(l);
        hs.push(s.h.clone());
        state = s;
    }
    Unrolled {
        logits: Tensor::cat(logits, 0),
        values: m.critic(Tensor::cat(hs, 0)),
        state,
    }
}

/// Softmax over actions.
pub(crate) fn probs_of(logits: &Tensor<2>) -> Tensor<2> {
    softmax(logits.clone(), 1)
}

//! The interface the trainer uses: [`ActorCritic`], the recurrent state, and the per-step and
//! batched (re-forward) passes.

use burn::prelude::*;
use burn::tensor::activation::softmax;

use crate::blocks::{CELLS, Flops, NUM_ACTIONS};
use crate::inputs::{InputLayout, Inputs, OBJSTATE_COLS, Rollout};
use crate::models::savn::SavnState;

/// The recurrent state of a batch of environments: LSTM `h`, `c` (`[B, H]`) and the previous
/// step's action probabilities (`[B, 6]`, the reference's `action_probs` input), all zero at
/// episode start. SAVN adds its adaptation state (window of the last steps, inner-loop
/// updates of each row).
#[derive(Debug, Clone)]
pub struct RecurrentState {
    /// LSTM hidden state `[B, H]`.
    pub h: Tensor<2>,
    /// LSTM cell state `[B, H]`.
    pub c: Tensor<2>,
    /// Softmax of the previous step's logits `[B, 6]` (not detached within a rollout, as in
    /// the reference).
    pub probs: Tensor<2>,
    pub(crate) savn: Option<SavnState>,
}

impl RecurrentState {
    /// Zero state for `batch` rows.
    pub fn zeros(batch: usize, hidden: usize, device: &Device) -> Self {
        RecurrentState {
            h: Tensor::zeros([batch, hidden], device),
            c: Tensor::zeros([batch, hidden], device),
            probs: Tensor::zeros([batch, NUM_ACTIONS], device),
            savn: None,
        }
    }

    /// Number of rows.
    pub fn batch(&self) -> usize {
        self.h.dims()[0]
    }

    /// Zeroes the rows whose flag is set (their episodes start now); SAVN rows also drop their
    /// adapted parameters. Does nothing when no flag is set.
    ///
    /// # Panics
    /// When `rows.len()` is not the batch size.
    pub fn reset_rows(&mut self, rows: &[bool]) {
        assert_eq!(rows.len(), self.batch(), "one flag per row");
        if !rows.iter().any(|r| *r) {
            return;
        }
        let keep = keep_mask(rows, &self.h.device());
        self.h = self.h.clone() * keep.clone();
        self.c = self.c.clone() * keep.clone();
        self.probs = self.probs.clone() * keep.clone();
        if let Some(s) = &mut self.savn {
            s.reset_rows(rows, &keep);
        }
    }

    /// The state on the device without autodiff (for an inference copy).
    pub fn without_autodiff(self) -> Self {
        RecurrentState {
            h: self.h.without_autodiff(),
            c: self.c.without_autodiff(),
            probs: self.probs.without_autodiff(),
            savn: self.savn.map(SavnState::without_autodiff),
        }
    }

    /// The state cut from the autodiff graph (between updates, as the reference's
    /// `repackage_hidden`).
    pub fn detach(self) -> Self {
        RecurrentState {
            h: self.h.detach(),
            c: self.c.detach(),
            probs: self.probs.detach(),
            savn: self.savn.map(SavnState::detach),
        }
    }

    /// Number of SAVN inner-loop updates each row has made in its current episode (`None` for
    /// the other models).
    pub fn adaptations(&self) -> Option<&[usize]> {
        self.savn.as_ref().map(SavnState::adaptations)
    }
}

/// `[B, 1]` with 0 for flagged rows and 1 elsewhere.
pub(crate) fn keep_mask(rows: &[bool], device: &Device) -> Tensor<2> {
    let v: Vec<f32> = rows.iter().map(|r| if *r { 0.0 } else { 1.0 }).collect();
    Tensor::from_data(TensorData::new(v, [rows.len(), 1]), device)
}

/// `[B, 1, 1]` with 1 for flagged rows and 0 elsewhere.
pub(crate) fn row_mask3(rows: &[bool], device: &Device) -> Tensor<3> {
    let v: Vec<f32> = rows.iter().map(|r| if *r { 1.0 } else { 0.0 }).collect();
    Tensor::from_data(TensorData::new(v, [rows.len(), 1, 1]), device)
}

/// What a step gives the trainer.
#[derive(Debug, Clone)]
pub struct PolicyOutput {
    /// Actor logits `[B, 6]`.
    pub logits: Tensor<2>,
    /// Critic values `[B, 1]`.
    pub value: Tensor<2>,
    /// The state after the step.
    pub state: RecurrentState,
}

/// What the batched re-forward of a rollout gives the loss.
#[derive(Debug, Clone)]
pub struct Unrolled {
    /// Actor logits `[T·B, 6]`, `t`-major.
    pub logits: Tensor<2>,
    /// Critic values `[T·B, 1]`, `t`-major.
    pub values: Tensor<2>,
    /// The state after the last step.
    pub state: RecurrentState,
}

/// A report of SAVN's inner-loop hook.
#[derive(Debug, Clone, Default)]
pub struct Adaptation {
    /// Rows that made an inner-loop update now.
    pub rows: Vec<usize>,
    /// The learned interaction loss of each batch row over its window `[B]` (meaningful for
    /// `rows`), when an update was made.
    pub inner_loss: Option<Tensor<1>>,
}

/// Static facts about a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInfo {
    /// Inputs the model reads.
    pub layout: InputLayout,
    /// LSTM hidden size.
    pub hidden: usize,
    /// Forward operations per step.
    pub flops: Flops,
}

/// A recurrent actor-critic over a batch of lockstep environments.
///
/// Required: [`forward`](ActorCritic::forward) (one step) and [`info`](ActorCritic::info).
/// The batched re-forward [`unroll`](ActorCritic::unroll) defaults to stepping `forward`;
/// every model of this crate overrides it to run the state-independent layers once over all
/// `T·B` rows. [`adapt`](ActorCritic::adapt) is SAVN's inner-loop hook (a no-op elsewhere).
///
/// Episode starts: the caller zeroes rows with [`RecurrentState::reset_rows`] before the step
/// in which their episode starts; `unroll` does the same from [`Rollout::starts`].
pub trait ActorCritic: Module + Sized {
    /// One step for `inputs.rows` environments.
    ///
    /// # Panics
    /// When the inputs do not follow [`ModelInfo::layout`] or the state has another batch.
    fn forward(&self, inputs: &Inputs, state: RecurrentState) -> PolicyOutput;

    /// Sizes and costs.
    fn info(&self) -> ModelInfo;

    /// The batched re-forward of a rollout for the update (burn.md §3): mathematically the same
    /// as resetting and stepping [`forward`](ActorCritic::forward) `T` times from `state` (the
    /// state the acting pass started the rollout with), but in one autodiff graph.
    ///
    /// # Panics
    /// As `forward`.
    fn unroll(&self, rollout: &Rollout, state: RecurrentState) -> Unrolled {
        let mut state = state;
        let (mut logits, mut values) = (Vec::new(), Vec::new());
        for t in 0..rollout.len() {
            state.reset_rows(rollout.starts_at(t));
            let out = self.forward(&rollout.step(t), state);
            logits.push(out.logits);
            values.push(out.value);
            state = out.state;
        }
        Unrolled {
            logits: Tensor::cat(logits, 0),
            values: Tensor::cat(values, 0),
            state,
        }
    }

    /// SAVN's inner-loop hook: makes the pending inner-loop updates (rows whose current window
    /// of `window` steps is complete and that have made fewer than `gradient_limit` updates in
    /// this episode). Idempotent; SAVN's `forward` also runs it first, so calling it is
    /// optional and serves logging. No-op for the other models.
    fn adapt(&self, state: &mut RecurrentState) -> Adaptation {
        let _ = state;
        Adaptation::default()
    }

    /// The device of the parameters.
    fn device(&self) -> Device {
        self.devices()
            .into_iter()
            .next()
            .expect("a model has parameters")
    }

    /// Zero state for `batch` rows on the model's device.
    fn initial_state(&self, batch: usize) -> RecurrentState {
        RecurrentState::zeros(batch, self.info().hidden, &self.device())
    }
}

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

/// The split every model of this crate implements: state-independent layers over any number
/// of rows, then the recurrent step.
pub(crate) trait Recurrent {
    /// The state-independent activations of some rows.
    type Pre;
    /// The model's layout.
    fn layout(&self) -> InputLayout;
    /// State-independent layers over all rows.
    fn precompute(&self, x: &InputTensors) -> Self::Pre;
    /// Rows `start..start + len` of precomputed activations.
    fn narrow(pre: &Self::Pre, start: usize, len: usize) -> Self::Pre;
    /// The activations as constants without autodiff.
    fn constant(pre: &Self::Pre) -> Self::Pre;
    /// The recurrent step: logits, the new state (with `probs` = softmax of the logits) and
    /// the input of [`recurrent_block`](Recurrent::recurrent_block) when there is one. With a
    /// `carrier`, the weights of that block and of `W_hh` are used detached and the carrier is
    /// added to the gates (see [`unroll_recurrent`]).
    fn step(
        &self,
        pre: Self::Pre,
        state: RecurrentState,
        carrier: Option<Tensor<2>>,
    ) -> (Tensor<2>, RecurrentState, Option<Tensor<2>>);
    /// The LSTM cell.
    fn lstm(&self) -> &crate::blocks::LstmCell;
    /// The LSTM input block whose input depends on the recurrent state (the visual branch's
    /// output, through the previous action), if any.
    fn recurrent_block(&self) -> Option<usize>;
    /// Critic over hidden states `[R, H]`.
    fn critic(&self, h: Tensor<2>) -> Tensor<2>;
}

pub(crate) fn forward_recurrent<M: Recurrent + ActorCritic>(
    m: &M,
    inputs: &Inputs,
    state: RecurrentState,
) -> PolicyOutput {
    assert_eq!(
        inputs.rows,
        state.batch(),
        "inputs and state have different batches"
    );
    let x = InputTensors::new(inputs, &m.layout(), &m.device());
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
pub(crate) fn unroll_recurrent<M: Recurrent + ActorCritic>(
    m: &M,
    rollout: &Rollout,
    state: RecurrentState,
) -> Unrolled {
    let b = rollout.batch;
    let t_len = rollout.len();
    assert_eq!(b, state.batch(), "rollout and state have different batches");
    let device = m.device();
    let x = InputTensors::new(&rollout.inputs, &m.layout(), &device);
    debug_assert_eq!(x.rows, t_len * b);
    let pre = m.precompute(&x);
    let lstm = m.lstm();
    let recurrent_weights = lstm.hh.weight.dims().iter().product::<usize>()
        + m.recurrent_block()
            .map_or(0, |k| lstm.inputs[k].weight.dims().iter().product());
    let defer = device.is_autodiff() && recurrent_weights >= DEFER_MIN_WEIGHTS;
    let carrier = defer.then(|| {
        let plain = m.valid();
        let pre = M::constant(&pre);
        let mut s = state.clone().without_autodiff();
        let (mut xs, mut hs) = (Vec::new(), Vec::new());
        for t in 0..t_len {
            s.reset_rows(rollout.starts_at(t));
            hs.push(s.h.clone());
            let (_, next, x) = plain.step(M::narrow(&pre, t * b, b), s, None);
            xs.extend(x);
            s = next;
        }
        let mut z = Tensor::cat(hs, 0).matmul(lstm.hh.weight.val());
        if let Some(k) = m.recurrent_block() {
            z = z + Tensor::cat(xs, 0).matmul(lstm.inputs[k].weight.val());
        }
        z.clone() - z.without_autodiff()
    });
    let mut state = state;
    let (mut logits, mut hs) = (Vec::new(), Vec::new());
    for t in 0..t_len {
        state.reset_rows(rollout.starts_at(t));
        let c = carrier.as_ref().map(|c| c.clone().narrow(0, t * b, b));
        let (l, s, _) = m.step(M::narrow(&pre, t * b, b), state, c);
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
pub(crate) fn probs(logits: &Tensor<2>) -> Tensor<2> {
    softmax(logits.clone(), 1)
}

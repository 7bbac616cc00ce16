//! The interface the trainer uses: [`ActorCritic`], the recurrent state, and what a step and
//! the batched re-forward give back. The shared recurrent machinery behind it is
//! `recurrent.rs`.

use std::any::Any;
use std::fmt;

use burn::prelude::*;

use crate::blocks::{Flops, NUM_ACTIONS};
use crate::inputs::{InputLayout, Inputs, Rollout};

/// The recurrent state of a batch of environments: LSTM `h`, `c` (`[B, H]`) and the previous
/// step's action probabilities (`[B, 6]`, the reference's `action_probs` input), all zero at
/// episode start; plus, opaque here, the state a model keeps beside them (SAVN's adaptation:
/// window of the last steps, inner-loop updates of each row), owned and typed by that model.
#[derive(Debug)]
pub struct RecurrentState {
    /// LSTM hidden state `[B, H]`.
    pub h: Tensor<2>,
    /// LSTM cell state `[B, H]`.
    pub c: Tensor<2>,
    /// Softmax of the previous step's logits `[B, 6]` (not detached within a rollout, as in
    /// the reference).
    pub probs: Tensor<2>,
    /// The model's own part (`None` for the models that keep nothing else).
    pub(crate) extension: Option<Box<dyn StateExtension>>,
}

/// What a model keeps in [`RecurrentState`] beside the LSTM state, for the state's
/// row-wise and graph operations. Implemented by the model that owns it (SAVN's
/// `SavnState`), which recovers its type by downcasting.
pub(crate) trait StateExtension: Any + fmt::Debug + Send + Sync {
    /// A copy (for `RecurrentState: Clone`).
    fn clone_box(&self) -> Box<dyn StateExtension>;
    /// Forgets the rows whose flag is set (their episodes start); `keep` is `[B, 1]`, 0 for
    /// those rows and 1 elsewhere.
    fn reset_rows(&mut self, rows: &[bool], keep: &Tensor<2>);
    /// The tensors without autodiff.
    fn without_autodiff(self: Box<Self>) -> Box<dyn StateExtension>;
    /// The tensors cut from the autodiff graph.
    fn detach(self: Box<Self>) -> Box<dyn StateExtension>;
    /// Inner-loop updates of each row in its current episode, for models that adapt.
    fn adaptations(&self) -> Option<&[usize]> {
        None
    }
}

impl Clone for RecurrentState {
    fn clone(&self) -> Self {
        RecurrentState {
            h: self.h.clone(),
            c: self.c.clone(),
            probs: self.probs.clone(),
            extension: self.extension.as_ref().map(|e| e.clone_box()),
        }
    }
}

impl RecurrentState {
    /// Zero state for `batch` rows.
    pub fn zeros(batch: usize, hidden: usize, device: &Device) -> Self {
        RecurrentState {
            h: Tensor::zeros([batch, hidden], device),
            c: Tensor::zeros([batch, hidden], device),
            probs: Tensor::zeros([batch, NUM_ACTIONS], device),
            extension: None,
        }
    }

    /// Number of rows.
    pub fn batch(&self) -> usize {
        self.h.dims()[0]
    }

    /// Zeroes the rows whose flag is set (their episodes start now); the model's own part
    /// forgets them too (SAVN rows drop their adapted parameters). Does nothing when no flag
    /// is set.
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
        if let Some(e) = &mut self.extension {
            e.reset_rows(rows, &keep);
        }
    }

    /// The state on the device without autodiff (for an inference copy).
    pub fn without_autodiff(self) -> Self {
        RecurrentState {
            h: self.h.without_autodiff(),
            c: self.c.without_autodiff(),
            probs: self.probs.without_autodiff(),
            extension: self.extension.map(StateExtension::without_autodiff),
        }
    }

    /// The state cut from the autodiff graph (between updates, as the reference's
    /// `repackage_hidden`).
    pub fn detach(self) -> Self {
        RecurrentState {
            h: self.h.detach(),
            c: self.c.detach(),
            probs: self.probs.detach(),
            extension: self.extension.map(StateExtension::detach),
        }
    }

    /// Number of inner-loop updates each row has made in its current episode, for models
    /// that adapt (SAVN); `None` for the others.
    pub fn adaptations(&self) -> Option<&[usize]> {
        self.extension
            .as_deref()
            .and_then(StateExtension::adaptations)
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
/// A3C, GCN, MJOLNIR-O and MJOLNIR-R get this trait from one blanket implementation over
/// their shared recurrent core (`recurrent.rs`: they only encode a step's LSTM input); SAVN
/// implements it itself, on the same passes, with its hook and its own state part.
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

    /// The batched re-forward of a rollout for the update (docs/BURN.md §3): mathematically the same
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

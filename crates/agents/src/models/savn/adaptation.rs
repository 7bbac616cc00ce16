//! SAVN's adaptation state: the per-row parameter updates in low-rank form ([`Overlay`]),
//! the window of the last steps the inner loop differentiates through ([`WindowStep`]), and
//! [`SavnState`], SAVN's part of the [`RecurrentState`].

use std::any::Any;
use std::collections::VecDeque;

use burn::prelude::*;

use crate::model::{RecurrentState, StateExtension};

/// An update of a linear map, `ΔW = Σᵣ leftᵣ ⊗ rightᵣ` per row (`left` `[B, R, in]`,
/// `right` `[B, R, out]`, burn's `x W` convention).
#[derive(Debug, Clone)]
pub(super) struct LowRank {
    pub(super) left: Tensor<3>,
    pub(super) right: Tensor<3>,
}

impl LowRank {
    /// `x ΔW` for `x` `[B, in]`.
    pub(super) fn apply(&self, x: Tensor<2>) -> Tensor<2> {
        let b = x.dims()[0];
        let out = self.right.dims()[2];
        x.unsqueeze_dim::<3>(1)
            .matmul(self.left.clone().swap_dims(1, 2))
            .matmul(self.right.clone())
            .reshape([b, out])
    }

    /// `g ΔWᵀ` for `g` `[B, out]`.
    pub(super) fn apply_t(&self, g: Tensor<2>) -> Tensor<2> {
        let b = g.dims()[0];
        let d_in = self.left.dims()[2];
        g.unsqueeze_dim::<3>(1)
            .matmul(self.right.clone().swap_dims(1, 2))
            .matmul(self.left.clone())
            .reshape([b, d_in])
    }

    pub(super) fn scale_rows(&mut self, keep: &Tensor<3>) {
        self.right = self.right.clone() * keep.clone();
    }

    /// The first `terms` rank terms.
    fn narrow_terms(self, terms: usize) -> LowRank {
        self.map(|t| t.narrow(1, 0, terms))
    }

    /// `new` (one slot, `terms` rank terms) written into slot `k` of the rows of `masks[k]`
    /// (`[B, 1, 1]`, 1 for the rows that write slot `k`), for every slot `k` with a mask;
    /// the other slots and rows keep `old`'s terms. A slot past `old`'s is the first free one
    /// and has a mask ([`Overlay::write`] asserts it), so its other rows start from zero.
    fn place(old: Option<&LowRank>, new: &LowRank, masks: &[Option<Tensor<3>>]) -> LowRank {
        let terms = new.left.dims()[1];
        let slot = |old: Option<&Tensor<3>>, new: &Tensor<3>, k: usize, m: &Option<Tensor<3>>| {
            let prev = old
                .filter(|o| o.dims()[1] > k * terms)
                .map(|o| o.clone().narrow(1, k * terms, terms));
            match (prev, m) {
                (Some(p), None) => p,
                (Some(p), Some(m)) => p * m.clone().neg().add_scalar(1.0) + new.clone() * m.clone(),
                (None, Some(m)) => new.clone() * m.clone(),
                (None, None) => unreachable!("slot {k} is neither held nor written"),
            }
        };
        let side = |old: Option<&Tensor<3>>, new: &Tensor<3>| {
            let parts = (0..masks.len())
                .map(|k| slot(old, new, k, &masks[k]))
                .collect();
            Tensor::cat(parts, 1)
        };
        LowRank {
            left: side(old.map(|o| &o.left), &new.left),
            right: side(old.map(|o| &o.right), &new.right),
        }
    }

    pub(super) fn map(self, f: impl Fn(Tensor<3>) -> Tensor<3>) -> Self {
        LowRank {
            left: f(self.left),
            right: f(self.right),
        }
    }

    /// The dense update summed over rows, `[in, out]`.
    pub(super) fn dense_sum(&self) -> Tensor<2> {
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

/// One inner-loop update of the rows due (`terms` rank terms per adapted matrix; zero in the
/// rows not due).
#[derive(Debug, Clone)]
pub(super) struct Update {
    /// `W_ih` and `W_hh` stacked (`[x ‖ h] [W_ih; W_hh]`): both updates have the gates'
    /// gradient as right factor, so one left factor `[x_r ‖ h_{r−1}]` serves both.
    pub(super) lstm: LowRank,
    pub(super) actor: LowRank,
    /// Change of `b_ih + b_hh` `[B, 4H]`.
    pub(super) gate_bias: Tensor<2>,
    /// Change of `b_π` `[B, 6]`.
    pub(super) actor_bias: Tensor<2>,
}

/// The inner-loop updates in force, in per-row slots: row `b`'s `k`-th update of its episode
/// is slot `k` (rank terms `k·terms..(k+1)·terms`) of every adapted matrix. Applying all the
/// updates costs two thin products per matrix, of rank `terms` × the most updates any row
/// has in force, at most `terms · gradient_limit` however the rows' episodes are phased.
#[derive(Debug, Clone)]
pub(super) struct Overlay {
    /// Slots held: the most updates a row has in force.
    pub(super) slots: usize,
    /// `W_ih` and `W_hh` stacked, as in [`Update`].
    pub(super) lstm: LowRank,
    pub(super) actor: LowRank,
    /// Change of `b_ih + b_hh` `[B, 4H]`.
    pub(super) gate_bias: Tensor<2>,
    /// Change of `b_π` `[B, 6]`.
    pub(super) actor_bias: Tensor<2>,
}

impl Overlay {
    /// `prev` with `update` written into slot `slot[b]` of each row `b` that has one (the
    /// number of updates the row already has in force, so that slot is free); rows without
    /// one keep what they have (`update` is zero there).
    ///
    /// # Panics
    /// When no row has a slot, or a slot is past the first free one.
    pub(super) fn write(prev: Option<Overlay>, update: Update, slot: &[Option<usize>]) -> Overlay {
        let held = prev.as_ref().map_or(0, |o| o.slots);
        let top = slot.iter().flatten().max().expect("a row that updates");
        assert!(*top <= held, "slot {top} written with {held} held");
        let slots = held.max(top + 1);
        let device = update.gate_bias.device();
        let masks: Vec<Option<Tensor<3>>> = (0..slots)
            .map(|k| {
                let rows: Vec<bool> = slot.iter().map(|s| *s == Some(k)).collect();
                rows.iter()
                    .any(|r| *r)
                    .then(|| crate::model::row_mask3(&rows, &device))
            })
            .collect();
        let lstm = LowRank::place(prev.as_ref().map(|o| &o.lstm), &update.lstm, &masks);
        let actor = LowRank::place(prev.as_ref().map(|o| &o.actor), &update.actor, &masks);
        let (gate_bias, actor_bias) = match prev {
            Some(o) => (
                o.gate_bias + update.gate_bias,
                o.actor_bias + update.actor_bias,
            ),
            None => (update.gate_bias, update.actor_bias),
        };
        Overlay {
            slots,
            lstm,
            actor,
            gate_bias,
            actor_bias,
        }
    }

    /// Forgets the updates of the rows whose flag in `keep` (`[B, 1]`) is 0, and the slots
    /// past `in_force`, the most updates a row keeps; `None` when that is 0.
    pub(super) fn reset_rows(mut self, keep: &Tensor<2>, in_force: usize) -> Option<Overlay> {
        if in_force == 0 {
            return None;
        }
        let keep3 = keep.clone().unsqueeze_dim::<3>(2);
        self.lstm.scale_rows(&keep3);
        self.actor.scale_rows(&keep3);
        self.gate_bias = self.gate_bias * keep.clone();
        self.actor_bias = self.actor_bias * keep.clone();
        if in_force < self.slots {
            let terms = self.lstm.left.dims()[1] / self.slots * in_force;
            self.lstm = self.lstm.narrow_terms(terms);
            self.actor = self.actor.narrow_terms(terms);
            self.slots = in_force;
        }
        Some(self)
    }

    pub(super) fn map(
        self,
        f2: impl Fn(Tensor<2>) -> Tensor<2>,
        f3: impl Fn(Tensor<3>) -> Tensor<3>,
    ) -> Self {
        Overlay {
            slots: self.slots,
            lstm: self.lstm.map(&f3),
            actor: self.actor.map(&f3),
            gate_bias: f2(self.gate_bias),
            actor_bias: f2(self.actor_bias),
        }
    }
}

/// What one step leaves for the inner-loop gradient.
#[derive(Debug, Clone)]
pub(super) struct WindowStep {
    pub(super) x: Tensor<2>,
    pub(super) h_prev: Tensor<2>,
    pub(super) c_prev: Tensor<2>,
    pub(super) i: Tensor<2>,
    pub(super) f: Tensor<2>,
    pub(super) g: Tensor<2>,
    pub(super) o: Tensor<2>,
    pub(super) c: Tensor<2>,
    pub(super) h: Tensor<2>,
    pub(super) probs: Tensor<2>,
    /// `dropout mask ⊙ 1[pointwise pre-activation > 0]` `[B, 49, P]`.
    pub(super) k: Tensor<3>,
    /// `1[action embedding pre-activation > 0]` `[B, Ae]`.
    pub(super) a_mask: Tensor<2>,
    /// [`StepFactors`] once an inner update has used the step (each step serves the updates
    /// of up to `window` later steps, one per step when the rows are out of phase).
    pub(super) factors: Option<StepFactors>,
}

/// What back-propagation through a window step needs that does not depend on the gradient
/// coming in: with `dc = dh ⊙ cell + dc_next`, the gates' gradient is
/// `[dc ‖ dc ‖ dc ‖ dh] ⊙ gates`, and the gradient the pointwise convolution's output gets
/// through the base `W_ih` is `dg · input` per row.
///
/// `input` depends on the model's `W_ih`: the factors belong to the model whose steps made
/// them. A state is used with one model between detaches, and [`WindowStep::map`] (detach,
/// the copy without autodiff) drops the factors, so a new model never sees old ones.
#[derive(Debug, Clone)]
pub(super) struct StepFactors {
    /// `[g·i(1−i) ‖ c_prev·f(1−f) ‖ i(1−g²) ‖ tanh(c)·o(1−o)]` `[B, 4H]`.
    pub(super) gates: Tensor<2>,
    /// `o·(1 − tanh²c)` `[B, H]`.
    pub(super) cell: Tensor<2>,
    /// `Σ_c k[c, p] · W_ih[(c, p), j]` `[B, 4H, P]`: the LSTM input's gradient `dg W_ihᵀ`,
    /// masked by `k` and summed over the 49 cells, as one thin product per row.
    pub(super) input: Tensor<3>,
    /// The step's row of the learned loss's input, `[h ‖ π]` `[B, H + 6]`.
    pub(super) loss_row: Tensor<2>,
}

impl StepFactors {
    /// The factors of `w` for the LSTM input matrix `w_ih` (`[49·P, 4H]`).
    fn of(w: &WindowStep, w_ih: &Tensor<2>) -> StepFactors {
        let one_minus = |t: Tensor<2>| t.neg().add_scalar(1.0);
        let tc = w.c.clone().tanh();
        let gates = Tensor::cat(
            vec![
                w.g.clone() * w.i.clone() * one_minus(w.i.clone()),
                w.c_prev.clone() * w.f.clone() * one_minus(w.f.clone()),
                w.i.clone() * one_minus(w.g.clone().powi_scalar(2)),
                tc.clone() * w.o.clone() * one_minus(w.o.clone()),
            ],
            1,
        );
        let [_, cells, p] = w.k.dims();
        let gates_width = w_ih.dims()[1];
        // [P, B, 49] × [P, 49, 4H] → [P, B, 4H] → [B, 4H, P].
        let input =
            w.k.clone()
                .permute([2, 0, 1])
                .matmul(
                    w_ih.clone()
                        .reshape([cells, p, gates_width])
                        .swap_dims(0, 1),
                )
                .permute([1, 2, 0]);
        StepFactors {
            gates,
            cell: w.o.clone() * one_minus(tc.powi_scalar(2)),
            input,
            loss_row: w.fresh_loss_row(),
        }
    }
}

impl WindowStep {
    /// The step's [`StepFactors`] (for the LSTM input matrix `w_ih`), computed now if no
    /// update has used the step yet.
    pub(super) fn factors(&self, w_ih: &Tensor<2>) -> StepFactors {
        self.factors
            .clone()
            .unwrap_or_else(|| StepFactors::of(self, w_ih))
    }

    /// The step's row of the learned loss's input, `[h ‖ π]` `[B, H + 6]`: the cached one if
    /// an update has used the step.
    pub(super) fn loss_row(&self) -> Tensor<2> {
        self.factors
            .as_ref()
            .map_or_else(|| self.fresh_loss_row(), |f| f.loss_row.clone())
    }

    fn fresh_loss_row(&self) -> Tensor<2> {
        Tensor::cat(vec![self.h.clone(), self.probs.clone()], 1)
    }

    /// Forgets the factors: they are recomputed from the mapped tensors when needed.
    pub(super) fn map(
        self,
        f2: impl Fn(Tensor<2>) -> Tensor<2>,
        f3: impl Fn(Tensor<3>) -> Tensor<3>,
    ) -> Self {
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
            factors: None,
        }
    }
}

/// SAVN's part of the recurrent state, kept in [`RecurrentState`] as its opaque extension
/// (only SAVN reads it).
#[derive(Debug, Clone)]
pub(super) struct SavnState {
    /// Steps taken in each row's current episode.
    pub(super) steps: Vec<usize>,
    /// Inner-loop updates made in each row's current episode.
    pub(super) adapted: Vec<usize>,
    /// The last `window` steps (all rows).
    pub(super) window: VecDeque<WindowStep>,
    /// The updates in force.
    pub(super) overlay: Option<Overlay>,
}

impl SavnState {
    pub(super) fn new(batch: usize) -> Self {
        SavnState {
            steps: vec![0; batch],
            adapted: vec![0; batch],
            window: VecDeque::new(),
            overlay: None,
        }
    }

    /// SAVN's part of `state`, taken out of it (a fresh one when the state has none yet).
    ///
    /// # Panics
    /// When the state holds another model's part.
    pub(super) fn take(state: &mut RecurrentState) -> SavnState {
        match state.extension.take() {
            Some(e) => {
                let any: Box<dyn Any> = e;
                *any.downcast::<SavnState>()
                    .expect("the state of a SAVN model")
            }
            None => SavnState::new(state.batch()),
        }
    }

    /// SAVN's part of `state`, if it has one.
    ///
    /// # Panics
    /// When the state holds another model's part.
    pub(super) fn of(state: &RecurrentState) -> Option<&SavnState> {
        state.extension.as_deref().map(|e| {
            let any: &dyn Any = e;
            any.downcast_ref::<SavnState>()
                .expect("the state of a SAVN model")
        })
    }

    /// `state` with this as its SAVN part.
    pub(super) fn put(self, mut state: RecurrentState) -> RecurrentState {
        state.extension = Some(Box::new(self));
        state
    }

    /// Records a step in the window (keeping the last `window`) and counts it in every row.
    pub(super) fn record(&mut self, step: WindowStep, window: usize) {
        self.window.push_back(step);
        while self.window.len() > window {
            self.window.pop_front();
        }
        for n in &mut self.steps {
            *n += 1;
        }
    }

    /// Computes the [`StepFactors`] of the window's steps that have none yet.
    pub(super) fn cache_factors(&mut self, w_ih: &Tensor<2>) {
        for w in &mut self.window {
            if w.factors.is_none() {
                w.factors = Some(StepFactors::of(w, w_ih));
            }
        }
    }

    fn map(self, f2: impl Fn(Tensor<2>) -> Tensor<2>, f3: impl Fn(Tensor<3>) -> Tensor<3>) -> Self {
        SavnState {
            steps: self.steps,
            adapted: self.adapted,
            window: self.window.into_iter().map(|w| w.map(&f2, &f3)).collect(),
            overlay: self.overlay.map(|o| o.map(&f2, &f3)),
        }
    }
}

impl StateExtension for SavnState {
    fn clone_box(&self) -> Box<dyn StateExtension> {
        Box::new(self.clone())
    }

    fn reset_rows(&mut self, rows: &[bool], keep: &Tensor<2>) {
        let touched = rows.iter().zip(&self.adapted).any(|(r, a)| *r && *a > 0);
        for (b, r) in rows.iter().enumerate() {
            if *r {
                self.steps[b] = 0;
                self.adapted[b] = 0;
            }
        }
        if touched {
            let in_force = self.adapted.iter().copied().max().unwrap_or(0);
            self.overlay = self
                .overlay
                .take()
                .and_then(|o| o.reset_rows(keep, in_force));
        }
    }

    fn without_autodiff(self: Box<Self>) -> Box<dyn StateExtension> {
        Box::new(self.map(Tensor::without_autodiff, Tensor::without_autodiff))
    }

    fn detach(self: Box<Self>) -> Box<dyn StateExtension> {
        Box::new(self.map(Tensor::detach, Tensor::detach))
    }

    fn adaptations(&self) -> Option<&[usize]> {
        Some(&self.adapted)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::to_vec;

    const B: usize = 3;
    const IN: usize = 4;
    const OUT: usize = 2;
    const TERMS: usize = 2;

    fn tensor3(seed: usize, dims: [usize; 3], dev: &Device) -> Tensor<3> {
        let n = dims.iter().product::<usize>();
        let v: Vec<f32> = (0..n)
            .map(|i| (((i + 1) * 7919 + seed * 104_729) % 97) as f32 / 48.5 - 1.0)
            .collect();
        Tensor::from_data(TensorData::new(v, dims), dev)
    }

    /// A one-slot update of the rows with a slot (zero in the others), as the inner loop makes
    /// it, and the dense `[in, out]` change it makes to each row.
    fn update(seed: usize, slot: &[Option<usize>], dev: &Device) -> (Update, Vec<Vec<f32>>) {
        let rows: Vec<bool> = slot.iter().map(Option::is_some).collect();
        let mask = crate::model::row_mask3(&rows, dev);
        let lr = |s: usize, out: usize| LowRank {
            left: tensor3(s, [B, TERMS, IN], dev),
            right: tensor3(s + 1, [B, TERMS, out], dev) * mask.clone(),
        };
        let lstm = lr(seed, OUT);
        let (left, right) = (to_vec(lstm.left.clone()), to_vec(lstm.right.clone()));
        let dense = (0..B)
            .map(|b| {
                let mut d = vec![0.0; IN * OUT];
                for r in 0..TERMS {
                    for i in 0..IN {
                        for o in 0..OUT {
                            d[i * OUT + o] +=
                                left[(b * TERMS + r) * IN + i] * right[(b * TERMS + r) * OUT + o];
                        }
                    }
                }
                d
            })
            .collect();
        let bias = |s: usize, w: usize| {
            tensor3(s, [B, 1, w], dev).reshape([B, w])
                * crate::model::row_mask3(&rows, dev).reshape([B, 1])
        };
        let u = Update {
            actor: lr(seed + 4, OUT),
            gate_bias: bias(seed + 6, OUT),
            actor_bias: bias(seed + 7, OUT),
            lstm,
        };
        (u, dense)
    }

    /// `x ΔW` of every row (the stacked LSTM update) against the dense changes the rows hold.
    fn assert_applies(o: &Overlay, dense: &[Vec<f32>], dev: &Device) {
        let x = tensor3(99, [B, 1, IN], dev).reshape([B, IN]);
        let xs = to_vec(x.clone());
        let got = to_vec(o.lstm.apply(x));
        for b in 0..B {
            for j in 0..OUT {
                let want: f32 = (0..IN)
                    .map(|i| xs[b * IN + i] * dense[b][i * OUT + j])
                    .sum();
                let g = got[b * OUT + j];
                assert!(
                    (g - want).abs() < 1e-5,
                    "row {b} column {j}: {g} against {want}"
                );
            }
        }
    }

    fn add(dense: &mut [Vec<f32>], new: &[Vec<f32>], slot: &[Option<usize>]) {
        for (b, s) in slot.iter().enumerate() {
            if s.is_some() {
                for (d, n) in dense[b].iter_mut().zip(&new[b]) {
                    *d += n;
                }
            }
        }
    }

    #[test]
    fn rows_write_their_own_slots_and_restarts_free_them() {
        let dev = Device::flex();
        let mut dense = vec![vec![0.0; IN * OUT]; B];
        // Rows 0 and 1 update first; then row 0 its second time while row 2 its first.
        let s1 = [Some(0), Some(0), None];
        let (u, d) = update(1, &s1, &dev);
        let o = Overlay::write(None, u, &s1);
        add(&mut dense, &d, &s1);
        assert_eq!(o.slots, 1);
        assert_applies(&o, &dense, &dev);
        let s2 = [Some(1), None, Some(0)];
        let (u, d) = update(20, &s2, &dev);
        let o = Overlay::write(Some(o), u, &s2);
        add(&mut dense, &d, &s2);
        assert_eq!((o.slots, o.lstm.left.dims()[1]), (2, 2 * TERMS));
        assert_applies(&o, &dense, &dev);
        // Row 0 restarts: nobody holds two updates any more, so the second slot goes.
        let keep = Tensor::<2>::from_data(TensorData::new(vec![0.0f32, 1.0, 1.0], [B, 1]), &dev);
        let o = o.reset_rows(&keep, 1).expect("rows 1 and 2 keep theirs");
        dense[0] = vec![0.0; IN * OUT];
        assert_eq!((o.slots, o.lstm.left.dims()[1]), (1, TERMS));
        assert_applies(&o, &dense, &dev);
        assert!(
            to_vec(o.gate_bias.clone().narrow(0, 0, 1))
                .iter()
                .all(|v| *v == 0.0)
        );
        // Row 0 writes its first slot again over the old (zeroed) terms, row 1 its second.
        let s3 = [Some(0), Some(1), None];
        let (u, d) = update(40, &s3, &dev);
        let o = Overlay::write(Some(o), u, &s3);
        add(&mut dense, &d, &s3);
        assert_eq!(o.slots, 2);
        assert_applies(&o, &dense, &dev);
        // Everyone restarts: nothing is left.
        let none = Tensor::<2>::zeros([B, 1], &dev);
        assert!(o.reset_rows(&none, 0).is_none());
    }

    #[test]
    #[should_panic(expected = "slot 2 written with 1 held")]
    fn a_slot_past_the_first_free_one_is_refused() {
        let dev = Device::flex();
        let s = [Some(0), None, None];
        let (u, _) = update(1, &s, &dev);
        let o = Overlay::write(None, u, &s);
        let s = [None, Some(2), None];
        let (u, _) = update(2, &s, &dev);
        let _ = Overlay::write(Some(o), u, &s);
    }
}

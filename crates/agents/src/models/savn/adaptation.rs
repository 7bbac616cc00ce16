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

    pub(super) fn cat(self, other: LowRank) -> LowRank {
        LowRank {
            left: Tensor::cat(vec![self.left, other.left], 1),
            right: Tensor::cat(vec![self.right, other.right], 1),
        }
    }

    /// Removes rank terms `start..start + len`.
    pub(super) fn drop_terms(self, start: usize, len: usize) -> LowRank {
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

/// The inner-loop updates in force, merged: every update adds `window` rank terms to each
/// adapted matrix, so applying any number of updates costs two thin products per matrix.
#[derive(Debug, Clone)]
pub(super) struct Overlay {
    /// For each update (oldest first, `window` rank terms each), the rows it still changes.
    pub(super) blocks: Vec<Vec<bool>>,
    /// Rank terms per update.
    pub(super) terms: usize,
    pub(super) ih: LowRank,
    pub(super) hh: LowRank,
    pub(super) actor: LowRank,
    /// Change of `b_ih + b_hh` `[B, 4H]`.
    pub(super) gate_bias: Tensor<2>,
    /// Change of `b_π` `[B, 6]`.
    pub(super) actor_bias: Tensor<2>,
}

impl Overlay {
    pub(super) fn merge(self, new: Overlay) -> Overlay {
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
    pub(super) fn reset_rows(mut self, rows: &[bool], keep: &Tensor<2>) -> Option<Overlay> {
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

    pub(super) fn map(
        self,
        f2: impl Fn(Tensor<2>) -> Tensor<2>,
        f3: impl Fn(Tensor<3>) -> Tensor<3>,
    ) -> Self {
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
}

impl WindowStep {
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
        for (b, r) in rows.iter().enumerate() {
            if *r {
                self.steps[b] = 0;
                self.adapted[b] = 0;
            }
        }
        self.overlay = self.overlay.take().and_then(|o| o.reset_rows(rows, keep));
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

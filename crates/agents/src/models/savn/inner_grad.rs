//! SAVN's inner loop: the hand-written back-propagation of the learned loss through the
//! window, the update it makes, and the diagnostics that expose it.

use burn::prelude::*;
use burn::tensor::activation::tanh;

use super::Savn;
use super::adaptation::{LowRank, Overlay, SavnState, WindowStep};
use crate::blocks::{CELLS, NUM_ACTIONS};
use crate::model::{self, Adaptation, RecurrentState};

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

    pub(super) fn adapt_state(&self, s: &mut SavnState) -> Adaptation {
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
        let s = SavnState::of(state)?;
        (s.window.len() == self.config.window).then(|| self.tcn.loss(Self::loss_input(s)))
    }

    /// The hand-written inner-loop gradient the next update would use, over the current
    /// window and summed over all rows, as dense matrices (`None` until `window` steps were
    /// taken). Used to check the derivation against finite differences.
    pub fn inner_gradient(&self, state: &RecurrentState) -> Option<InnerGradient> {
        let s = SavnState::of(state)?;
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

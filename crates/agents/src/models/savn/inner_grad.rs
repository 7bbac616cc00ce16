//! SAVN's inner loop: the hand-written back-propagation of the learned loss through the
//! window, the update it makes, and the diagnostics that expose it.

use burn::prelude::*;

use super::Savn;
use super::adaptation::{LowRank, Overlay, SavnState, Update, WindowStep};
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

    /// `dz W_π,effᵀ` of each row.
    fn actor_t(&self, s: &SavnState, dz: Tensor<2>) -> Tensor<2> {
        let base = dz
            .clone()
            .matmul(self.base.heads.actor.weight.val().transpose());
        match &s.overlay {
            Some(o) => base + o.actor.apply_t(dz),
            None => base,
        }
    }

    /// `dg W_hh,effᵀ` of each row and, with `input`, the overlay's part of `dg W_ih,effᵀ`
    /// (one product through the overlay's right factor for both; the base `W_ih`'s part is
    /// [`StepFactors::input`](super::adaptation::StepFactors)'s).
    fn recurrent_t(
        &self,
        s: &SavnState,
        dg: Tensor<2>,
        input: bool,
    ) -> (Tensor<2>, Option<Tensor<2>>) {
        let dh = dg
            .clone()
            .matmul(self.base.lstm.hh.weight.val().transpose());
        match &s.overlay {
            Some(o) => {
                let both = o.lstm.apply_t(dg);
                let [_, width] = both.dims();
                let hidden = dh.dims()[1];
                let d_in = width - hidden;
                let dx = input.then(|| both.clone().narrow(1, 0, d_in));
                (dh + both.narrow(1, d_in, hidden), dx)
            }
            None => (dh, None),
        }
    }

    /// The learned loss input `[B, window, H + 6]` from the window.
    fn loss_input(s: &SavnState) -> Tensor<3> {
        stack(s.window.iter().map(WindowStep::loss_row).collect())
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
        let w_ih = self.base.lstm.inputs[0].weight.val();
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
            let fac = w.factors(&w_ih);
            let dc = dh.clone() * fac.cell + dc_next;
            let dg = Tensor::cat(vec![dc.clone(), dc.clone(), dc.clone(), dh], 1) * fac.gates;
            let (dh_prev, dx_overlay) = self.recurrent_t(s, dg.clone(), t > 0);
            dh_next = dh_prev;
            dc_next = dc * w.f.clone();
            if t > 0 {
                // Through the previous step's probabilities: LSTM input → dropout and ReLU of
                // the pointwise convolution (summed over cells) → its action block → action
                // embedding ReLU.
                let mut dq = dg
                    .clone()
                    .unsqueeze_dim::<3>(1)
                    .matmul(fac.input)
                    .reshape([b, p]);
                if let Some(dx) = dx_overlay {
                    dq = dq
                        + (dx.reshape([b, CELLS, p]) * w.k.clone())
                            .sum_dim(1)
                            .reshape([b, p]);
                }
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
        s.cache_factors(&self.base.lstm.inputs[0].weight.val());
        let f = self.inner_factors(s);
        let dev = f.x.device();
        let scale = model::row_mask3(&due, &dev).mul_scalar(-self.config.inner_lr);
        let b = due.len();
        let gate_bias = (f.dg.clone() * scale.clone()).sum_dim(1).mul_scalar(2.0);
        let actor_bias = (f.dz.clone() * scale.clone()).sum_dim(1);
        let gates = gate_bias.dims()[2];
        let update = Update {
            lstm: LowRank {
                left: Tensor::cat(vec![f.x, f.h_prev], 2),
                right: f.dg * scale.clone(),
            },
            actor: LowRank {
                left: f.h,
                right: f.dz * scale,
            },
            gate_bias: gate_bias.reshape([b, gates]),
            actor_bias: actor_bias.reshape([b, NUM_ACTIONS]),
        };
        // Each due row writes the slot after its updates in force.
        let slot: Vec<Option<usize>> = due
            .iter()
            .zip(&s.adapted)
            .map(|(d, a)| d.then_some(*a))
            .collect();
        s.overlay = Some(Overlay::write(s.overlay.take(), update, &slot));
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

//! The A3C loss of the reference (`runners/train_util.py::a3c_loss`, docs/PROTOCOL.md §3) and action
//! sampling.

use burn::prelude::*;
use burn::tensor::activation::{log_softmax, softmax};
use rand::{Rng, RngExt};

use crate::blocks::NUM_ACTIONS;

/// Coefficients of the A3C loss.
#[derive(Config, Debug, PartialEq)]
pub struct A3cLossConfig {
    /// Entropy coefficient β, reference 0.01.
    #[config(default = 0.01)]
    pub entropy: f64,
    /// Coefficient of the value loss in the total, reference 0.5 (on `Σ ½(R − V)²`, so 0.25 on
    /// the squared error).
    #[config(default = 0.5)]
    pub value: f64,
}

/// What the loss needs besides the network outputs, one entry per row of the unrolled
/// outputs (`t`-major, `T·B`).
#[derive(Debug, Clone, Copy)]
pub struct LossTargets<'a> {
    /// The action taken at each row.
    pub actions: &'a [usize],
    /// Advantages (the reference's GAE with τ = 1: `R_t − V_t`, computed by the trainer and
    /// treated as constants).
    pub advantages: &'a [f32],
    /// Discounted returns `R_t` (targets of the critic).
    pub returns: &'a [f32],
    /// Optional weight per row (1 for real steps, 0 for padding after an episode ended);
    /// `None` for all ones.
    pub weights: Option<&'a [f32]>,
}

/// The loss and its parts, each a one-element tensor (in the autodiff graph of the outputs).
#[derive(Debug, Clone)]
pub struct A3cLoss {
    /// `policy + value_coef · value`: what to differentiate.
    pub total: Tensor<1>,
    /// `Σ −log π(a)·A − β·Σ H(π)`.
    pub policy: Tensor<1>,
    /// `Σ ½ (R − V)²`.
    pub value: Tensor<1>,
    /// `Σ H(π)` (reported; it enters `policy` with weight −β).
    pub entropy: Tensor<1>,
}

impl A3cLossConfig {
    /// The loss of logits `[N, 6]` and values `[N, 1]` (for example [`crate::Unrolled`]'s).
    ///
    /// Sums over rows, as the reference sums over the steps of its batch-1 rollout.
    ///
    /// # Panics
    /// When the targets do not have one entry per row, or an action is not below 6.
    pub fn loss(&self, logits: Tensor<2>, values: Tensor<2>, t: LossTargets<'_>) -> A3cLoss {
        let [n, a] = logits.dims();
        assert_eq!(a, NUM_ACTIONS, "logits over the six actions");
        assert_eq!(values.dims(), [n, 1], "one value per row");
        assert!(
            t.actions.len() == n && t.advantages.len() == n && t.returns.len() == n,
            "one target per row"
        );
        assert!(
            t.actions.iter().all(|a| *a < NUM_ACTIONS),
            "actions below 6"
        );
        let dev = logits.device();
        let col = |v: Vec<f32>| Tensor::<2>::from_data(TensorData::new(v, [n, 1]), &dev);
        let w = t.weights.map(|w| {
            assert_eq!(w.len(), n, "one weight per row");
            col(w.to_vec())
        });
        let weigh = |x: Tensor<2>| match &w {
            Some(w) => x * w.clone(),
            None => x,
        };
        let logp = log_softmax(logits.clone(), 1);
        let p = softmax(logits, 1);
        let entropy = weigh((p * logp.clone()).sum_dim(1).neg());
        let actions: Vec<i64> = t.actions.iter().map(|a| *a as i64).collect();
        let idx = Tensor::<2, Int>::from_data(TensorData::new(actions, [n, 1]), &dev);
        let logp_a = logp.gather(1, idx);
        let adv = col(t.advantages.to_vec());
        let pg = weigh(logp_a.neg() * adv).sum();
        let entropy = entropy.sum();
        let policy = pg - entropy.clone().mul_scalar(self.entropy);
        let value = weigh(
            (col(t.returns.to_vec()) - values)
                .powi_scalar(2)
                .mul_scalar(0.5),
        )
        .sum();
        A3cLoss {
            total: policy.clone() + value.clone().mul_scalar(self.value),
            policy,
            value,
            entropy,
        }
    }
}

/// Samples one action per row from the softmax of `logits` `[B, 6]` (the reference samples in
/// training and evaluation alike). Reads the probabilities back to the host.
pub fn sample_actions(logits: &Tensor<2>, rng: &mut impl Rng) -> Vec<usize> {
    let p = crate::to_vec(softmax(logits.clone().detach(), 1));
    p.chunks_exact(NUM_ACTIONS)
        .map(|row| {
            let u: f32 = rng.random();
            let mut acc = 0.0;
            for (i, pi) in row.iter().enumerate() {
                acc += pi;
                if u < acc {
                    return i;
                }
            }
            NUM_ACTIONS - 1
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_loss_matches_a_hand_computed_case() {
        let dev = Device::flex();
        // Uniform logits: log π = −ln 6, entropy ln 6 per row.
        let logits = Tensor::<2>::zeros([2, 6], &dev);
        let values = Tensor::<2>::from_data(TensorData::new(vec![0.5f32, -1.0], [2, 1]), &dev);
        let l = A3cLossConfig::new().loss(
            logits,
            values,
            LossTargets {
                actions: &[0, 3],
                advantages: &[1.0, -2.0],
                returns: &[1.5, 0.0],
                weights: None,
            },
        );
        let ln6 = 6f32.ln();
        let pg = ln6 * 1.0 + ln6 * -2.0;
        let ent = 2.0 * ln6;
        let value = 0.5 * (1.0f32 + 1.0);
        let s = |t: Tensor<1>| t.into_scalar::<f32>();
        approx::assert_relative_eq!(s(l.entropy), ent, max_relative = 1e-5);
        approx::assert_relative_eq!(s(l.policy.clone()), pg - 0.01 * ent, max_relative = 1e-5);
        approx::assert_relative_eq!(s(l.value), value, max_relative = 1e-5);
        approx::assert_relative_eq!(
            s(l.total),
            pg - 0.01 * ent + 0.5 * value,
            max_relative = 1e-5
        );
    }

    #[test]
    fn weights_drop_padded_rows() {
        let dev = Device::flex();
        let logits = Tensor::<2>::zeros([2, 6], &dev);
        let values = Tensor::<2>::zeros([2, 1], &dev);
        let t = |w| LossTargets {
            actions: &[1, 2],
            advantages: &[1.0, 5.0],
            returns: &[1.0, 9.0],
            weights: w,
        };
        let cfg = A3cLossConfig::new();
        let full = cfg.loss(logits.clone(), values.clone(), t(Some(&[1.0, 0.0])));
        let one = cfg.loss(
            logits.narrow(0, 0, 1),
            values.narrow(0, 0, 1),
            LossTargets {
                actions: &[1],
                advantages: &[1.0],
                returns: &[1.0],
                weights: None,
            },
        );
        approx::assert_relative_eq!(
            full.total.into_scalar::<f32>(),
            one.total.into_scalar::<f32>(),
            max_relative = 1e-6
        );
    }

    #[test]
    fn sampling_follows_the_probabilities() {
        let dev = Device::flex();
        let mut logits = vec![-30.0f32; 12];
        logits[4] = 0.0; // row 0: always action 4
        logits[6] = 0.0; // row 1: actions 0 and 1 equally
        logits[7] = 0.0;
        let t = Tensor::<2>::from_data(TensorData::new(logits, [2, 6]), &dev);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut ones = 0;
        for _ in 0..2000 {
            let a = sample_actions(&t, &mut rng);
            assert_eq!(a[0], 4);
            assert!(a[1] < 2);
            ones += a[1];
        }
        assert!((ones as f64 / 2000.0 - 0.5).abs() < 0.05);
    }
}

//! The shared optimiser: burn's Adam, or the reference's `SharedAdam` placement of ε.
//!
//! The reference's `SharedAdam` (SAVN / MJOLNIR / RS `optimizers/shared_adam.py`) adds ε to
//! √v *before* the bias correction:
//!
//! ```text
//! p -= lr · √(1 − β₂ᵗ) / (1 − β₁ᵗ) · m / (√v + ε)        (reference)
//! p -= lr · m̂ / (√v̂ + ε),  m̂ = m / (1 − β₁ᵗ),  v̂ = v / (1 − β₂ᵗ)   (burn, PyTorch's Adam)
//! ```
//!
//! The first is the second with ε replaced by ε / √(1 − β₂ᵗ): with the reference's ε = 1e-3 and
//! β₂ = 0.999 that is 0.032 at the first update, 0.0032 at the 100th, 0.0013 at the 1,000th and
//! ε itself after about 5,000. `a3c.adam_eps_placement = "reference"` ([`EpsPlacement`]) trains with the
//! reference's placement; both keep the same state (moments, AMSGrad's maximum, step count),
//! so checkpoints of either load into the other.

use agents::burn::optim::{
    AdamConfig, AdamState, AdaptiveMomentumState, LearningRate, ModuleOptimizer, Optimizer,
};
use agents::burn::prelude::*;
use serde::{Deserialize, Serialize};

/// Where Adam adds ε ([`crate::config::A3cSection::adam_eps_placement`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EpsPlacement {
    /// After the bias correction, `m̂ / (√v̂ + ε)`: burn's Adam, as PyTorch's `torch.optim.Adam`.
    #[default]
    Corrected,
    /// Before it, `√(1 − β₂ᵗ) / (1 − β₁ᵗ) · m / (√v + ε)`: the reference's `SharedAdam`.
    Reference,
}

/// The optimiser of a run: Adam with `beta1`, `beta2`, `eps` and AMSGrad as given, ε placed
/// as `placement` says.
pub fn adam(
    beta1: f32,
    beta2: f32,
    eps: f32,
    amsgrad: bool,
    placement: EpsPlacement,
) -> ModuleOptimizer {
    match placement {
        EpsPlacement::Corrected => AdamConfig::new()
            .with_beta_1(beta1)
            .with_beta_2(beta2)
            .with_epsilon(eps)
            .with_amsgrad(amsgrad)
            .init(),
        EpsPlacement::Reference => ModuleOptimizer::from(SharedAdam {
            beta1,
            beta2,
            eps,
            amsgrad,
        }),
    }
}

/// The reference's `SharedAdam` step (ε before the bias correction), on burn's Adam state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SharedAdam {
    /// β₁.
    pub beta1: f32,
    /// β₂.
    pub beta2: f32,
    /// ε, added to √v.
    pub eps: f32,
    /// AMSGrad: divide by the running maximum of v.
    pub amsgrad: bool,
}

impl Optimizer for SharedAdam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        let (b1, b2) = (self.beta1, self.beta2);
        let mut momentum = match state {
            Some(AdamState { momentum: s }) => {
                let m1 = s
                    .moment_1
                    .mul_scalar(b1)
                    .add(grad.clone().mul_scalar(1.0 - b1));
                let m2 = s
                    .moment_2
                    .mul_scalar(b2)
                    .add(grad.square().mul_scalar(1.0 - b2));
                let mut next = AdaptiveMomentumState::new(s.time + 1, m1, m2);
                next.max_moment_2 = s.max_moment_2;
                next
            }
            None => AdaptiveMomentumState::new(
                1,
                grad.clone().mul_scalar(1.0 - b1),
                grad.square().mul_scalar(1.0 - b2),
            ),
        };
        if self.amsgrad {
            let v = momentum.moment_2.clone();
            momentum.max_moment_2 = Some(match momentum.max_moment_2.take() {
                Some(max) => max.max_pair(v),
                None => v,
            });
        }
        let t = i32::try_from(momentum.time).unwrap_or(i32::MAX);
        let step = lr * f64::from((1.0 - b2.powi(t)).sqrt() / (1.0 - b1.powi(t)));
        let v = momentum
            .max_moment_2
            .as_ref()
            .unwrap_or(&momentum.moment_2)
            .clone();
        let delta = momentum
            .moment_1
            .clone()
            .div(v.sqrt().add_scalar(self.eps))
            .mul_scalar(step);
        (tensor - delta, Some(AdamState::new(momentum)))
    }

    fn to_device<const D: usize>(state: Self::State<D>, device: &Device) -> Self::State<D> {
        AdamState::new(state.momentum.to_device(device))
    }
}

#[cfg(test)]
mod tests {
    use agents::burn::module::Param;
    use agents::burn::nn::{Linear, LinearConfig};
    use agents::burn::optim::GradientsParams;

    use super::*;

    /// The reference's update written out on plain floats, one parameter, three steps.
    fn reference_steps(grads: &[f32], lr: f64, eps: f32) -> f32 {
        let (b1, b2) = (0.9f32, 0.999f32);
        let (mut p, mut m, mut v, mut vmax) = (0.5f32, 0.0f32, 0.0f32, 0.0f32);
        for (k, g) in grads.iter().enumerate() {
            let t = (k + 1) as i32;
            m = b1 * m + (1.0 - b1) * g;
            v = b2 * v + (1.0 - b2) * g * g;
            vmax = vmax.max(v);
            let step = lr as f32 * (1.0 - b2.powi(t)).sqrt() / (1.0 - b1.powi(t));
            p -= step * m / (vmax.sqrt() + eps);
        }
        p
    }

    /// Three steps of `opt` on a 1×1 linear layer (no bias) whose weight starts at 0.5, with
    /// the loss `w · x` so that the gradient is `x`.
    fn steps(mut opt: ModuleOptimizer, xs: &[f32], lr: f64) -> f32 {
        let dev = Device::flex().autodiff();
        let mut layer: Linear = LinearConfig::new(1, 1).with_bias(false).init(&dev);
        layer.weight = Param::from_tensor(Tensor::from_data([[0.5f32]], &dev));
        for x in xs {
            let out = layer.forward(Tensor::<2>::from_data([[*x]], &dev));
            let grads = GradientsParams::from_grads(out.sum().backward(), &layer);
            layer = opt.step(lr, layer, grads);
        }
        agents::to_vec(layer.weight.val())[0]
    }

    #[test]
    fn shared_adam_follows_the_reference_formula_and_differs_from_burn_early() {
        let xs = [0.004f32, -0.002, 0.003];
        let (lr, eps) = (1e-2, 1e-3);
        let reference = reference_steps(&xs, lr, eps);
        let ours = steps(
            adam(0.9, 0.999, eps, true, EpsPlacement::Reference),
            &xs,
            lr,
        );
        assert!((ours - reference).abs() < 1e-6, "{ours} vs {reference}");
        // With gradients below ε the two placements part: burn's steps are larger.
        let burn = steps(
            adam(0.9, 0.999, eps, true, EpsPlacement::Corrected),
            &xs,
            lr,
        );
        assert!(
            (0.5 - burn).abs() > 2.0 * (0.5 - ours).abs(),
            "{burn} vs {ours}"
        );
    }

    #[test]
    fn placements_name_themselves_in_toml() {
        #[derive(Deserialize, Serialize)]
        struct W {
            p: EpsPlacement,
        }
        let w: W = toml::from_str("p = \"reference\"").unwrap();
        assert_eq!(w.p, EpsPlacement::Reference);
        assert_eq!(
            toml::to_string(&W {
                p: EpsPlacement::Corrected
            })
            .unwrap()
            .trim(),
            "p = \"corrected\""
        );
    }
}

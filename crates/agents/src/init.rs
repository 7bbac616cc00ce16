//! The reference's weight initialisation, drawn on the host from a seeded generator.
//!
//! SAVN's `utils/net_util.py` (docs/PROTOCOL.md §3):
//! - [`weights_init`]: every Conv/Linear that exists when `self.apply(weights_init)` runs gets
//!   `U(±√(6 / (fan_in + fan_out)))` weights and zero biases (for a 1×1 conv the fans are the
//!   channel counts);
//! - `conv1` is then scaled by the ReLU gain √2;
//! - [`norm_rows`]: actor rows get L2 norm 0.01 and critic rows 1.0 (Gaussian directions);
//! - layers created after `apply` (GCN and MJOLNIR graph layers, the TCN) keep PyTorch's
//!   default, [`torch_default`]: `U(±1/√fan_in)` for weights and biases;
//! - `LSTMCell` weights keep PyTorch's default `U(±1/√hidden)`; its biases are zeroed.
//!
//! Weights are drawn here rather than through burn's lazy initialisers so that a seed fixes
//! every value independently of the device's generator and of initialisation order.

use burn::module::Param;
use burn::nn::Linear;
use burn::prelude::*;
use rand::{Rng, RngExt};

/// A weight matrix in burn's `[d_input, d_output]` layout, row-major, with its bias.
pub(crate) struct Dense {
    pub(crate) d_in: usize,
    pub(crate) d_out: usize,
    pub(crate) weight: Vec<f32>,
    pub(crate) bias: Option<Vec<f32>>,
}

impl Dense {
    /// The burn layer on `device`.
    pub(crate) fn into_linear(self, device: &Device) -> Linear {
        Linear {
            weight: Param::from_tensor(Tensor::<2>::from_data(
                TensorData::new(self.weight, [self.d_in, self.d_out]),
                device,
            )),
            bias: self.bias.map(|b| {
                let n = b.len();
                Param::from_tensor(Tensor::<1>::from_data(TensorData::new(b, [n]), device))
            }),
        }
    }
}

fn uniform(rng: &mut impl Rng, n: usize, bound: f32) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-bound..=bound)).collect()
}

/// `weights_init` of the reference for a `d_in → d_out` layer whose fans are `fan_in` and
/// `fan_out` (they differ from `d_in`, `d_out` when one reference layer is split into
/// blocks), times `gain`; zero bias when `bias`.
pub(crate) fn weights_init(
    rng: &mut impl Rng,
    d_in: usize,
    d_out: usize,
    fans: (usize, usize),
    gain: f32,
    bias: bool,
) -> Dense {
    let bound = gain * (6.0 / (fans.0 + fans.1) as f32).sqrt();
    Dense {
        d_in,
        d_out,
        weight: uniform(rng, d_in * d_out, bound),
        bias: bias.then(|| vec![0.0; d_out]),
    }
}

/// PyTorch's default `nn.Linear` / `nn.Conv1d` initialisation: weights and bias
/// `U(±1/√fan_in)`.
pub(crate) fn torch_default(
    rng: &mut impl Rng,
    d_in: usize,
    d_out: usize,
    fan_in: usize,
    bias: bool,
) -> Dense {
    let bound = 1.0 / (fan_in as f32).sqrt();
    let weight = uniform(rng, d_in * d_out, bound);
    Dense {
        d_in,
        d_out,
        weight,
        bias: bias.then(|| uniform(rng, d_out, bound)),
    }
}

/// PyTorch's default `LSTMCell` weights `U(±1/√hidden)` with the bias zeroed (the reference
/// zeroes `bias_ih` and `bias_hh` after construction).
pub(crate) fn lstm_weights(rng: &mut impl Rng, d_in: usize, hidden: usize, bias: bool) -> Dense {
    let bound = 1.0 / (hidden as f32).sqrt();
    Dense {
        d_in,
        d_out: 4 * hidden,
        weight: uniform(rng, d_in * 4 * hidden, bound),
        bias: bias.then(|| vec![0.0; 4 * hidden]),
    }
}

/// One standard normal draw (Box–Muller).
pub(crate) fn standard_normal(rng: &mut impl Rng) -> f32 {
    loop {
        let u1: f64 = rng.random();
        let u2: f64 = rng.random();
        if u1 > f64::MIN_POSITIVE {
            return ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32;
        }
    }
}

/// `norm_col_init` of the reference: Gaussian weights with every output unit's weight vector
/// (a row of PyTorch's `[out, in]`, a column of burn's `[in, out]`) scaled to L2 norm `norm`;
/// zero bias.
pub(crate) fn norm_rows(rng: &mut impl Rng, d_in: usize, d_out: usize, norm: f32) -> Dense {
    let mut w: Vec<f32> = (0..d_in * d_out).map(|_| standard_normal(rng)).collect();
    for o in 0..d_out {
        let len: f32 = (0..d_in)
            .map(|i| w[i * d_out + o].powi(2))
            .sum::<f32>()
            .sqrt();
        let s = if len > 0.0 { norm / len } else { 0.0 };
        for i in 0..d_in {
            w[i * d_out + o] *= s;
        }
    }
    Dense {
        d_in,
        d_out,
        weight: w,
        bias: Some(vec![0.0; d_out]),
    }
}

/// A trainable parameter from host values.
pub(crate) fn param<const D: usize>(
    values: Vec<f32>,
    shape: [usize; D],
    device: &Device,
) -> Param<Tensor<D>> {
    Param::from_tensor(Tensor::<D>::from_data(
        TensorData::new(values, shape),
        device,
    ))
}

/// A frozen (non-trainable) parameter from host values: saved with the model, never given a
/// gradient.
pub(crate) fn frozen<const D: usize>(
    values: Vec<f32>,
    shape: [usize; D],
    device: &Device,
) -> Param<Tensor<D>> {
    param(values, shape, device).set_require_grad(false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn weights_init_respects_its_bound_and_zero_bias() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let d = weights_init(&mut rng, 138, 64, (138, 64), 1.0, true);
        let bound = (6.0f32 / 202.0).sqrt();
        assert!(d.weight.iter().all(|w| w.abs() <= bound));
        let max = d.weight.iter().fold(0.0f32, |m, w| m.max(w.abs()));
        assert!(max > 0.9 * bound, "the draws fill the interval");
        assert!(d.bias.unwrap().iter().all(|b| b.abs() < f32::EPSILON));
    }

    #[test]
    fn norm_rows_gives_each_output_unit_the_norm() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let d = norm_rows(&mut rng, 32, 6, 0.01);
        for o in 0..6 {
            let n: f32 = (0..32)
                .map(|i| d.weight[i * 6 + o].powi(2))
                .sum::<f32>()
                .sqrt();
            approx::assert_relative_eq!(n, 0.01, max_relative = 1e-5);
        }
    }

    #[test]
    fn standard_normal_has_unit_moments() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let xs: Vec<f32> = (0..20_000).map(|_| standard_normal(&mut rng)).collect();
        let mean = xs.iter().sum::<f32>() / xs.len() as f32;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / xs.len() as f32;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
    }
}

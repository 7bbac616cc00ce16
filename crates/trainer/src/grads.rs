//! Global gradient-norm clipping (PyTorch's `clip_grad_norm_`), which burn's per-parameter
//! clipping is not.

use agents::ParamEntry;
use agents::burn::optim::GradientsParams;
use agents::burn::tensor::Tensor;

/// Scales all gradients in `grads` by `min(1, max_norm / ‖g‖)`, `‖g‖` the L2 norm over every
/// parameter in `params`, and returns `‖g‖` before clipping. `max_norm <= 0` only measures.
pub fn clip_global_norm(grads: &mut GradientsParams, params: &[ParamEntry], max_norm: f32) -> f32 {
    let mut sq = 0.0f64;
    for p in params {
        sq += f64::from(match p.shape.len() {
            1 => sq_norm::<1>(grads, p),
            2 => sq_norm::<2>(grads, p),
            3 => sq_norm::<3>(grads, p),
            4 => sq_norm::<4>(grads, p),
            _ => 0.0,
        });
    }
    let norm = sq.sqrt() as f32;
    if max_norm > 0.0 && norm > max_norm && norm.is_finite() {
        let scale = max_norm / (norm + 1e-6);
        for p in params {
            match p.shape.len() {
                1 => rescale::<1>(grads, p, scale),
                2 => rescale::<2>(grads, p, scale),
                3 => rescale::<3>(grads, p, scale),
                4 => rescale::<4>(grads, p, scale),
                _ => {}
            }
        }
    }
    norm
}

fn sq_norm<const D: usize>(grads: &GradientsParams, p: &ParamEntry) -> f32 {
    match grads.get::<D>(p.id) {
        Some(g) => {
            let s: Tensor<1> = (g.clone() * g).sum();
            agents::to_vec(s).first().copied().unwrap_or(0.0)
        }
        None => 0.0,
    }
}

fn rescale<const D: usize>(grads: &mut GradientsParams, p: &ParamEntry, scale: f32) {
    if let Some(g) = grads.remove::<D>(p.id) {
        grads.register(p.id, g.mul_scalar(scale));
    }
}

#[cfg(test)]
mod tests {
    use agents::burn::module::{Module, Param};
    use agents::burn::prelude::*;
    use agents::burn::tensor::TensorData;

    use super::*;

    #[derive(Module, Debug)]
    struct Two {
        a: Param<Tensor<1>>,
        b: Param<Tensor<2>>,
    }

    #[test]
    fn clips_to_the_global_norm() {
        let dev = Device::flex().autodiff();
        let m = Two {
            a: Param::from_tensor(Tensor::from_data(
                TensorData::new(vec![1.0f32, 2.0], [2]),
                &dev,
            )),
            b: Param::from_tensor(Tensor::from_data(
                TensorData::new(vec![2.0f32], [1, 1]),
                &dev,
            )),
        };
        // loss = 3·Σa + 4·Σb → grads (3, 3) and (4): norm √34.
        let loss = m.a.val().sum().mul_scalar(3.0) + m.b.val().sum().mul_scalar(4.0);
        let mut g = GradientsParams::from_grads(loss.backward(), &m);
        let params = agents::parameters(&m);
        let before = clip_global_norm(&mut g, &params, 1.0);
        approx::assert_relative_eq!(before, 34f32.sqrt(), epsilon = 1e-5);
        let after = clip_global_norm(&mut g, &params, 0.0);
        approx::assert_relative_eq!(after, 1.0, epsilon = 1e-4);
        // Below the limit nothing changes.
        let again = clip_global_norm(&mut g, &params, 10.0);
        approx::assert_relative_eq!(again, after, epsilon = 1e-6);
    }
}

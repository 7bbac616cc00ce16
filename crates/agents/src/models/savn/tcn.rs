//! SAVN's learned interaction loss (`models/tcn.py`): two causal 1-D convolutions and the
//! gradient of their output norm w.r.t. their input, as tensor expressions.

use burn::module::Param;
use burn::prelude::*;
use burn::tensor::activation::leaky_relu;

/// Leaky-ReLU slope of the TCN (PyTorch's default 0.01).
const SLOPE: f64 = 0.01;

/// SAVN's learned interaction loss: two causal 1-D convolutions over `[window, H + 6]`.
///
/// Each kernel-2 convolution is stored as its two taps: `tap1` multiplies `x[l]`, `tap0`
/// multiplies `x[l − d]` (the reference's `weight[:, :, 1]` and `weight[:, :, 0]`).
#[derive(Module, Debug)]
pub struct Tcn {
    pub(crate) b0_tap0: Param<Tensor<2>>,
    pub(crate) b0_tap1: Param<Tensor<2>>,
    pub(crate) b0_bias: Param<Tensor<1>>,
    pub(crate) b1_tap0: Param<Tensor<2>>,
    pub(crate) b1_tap1: Param<Tensor<2>>,
    pub(crate) b1_bias: Param<Tensor<1>>,
}

fn shift_right(x: Tensor<3>, k: usize) -> Tensor<3> {
    let [b, c, l] = x.dims();
    let z = Tensor::zeros([b, c, k], &x.device());
    Tensor::cat(vec![z, x.narrow(2, 0, l - k)], 2)
}

fn shift_left(x: Tensor<3>, k: usize) -> Tensor<3> {
    let [b, c, l] = x.dims();
    let z = Tensor::zeros([b, c, k], &x.device());
    Tensor::cat(vec![x.narrow(2, k, l - k), z], 2)
}

fn lrelu_slope(u: &Tensor<3>) -> Tensor<3> {
    u.clone()
        .greater_elem(0.0)
        .float()
        .mul_scalar(1.0 - SLOPE)
        .add_scalar(SLOPE)
}

impl Tcn {
    fn conv(
        tap0: &Param<Tensor<2>>,
        tap1: &Param<Tensor<2>>,
        bias: &Param<Tensor<1>>,
        x: Tensor<3>,
        d: usize,
    ) -> Tensor<3> {
        let o = bias.dims()[0];
        tap1.val().unsqueeze_dim::<3>(0).matmul(x.clone())
            + tap0.val().unsqueeze_dim::<3>(0).matmul(shift_right(x, d))
            + bias.val().reshape([1, o, 1])
    }

    /// Gradient of the convolution's input from its output gradient.
    fn conv_input_grad(
        tap0: &Param<Tensor<2>>,
        tap1: &Param<Tensor<2>>,
        g: Tensor<3>,
        d: usize,
    ) -> Tensor<3> {
        tap1.val()
            .transpose()
            .unsqueeze_dim::<3>(0)
            .matmul(g.clone())
            + tap0
                .val()
                .transpose()
                .unsqueeze_dim::<3>(0)
                .matmul(shift_left(g, d))
    }

    /// The loss of each row `[B]` for `x` `[B, window, H + 6]`.
    pub(crate) fn loss(&self, x: Tensor<3>) -> Tensor<1> {
        self.loss_and_input_grad(x, false).0
    }

    /// The loss of each row and, when `grad`, its gradient w.r.t. `x`, as tensor expressions
    /// (so that autodiff can differentiate through the gradient).
    pub(crate) fn loss_and_input_grad(
        &self,
        x: Tensor<3>,
        grad: bool,
    ) -> (Tensor<1>, Option<Tensor<3>>) {
        let b = x.dims()[0];
        let u0 = Self::conv(&self.b0_tap0, &self.b0_tap1, &self.b0_bias, x, 1);
        let a0 = leaky_relu(u0.clone(), SLOPE);
        let u1 = Self::conv(&self.b1_tap0, &self.b1_tap1, &self.b1_bias, a0, 2);
        let y = leaky_relu(u1.clone(), SLOPE); // [B, 1, L]
        let norm = y.clone().powi_scalar(2).sum_dims(&[1, 2]).sqrt(); // [B, 1, 1]
        let loss = norm.clone().reshape([b]);
        if !grad {
            return (loss, None);
        }
        let gy = y / norm.clamp_min(1e-12);
        let gu1 = gy * lrelu_slope(&u1);
        let ga0 = Self::conv_input_grad(&self.b1_tap0, &self.b1_tap1, gu1, 2);
        let gu0 = ga0 * lrelu_slope(&u0);
        let gx = Self::conv_input_grad(&self.b0_tap0, &self.b0_tap1, gu0, 1);
        (loss, Some(gx))
    }
}

//! Fixtures shared by the integration tests: seeded random inputs, rollouts and parameter
//! perturbations.

#![allow(dead_code, reason = "each test binary uses a part of the fixtures")]

use agents::{ActorCritic, InputLayout, Inputs, OBJSTATE_COLS, Rollout, to_vec};
use burn::module::{Module, ModuleMapper, Param, ParamId};
use burn::prelude::*;
use rand::{Rng, RngExt};

/// Inputs with plausible value ranges: map fractions in [0, 1], GloVe-like targets, sparse
/// object context.
pub(crate) fn random_inputs(
    layout: InputLayout,
    rows: usize,
    rng: &mut impl Rng,
    dropout: bool,
) -> Inputs {
    let mut i = Inputs::zeros(layout, rows);
    for v in &mut i.visual {
        *v = rng.random::<f32>();
    }
    for v in &mut i.target {
        *v = (rng.random::<f32>() - 0.5) * 0.7;
    }
    for node in i.objstate.chunks_exact_mut(OBJSTATE_COLS) {
        if rng.random::<f32>() < 0.3 {
            node[0] = 1.0;
            for c in &mut node[1..4] {
                *c = rng.random::<f32>();
            }
        }
        node[4] = rng.random::<f32>() - 0.2;
    }
    if dropout {
        i.sample_dropout(rng);
    }
    i
}

/// `steps` random steps of `batch` environments; row 1 (when it exists) starts a new episode
/// at step `restart`.
pub(crate) fn random_rollout(
    layout: InputLayout,
    batch: usize,
    steps: usize,
    restart: Option<usize>,
    rng: &mut impl Rng,
    dropout: bool,
) -> Rollout {
    let mut r = Rollout::new(layout, batch);
    for t in 0..steps {
        let starts: Vec<bool> = (0..batch).map(|b| b == 1 && Some(t) == restart).collect();
        r.push(&random_inputs(layout, batch, rng, dropout), &starts);
    }
    r
}

/// Steps `forward` through a rollout (the reference's way), resetting rows at their starts.
pub(crate) fn step_by_step<M: ActorCritic>(m: &M, r: &Rollout) -> (Vec<f32>, Vec<f32>) {
    let mut state = m.initial_state(r.batch);
    let (mut logits, mut values) = (Vec::new(), Vec::new());
    for t in 0..r.len() {
        state.reset_rows(r.starts_at(t));
        let out = m.forward(&r.step(t), state);
        logits.extend(to_vec(out.logits));
        values.extend(to_vec(out.value));
        state = out.state;
    }
    (logits, values)
}

/// Adds `eps` to entry `index` of the parameter `id`.
pub(crate) struct Perturb {
    pub(crate) id: ParamId,
    pub(crate) index: usize,
    pub(crate) eps: f64,
}

impl ModuleMapper for Perturb {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        if param.id != self.id {
            return param;
        }
        let id = param.id;
        let t = param.val();
        let dims = t.dims();
        let device = t.device();
        let n: usize = dims.iter().product();
        let mut delta = vec![0.0f32; n];
        delta[self.index] = 1.0;
        let d = Tensor::<D>::from_data(TensorData::new(delta, dims), &device).mul_scalar(self.eps);
        let v = (t + d).detach();
        let v = if device.is_autodiff() {
            v.require_grad()
        } else {
            v
        };
        Param::initialized(id, v)
    }
}

/// `model` with entry `index` of parameter `id` moved by `eps`.
pub(crate) fn perturbed<M: Module>(model: &M, id: ParamId, index: usize, eps: f64) -> M {
    model.clone().map(&mut Perturb { id, index, eps })
}

/// Largest absolute value.
pub(crate) fn max_abs(v: &[f32]) -> f32 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Largest absolute difference.
pub(crate) fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

struct Values(Vec<Vec<f32>>);

impl burn::module::ModuleVisitor for Values {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0.push(to_vec(param.val()));
    }
}

/// The values of every float parameter, in visiting order.
pub(crate) fn param_values<M: Module>(m: &M) -> Vec<Vec<f32>> {
    let mut v = Values(Vec::new());
    m.visit(&mut v);
    v.0
}

/// Scales every trainable parameter by `scale` and adds seeded uniform noise of amplitude
/// `noise`: moves a freshly initialised model away from exact zeros (zero biases meet zero
/// inputs at episode start, a ReLU kink where finite differences are meaningless) and from the
/// near-uniform policy of the 0.01-norm actor initialisation.
pub(crate) struct Jitter {
    pub(crate) rng: rand_chacha::ChaCha8Rng,
    pub(crate) scale: f64,
    pub(crate) noise: f32,
}

impl ModuleMapper for Jitter {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let id = param.id;
        let t = param.val();
        if !t.is_require_grad() && t.device().is_autodiff() {
            return param;
        }
        let dims = t.dims();
        let device = t.device();
        let n: usize = dims.iter().product();
        let noise: Vec<f32> = (0..n)
            .map(|_| (self.rng.random::<f32>() * 2.0 - 1.0) * self.noise)
            .collect();
        let d = Tensor::<D>::from_data(TensorData::new(noise, dims), &device);
        let v = (t.mul_scalar(self.scale) + d).detach();
        let v = if device.is_autodiff() {
            v.require_grad()
        } else {
            v
        };
        Param::initialized(id, v)
    }
}

/// `model` jittered as [`Jitter`] describes.
pub(crate) fn jittered<M: Module>(model: M, seed: u64, scale: f64, noise: f32) -> M {
    use rand::SeedableRng;
    model.map(&mut Jitter {
        rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        scale,
        noise,
    })
}

//! SAVN's hand-written inner-loop gradient and the exact meta-gradient through it, checked
//! against central finite differences in double precision (this test binary sets the flex
//! device's float type to f64 before creating any tensor).

mod common;

use std::sync::Once;

use agents::{
    A3cConfig, A3cLossConfig, ActorCritic, LossTargets, ParamEntry, RecurrentState, Savn,
    SavnConfig, VisualConfig, parameters, to_vec,
};
use burn::optim::GradientsParams;
use burn::prelude::*;
use burn::tensor::FloatDType;
use common::{jittered, perturbed, random_inputs, random_rollout};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn f64_device() -> Device {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let mut d = Device::flex();
        d.configure(FloatDType::F64)
            .expect("flex's float type is set before any tensor exists");
    });
    Device::flex()
}

/// A small SAVN: every layer of the reference, tiny widths, a 3-step window, large inner
/// learning rate so that second-order terms are far above rounding.
fn tiny(inner_lr: f64, limit: usize) -> SavnConfig {
    SavnConfig::new()
        .with_base(
            A3cConfig::new()
                .with_visual(
                    VisualConfig::new()
                        .with_channels(4)
                        .with_conv_width(3)
                        .with_target_width(4)
                        .with_action_width(3)
                        .with_pointwise_width(2),
                )
                .with_hidden(5)
                .with_seed(11),
        )
        .with_window(3)
        .with_tcn_hidden(4)
        .with_gradient_limit(limit)
        .with_inner_lr(inner_lr)
}

fn entry<'a>(ps: &'a [ParamEntry], path: &str) -> &'a ParamEntry {
    ps.iter().find(|p| p.path == path).unwrap_or_else(|| {
        panic!(
            "no parameter {path} in {:?}",
            ps.iter().map(|p| &p.path).collect::<Vec<_>>()
        )
    })
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_data().convert::<f64>().iter::<f64>().sum()
}

/// Runs the window's steps from the initial state.
fn run_window(m: &Savn, steps: &[agents::Inputs]) -> RecurrentState {
    let mut s = m.initial_state(steps[0].rows);
    for i in steps {
        s = m.forward(i, s).state;
    }
    s
}

fn assert_close(what: &str, analytic: f64, numeric: f64) {
    let tol = 1e-8 + 1e-6 * analytic.abs().max(numeric.abs());
    assert!(
        (analytic - numeric).abs() <= tol,
        "{what}: analytic {analytic:e}, finite differences {numeric:e}"
    );
}

#[test]
fn the_hand_written_inner_gradient_matches_finite_differences() {
    let dev = f64_device();
    let m = jittered(tiny(1e-4, 4).init(&dev), 5, 3.0, 0.2);
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let steps: Vec<_> = (0..3)
        .map(|_| random_inputs(m.info().layout, 2, &mut rng, true))
        .collect();
    let state = run_window(&m, &steps);
    let g = m.inner_gradient(&state).expect("the window is full");
    let loss = |m: &Savn| {
        scalar(
            m.interaction_loss(&run_window(m, &steps))
                .expect("full")
                .sum(),
        )
    };
    approx::assert_relative_eq!(scalar(g.loss.clone().sum()), loss(&m), max_relative = 1e-12);
    let ps = parameters(&m);
    let checks: [(&str, Vec<f32>); 6] = [
        ("base.lstm.inputs.0.weight", to_vec(g.w_ih)),
        ("base.lstm.inputs.0.bias", to_vec(g.b_gates.clone())),
        ("base.lstm.hh.weight", to_vec(g.w_hh)),
        ("base.lstm.hh.bias", to_vec(g.b_gates)),
        ("base.heads.actor.weight", to_vec(g.w_actor)),
        ("base.heads.actor.bias", to_vec(g.b_actor)),
    ];
    let eps = 1e-6;
    let mut largest = 0.0f64;
    for (path, analytic) in checks {
        let p = entry(&ps, path);
        assert_eq!(analytic.len(), p.numel(), "{path}");
        // Every entry of the small matrices, a seeded sample of the input matrix.
        let idx: Vec<usize> = if p.numel() <= 120 {
            (0..p.numel()).collect()
        } else {
            (0..40).map(|_| rng.random_range(0..p.numel())).collect()
        };
        for i in idx {
            let up = loss(&perturbed(&m, p.id, i, eps));
            let down = loss(&perturbed(&m, p.id, i, -eps));
            let numeric = (up - down) / (2.0 * eps);
            largest = largest.max(numeric.abs());
            assert_close(&format!("{path}[{i}]"), f64::from(analytic[i]), numeric);
        }
    }
    assert!(
        largest > 1e-3,
        "the check is not vacuous: largest |∂L/∂θ| = {largest}"
    );
}

/// The A3C loss of a fixed rollout of `m` (actions, advantages and returns fixed).
fn meta_loss(m: &Savn, r: &agents::Rollout, seed: u64) -> Tensor<1> {
    let out = m.unroll(r, m.initial_state(r.batch));
    let n = r.inputs.rows;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let actions: Vec<usize> = (0..n).map(|_| rng.random_range(0..6)).collect();
    let adv: Vec<f32> = (0..n).map(|_| rng.random::<f32>() - 0.5).collect();
    let ret: Vec<f32> = (0..n).map(|_| rng.random::<f32>() * 2.0).collect();
    A3cLossConfig::new()
        .loss(
            out.logits,
            out.values,
            LossTargets {
                actions: &actions,
                advantages: &adv,
                returns: &ret,
                weights: None,
            },
        )
        .total
}

#[test]
fn the_meta_gradient_through_two_inner_updates_matches_finite_differences() {
    let dev = f64_device().autodiff();
    let m = jittered(tiny(0.5, 2).init(&dev), 6, 2.0, 0.2);
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    // Nine steps of two rows; row 1 restarts at step 2, so the rows adapt at different times
    // (row 0 before steps 3 and 6, row 1 before steps 5 and 8).
    let r = random_rollout(m.info().layout, 2, 9, Some(2), &mut rng, true);
    let end = m.unroll(&r, m.initial_state(2)).state;
    assert_eq!(end.adaptations(), Some(&[2, 2][..]));
    let loss = meta_loss(&m, &r, 7);
    let grads = GradientsParams::from_grads(loss.backward(), &m);
    let plain = m.valid();
    let f = |m: &Savn| scalar(meta_loss(m, &r, 7));
    let eps = 1e-6;
    let mut tcn_largest = 0.0f64;
    for p in parameters(&m).iter().filter(|p| p.requires_grad) {
        let analytic = match p.shape.len() {
            1 => grads.get::<1>(p.id).map(to_vec),
            2 => grads.get::<2>(p.id).map(to_vec),
            _ => None,
        }
        .unwrap_or_else(|| panic!("no gradient for {}", p.path));
        for k in 0..3 {
            let i = (k * 7919 + 13) % p.numel();
            let numeric = (f(&perturbed(&plain, p.id, i, eps))
                - f(&perturbed(&plain, p.id, i, -eps)))
                / (2.0 * eps);
            assert_close(&format!("{}[{i}]", p.path), f64::from(analytic[i]), numeric);
            if p.path.starts_with("tcn.") {
                tcn_largest = tcn_largest.max(numeric.abs());
            }
        }
    }
    assert!(
        tcn_largest > 1e-4,
        "the learned loss receives a real meta-gradient (largest {tcn_largest:e})"
    );
}

#[test]
fn the_adapt_hook_puts_the_loss_network_in_the_next_steps_graph() {
    // Even from a window cut from the graph, the loss network's parameters reach the next
    // step's outputs through the hand-written update (burn's own autodiff would drop this
    // second-order path and leave them without gradient).
    let dev = f64_device().autodiff();
    let m = tiny(0.5, 2).init(&dev);
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let r = random_rollout(m.info().layout, 1, 4, None, &mut rng, false);
    let mut state = m.initial_state(1);
    for t in 0..3 {
        state = m.forward(&r.step(t), state).state;
    }
    let adapted = {
        let mut s = state.clone().detach();
        m.adapt(&mut s);
        s
    };
    let out = m.forward(&r.step(3), adapted);
    let grads = GradientsParams::from_grads(out.logits.sum().backward(), &m);
    let tcn = parameters(&m)
        .into_iter()
        .filter(|p| p.path.starts_with("tcn."));
    for p in tcn {
        let g = match p.shape.len() {
            1 => grads.get::<1>(p.id).map(to_vec),
            _ => grads.get::<2>(p.id).map(to_vec),
        };
        let g = g.expect("the adaptation keeps the loss network in the graph");
        assert!(
            g.iter().any(|x| *x != 0.0),
            "{} gets gradient through the inner update",
            p.path
        );
    }
}

//! The five models through the public API: shapes at both presets, gradients of every
//! parameter, the batched re-forward against step-by-step stepping, seeded initialisation,
//! checkpoints, and a two-thread A3C update sharing parameters by id.

mod common;

use std::sync::{Arc, Mutex, OnceLock};

use agents::{
    A3cLossConfig, ActorCritic, AnyConfig, AnyModel, Error, LossTargets, ModelKind, Preset, Priors,
    checkpoint, parameters, to_vec,
};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use common::{max_abs, max_diff, param_values, random_inputs, random_rollout, step_by_step};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn priors() -> &'static Priors {
    static P: OnceLock<Priors> = OnceLock::new();
    P.get_or_init(|| {
        Priors::load(
            &scene_core::DataDir::new(ithor_data::shipped().expect("the shipped data"))
                .expect("a data folder"),
        )
        .expect("the shipped priors")
    })
}

fn model(kind: ModelKind, preset: Preset, device: &Device) -> AnyModel {
    AnyConfig::preset(kind, preset)
        .init(priors(), device)
        .expect("the model builds")
}

#[test]
fn every_model_and_preset_gives_the_documented_shapes_at_batch_1_and_8() {
    let dev = Device::flex();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for preset in Preset::ALL {
        for kind in ModelKind::ALL {
            let m = model(kind, preset, &dev);
            let info = m.info();
            assert!(m.num_params() > 0);
            for b in [1, 8] {
                let inputs = random_inputs(info.layout, b, &mut rng, false);
                let out = m.forward(&inputs, m.initial_state(b));
                assert_eq!(out.logits.dims(), [b, 6], "{kind} {preset}");
                assert_eq!(out.value.dims(), [b, 1], "{kind} {preset}");
                assert_eq!(out.state.h.dims(), [b, info.hidden], "{kind} {preset}");
                assert_eq!(out.state.probs.dims(), [b, 6], "{kind} {preset}");
                let l = to_vec(out.logits);
                assert!(l.iter().all(|x| x.is_finite()), "{kind} {preset}");
                let p = to_vec(out.state.probs);
                for row in p.chunks(6) {
                    approx::assert_relative_eq!(row.iter().sum::<f32>(), 1.0, max_relative = 1e-5);
                }
            }
            if preset == Preset::Paper {
                // The reference's sizes (docs/PROTOCOL.md §4): LSTM 512 over 3136 / 3648 / 1027 inputs.
                assert_eq!(info.hidden, 512);
                let lstm_in: usize = parameters(&m)
                    .iter()
                    .filter(|p| p.path.contains("lstm.inputs") && p.shape.len() == 2)
                    .map(|p| p.shape[0])
                    .sum();
                let want = match kind {
                    ModelKind::A3c | ModelKind::Savn => 3136,
                    ModelKind::Gcn | ModelKind::MjolnirR => 3648,
                    ModelKind::MjolnirO => 1027,
                };
                assert_eq!(lstm_in, want, "{kind}");
            }
        }
    }
}

/// The A3C loss of a random rollout with random advantages and returns.
fn rollout_loss(m: &AnyModel, batch: usize, steps: usize, rng: &mut ChaCha8Rng) -> Tensor<1> {
    let r = random_rollout(m.info().layout, batch, steps, Some(2), rng, true);
    let out = m.unroll(&r, m.initial_state(batch));
    let n = batch * steps;
    let actions: Vec<usize> = (0..n).map(|_| rng.random_range(0..6)).collect();
    let adv: Vec<f32> = (0..n).map(|_| rng.random::<f32>() - 0.5).collect();
    let ret: Vec<f32> = (0..n).map(|_| rng.random::<f32>()).collect();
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

fn grad_of(grads: &GradientsParams, id: burn::module::ParamId, rank: usize) -> Option<Vec<f32>> {
    match rank {
        1 => grads.get::<1>(id).map(to_vec),
        2 => grads.get::<2>(id).map(to_vec),
        3 => grads.get::<3>(id).map(to_vec),
        _ => None,
    }
}

fn assert_every_parameter_has_a_gradient(m: &AnyModel, batch: usize, steps: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let loss = rollout_loss(m, batch, steps, &mut rng);
    let grads = GradientsParams::from_grads(loss.backward(), m);
    let entries = parameters(m);
    let trainable: Vec<_> = entries.iter().filter(|p| p.requires_grad).collect();
    assert!(trainable.len() > 8);
    for p in &trainable {
        let g = grad_of(&grads, p.id, p.shape.len())
            .unwrap_or_else(|| panic!("{}: no gradient for {}", m.kind(), p.path));
        assert_eq!(g.len(), p.numel());
        assert!(
            g.iter().all(|x| x.is_finite()),
            "{}: {} not finite",
            m.kind(),
            p.path
        );
        assert!(
            max_abs(&g) > 0.0,
            "{}: {} has a zero gradient",
            m.kind(),
            p.path
        );
    }
    // Only the graph models' GloVe node vectors are frozen.
    for p in entries.iter().filter(|p| !p.requires_grad) {
        assert!(p.path.ends_with("glove"), "{} frozen", p.path);
        assert!(grad_of(&grads, p.id, 2).is_none());
    }
}

#[test]
fn every_parameter_gets_a_finite_nonzero_gradient_from_the_a3c_loss() {
    let dev = Device::flex().autodiff();
    // Eight steps: SAVN's window of six completes, so its loss network is used.
    for kind in ModelKind::ALL {
        assert_every_parameter_has_a_gradient(&model(kind, Preset::Compact, &dev), 2, 8);
    }
}

#[test]
fn paper_sized_models_get_gradients_too() {
    let dev = Device::flex().autodiff();
    for kind in ModelKind::ALL {
        assert_every_parameter_has_a_gradient(&model(kind, Preset::Paper, &dev), 1, 7);
    }
}

#[test]
fn the_batched_reforward_equals_stepping_forward() {
    let dev = Device::flex();
    for kind in ModelKind::ALL {
        let m = model(kind, Preset::Compact, &dev);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // Row 1 restarts at step 4; dropout masks are part of the inputs.
        let r = random_rollout(m.info().layout, 3, 14, Some(4), &mut rng, true);
        let (logits, values) = step_by_step(&m, &r);
        let out = m.unroll(&r, m.initial_state(3));
        assert!(
            max_diff(&logits, &to_vec(out.logits)) < 1e-5,
            "{kind} logits"
        );
        assert!(
            max_diff(&values, &to_vec(out.values)) < 1e-5,
            "{kind} values"
        );
        if kind == ModelKind::Savn {
            // Updates after steps 6 and 12; row 1's episode has 10 steps, so one.
            assert_eq!(out.state.adaptations(), Some(&[2, 1, 2][..]));
        } else {
            assert_eq!(out.state.adaptations(), None);
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_weights_and_another_seed_other_weights() {
    let dev = Device::flex();
    let values = |m: &AnyModel| -> Vec<Vec<u32>> {
        param_values(m)
            .into_iter()
            .map(|v| v.into_iter().map(f32::to_bits).collect())
            .collect()
    };
    for kind in ModelKind::ALL {
        let c = AnyConfig::preset(kind, Preset::Compact).with_seed(5);
        let a = c.init(priors(), &dev).unwrap();
        let b = c.init(priors(), &dev).unwrap();
        assert_eq!(values(&a), values(&b), "{kind}");
        let other = c.clone().with_seed(6).init(priors(), &dev).unwrap();
        assert_ne!(values(&a), values(&other), "{kind}");
    }
}

#[test]
fn a_saved_model_loads_without_flags_and_computes_the_same_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let dev = Device::flex();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for kind in ModelKind::ALL {
        let m = model(kind, Preset::Compact, &dev);
        let path = dir.path().join(kind.name()).join("model");
        let meta = checkpoint::save(&m, &path).unwrap();
        assert_eq!(meta.preset, Some(Preset::Compact));
        assert!(checkpoint::weights_path(&path).exists());
        let (back, meta2) = checkpoint::load(&path, &dev).unwrap();
        assert_eq!(meta, meta2);
        assert_eq!(back.kind(), kind);
        let r = random_rollout(m.info().layout, 2, 7, None, &mut rng, false);
        let (l1, v1) = step_by_step(&m, &r);
        let (l2, v2) = step_by_step(&back, &r);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&l1), bits(&l2), "{kind}");
        assert_eq!(bits(&v1), bits(&v2), "{kind}");
        // Onto an autodiff device for further training.
        let (ad, _) = checkpoint::load_kind(&path, kind, &dev.clone().autodiff()).unwrap();
        assert!(parameters(&ad).iter().any(|p| p.requires_grad));
    }
}

#[test]
fn mismatched_checkpoints_are_typed_errors() {
    let dir = tempfile::tempdir().unwrap();
    let dev = Device::flex();
    let path = dir.path().join("a3c");
    checkpoint::save(&model(ModelKind::A3c, Preset::Compact, &dev), &path).unwrap();
    assert!(matches!(
        checkpoint::load_kind(&path, ModelKind::Savn, &dev),
        Err(Error::KindMismatch {
            expected: ModelKind::Savn,
            found: ModelKind::A3c,
            ..
        })
    ));
    // A sidecar whose sizes do not match the weights.
    let side = checkpoint::sidecar_path(&path);
    let mut meta = checkpoint::read_meta(&path).unwrap();
    meta.config = AnyConfig::preset(ModelKind::A3c, Preset::Paper);
    std::fs::write(&side, serde_json::to_string(&meta).unwrap()).unwrap();
    assert!(matches!(
        checkpoint::load(&path, &dev),
        Err(Error::Checkpoint { .. })
    ));
    // Another format.
    std::fs::write(&side, r#"{"format": "something-else", "version": 1}"#).unwrap();
    assert!(matches!(
        checkpoint::load(&path, &dev),
        Err(Error::Checkpoint { .. })
    ));
    // No sidecar at all.
    std::fs::remove_file(&side).unwrap();
    assert!(matches!(
        checkpoint::load(&path, &dev),
        Err(Error::Checkpoint { .. })
    ));
}

#[test]
fn resetting_rows_zeroes_only_those_rows() {
    let dev = Device::flex();
    let m = model(ModelKind::MjolnirO, Preset::Compact, &dev);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let inputs = random_inputs(m.info().layout, 3, &mut rng, false);
    let mut s = m.forward(&inputs, m.initial_state(3)).state;
    let before = to_vec(s.h.clone());
    s.reset_rows(&[false, true, false]);
    let after = to_vec(s.h.clone());
    let h = m.info().hidden;
    assert!(after[h..2 * h].iter().all(|x| *x == 0.0));
    assert_eq!(after[..h], before[..h]);
    assert_eq!(after[2 * h..], before[2 * h..]);
    assert!(to_vec(s.probs)[6..12].iter().all(|x| *x == 0.0));
}

/// The pattern the trainer uses (docs/BURN.md §3d): each worker forks the shared model, acts with an
/// inference copy, re-forwards the rollout with autodiff, and steps the shared optimizer with
/// gradients keyed by parameter id.
#[test]
fn two_worker_threads_update_one_shared_model() {
    let dev = Device::flex().autodiff();
    let global = model(ModelKind::A3c, Preset::Compact, &dev);
    let before: Vec<f32> = param_values(&global).concat();
    let opt: ModuleOptimizer = AdamConfig::new()
        .with_epsilon(1e-3)
        .with_amsgrad(true)
        .init();
    let shared = Arc::new(Mutex::new((global, opt)));
    std::thread::scope(|scope| {
        for worker in 0..2u64 {
            let shared = Arc::clone(&shared);
            let dev = dev.clone();
            scope.spawn(move || {
                let mut rng = ChaCha8Rng::seed_from_u64(10 + worker);
                for _ in 0..2 {
                    let local = shared.lock().unwrap().0.clone().fork(&dev);
                    let actor = local.valid();
                    let layout = local.info().layout;
                    let (batch, steps) = (2, 5);
                    let start = actor.initial_state(batch);
                    let mut state = start.clone();
                    let mut rollout = agents::Rollout::new(layout, batch);
                    let mut actions = Vec::new();
                    for _ in 0..steps {
                        let inputs = random_inputs(layout, batch, &mut rng, true);
                        let out = actor.forward(&inputs, state);
                        actions.extend(agents::sample_actions(&out.logits, &mut rng));
                        rollout.push(&inputs, &[false; 2]);
                        state = out.state;
                    }
                    let out = local.unroll(&rollout, start);
                    let n = batch * steps;
                    let adv = vec![0.5f32; n];
                    let ret = vec![1.0f32; n];
                    let loss = A3cLossConfig::new().loss(
                        out.logits,
                        out.values,
                        LossTargets {
                            actions: &actions,
                            advantages: &adv,
                            returns: &ret,
                            weights: None,
                        },
                    );
                    let grads = GradientsParams::from_grads(loss.total.backward(), &local);
                    let mut g = shared.lock().unwrap();
                    let (m, opt) = &mut *g;
                    *m = opt.step(1e-3, m.clone(), grads);
                }
            });
        }
    });
    let (global, _) = Arc::try_unwrap(shared).ok().unwrap().into_inner().unwrap();
    let after: Vec<f32> = param_values(&global).concat();
    assert!(
        max_diff(&before, &after) > 0.0,
        "the shared parameters moved"
    );
}

/// SAVN rows adapt separately: a row whose episode restarts after an inner update computes
/// exactly what a fresh single-row SAVN computes, while the other row keeps its update.
#[test]
fn a_restarting_savn_row_forgets_its_update_and_the_others_keep_theirs() {
    let dev = Device::flex();
    let cfg = agents::SavnConfig::compact();
    let m = cfg.init(&dev);
    // The same weights without inner loop.
    let frozen = cfg.clone().with_gradient_limit(0).init(&dev);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let layout = m.info().layout;
    let steps: Vec<_> = (0..14)
        .map(|_| random_inputs(layout, 2, &mut rng, true))
        .collect();
    let (mut both, mut single, mut plain) = (
        m.initial_state(2),
        m.initial_state(1),
        frozen.initial_state(2),
    );
    for (t, i) in steps.iter().enumerate() {
        // Row 1 restarts at step 7, after the update that followed step 6.
        let starts = [false, t == 7];
        both.reset_rows(&starts);
        plain.reset_rows(&starts);
        let out = m.forward(i, both);
        both = out.state;
        let reference = frozen.forward(i, plain);
        plain = reference.state;
        let row0 = to_vec(out.logits.clone().narrow(0, 0, 1));
        let row0_plain = to_vec(reference.logits.narrow(0, 0, 1));
        if t < 6 {
            assert!(
                max_diff(&row0, &row0_plain) < 1e-6,
                "no update before step 6"
            );
        } else {
            assert!(
                max_diff(&row0, &row0_plain) > 1e-7,
                "row 0 adapted at step {t}"
            );
        }
        if t >= 7 {
            let one = m.forward(&i.select_rows(&[1]), single);
            single = one.state;
            let row1 = to_vec(out.logits.narrow(0, 1, 1));
            assert!(max_diff(&row1, &to_vec(one.logits)) < 1e-6, "step {t}");
        }
    }
    assert_eq!(both.adaptations(), Some(&[2, 1][..]));
}

/// The gradients of the batched re-forward equal those of stepping `forward` in one autodiff
/// graph, the reference's way; at the paper sizes the re-forward defers the gradients of the
/// big recurrent matrices (one product over all steps), which this checks too.
#[test]
fn the_batched_reforward_has_the_gradients_of_stepping_forward() {
    let dev = Device::flex().autodiff();
    let cases = ModelKind::ALL
        .into_iter()
        .map(|k| (k, Preset::Compact, 2, 8))
        .chain(
            [ModelKind::A3c, ModelKind::Savn, ModelKind::MjolnirO]
                .map(|k| (k, Preset::Paper, 1, 7)),
        );
    for (kind, preset, batch, steps) in cases {
        let m = model(kind, preset, &dev);
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let r = random_rollout(m.info().layout, batch, steps, Some(3), &mut rng, true);
        let n = batch * steps;
        let actions: Vec<usize> = (0..n).map(|_| rng.random_range(0..6)).collect();
        let adv: Vec<f32> = (0..n).map(|_| rng.random::<f32>() - 0.5).collect();
        let ret: Vec<f32> = (0..n).map(|_| rng.random::<f32>()).collect();
        let targets = LossTargets {
            actions: &actions,
            advantages: &adv,
            returns: &ret,
            weights: None,
        };
        let grads = |logits, values| {
            let loss = A3cLossConfig::new().loss(logits, values, targets).total;
            GradientsParams::from_grads(loss.backward(), &m)
        };
        let out = m.unroll(&r, m.initial_state(batch));
        let batched = grads(out.logits, out.values);
        let mut state = m.initial_state(batch);
        let (mut logits, mut values) = (Vec::new(), Vec::new());
        for t in 0..steps {
            state.reset_rows(r.starts_at(t));
            let o = m.forward(&r.step(t), state);
            logits.push(o.logits);
            values.push(o.value);
            state = o.state;
        }
        let stepped = grads(Tensor::cat(logits, 0), Tensor::cat(values, 0));
        for p in parameters(&m).iter().filter(|p| p.requires_grad) {
            let a = grad_of(&batched, p.id, p.shape.len()).expect("batched gradient");
            let b = grad_of(&stepped, p.id, p.shape.len()).expect("stepped gradient");
            let scale = max_abs(&b).max(1e-6);
            assert!(
                max_diff(&a, &b) <= 1e-4 * scale,
                "{kind} {preset}: {} differs by {} (scale {scale})",
                p.path,
                max_diff(&a, &b)
            );
        }
    }
}

//! agents benches: for each model and preset, at batch 1 and 8 (lockstep environments),
//! - `act`: 30 inference steps as a training worker takes them (the `valid()` copy, fresh
//!   dropout masks, action sampling, SAVN's inner updates every 6 steps);
//! - `update`: the 30-step A3C update (fork, batched re-forward with autodiff, loss,
//!   backward, gradients by parameter id, one Adam step).
//!
//! - `savn-episode`: SAVN's compact model at batch 8 over episodes of 5, 10 and 30 steps
//!   whose rows restart out of phase, as a training worker's do: `act` and `update` as above,
//!   from a state in the middle of the episodes. `act` and `update` start
//!   every row at step 0 together, which hides how the inner updates in force add up across
//!   rows.
//! - `ops`: the floor under one burn operation (flex, with and without autodiff) against the
//!   same arithmetic in a plain loop.
//!
//! Throughput is reported in environment steps (30·B per iteration). Before the benches, the
//! parameter count and forward operations per step of every model are printed to stderr.
//!
//! `cargo bench -p benches --no-default-features --features agents --bench agents`
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use std::hint::black_box;
use std::time::Duration;

use agents::burn::module::Module;
use agents::burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use agents::burn::prelude::*;
use agents::{
    A3cLossConfig, ActorCritic, AnyConfig, AnyModel, Inputs, LossTargets, ModelKind, OBJSTATE_COLS,
    Preset, Priors, Rollout, sample_actions,
};
use benches::data_dir;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const STEPS: usize = 30;
const BATCHES: [usize; 2] = [1, 8];

/// Seeded inputs with the value ranges of real observations.
fn inputs(model: &AnyModel, rows: usize, rng: &mut impl Rng, dropout: bool) -> Inputs {
    let mut i = Inputs::zeros(model.info().layout, rows);
    for v in &mut i.visual {
        *v = rng.random::<f32>() * 0.2;
    }
    for v in &mut i.target {
        *v = (rng.random::<f32>() - 0.5) * 0.7;
    }
    for node in i.objstate.chunks_exact_mut(OBJSTATE_COLS) {
        if rng.random::<f32>() < 0.08 {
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

fn models() -> Vec<(ModelKind, Preset, AnyModel)> {
    let priors = Priors::load(&data_dir()).expect("the priors of the data directory");
    let dev = Device::flex().autodiff();
    let mut out = Vec::new();
    for preset in [Preset::Compact, Preset::Paper] {
        for kind in ModelKind::ALL {
            let m = AnyConfig::preset(kind, preset)
                .init(&priors, &dev)
                .expect("the model builds");
            out.push((kind, preset, m));
        }
    }
    out
}

fn report(models: &[(ModelKind, Preset, AnyModel)]) {
    eprintln!("model       preset   params       GFLOP/step/env (B=1)  (B=8)");
    for (kind, preset, m) in models {
        let f = m.info().flops;
        eprintln!(
            "{:<11} {:<8} {:>11}  {:>10.4}  {:>10.4}",
            kind.name(),
            preset.name(),
            m.num_params(),
            f.per_env(1) / 1e9,
            f.per_env(8) / 1e9
        );
    }
}

/// One acting rollout of `STEPS` steps with the inference copy, from a fresh state and
/// without restarts; returns the rollout, the start state and the actions.
fn act(
    actor: &AnyModel,
    batch: usize,
    rng: &mut ChaCha8Rng,
) -> (Rollout, agents::RecurrentState, Vec<usize>) {
    let steps: Vec<Inputs> = (0..STEPS)
        .map(|_| inputs(actor, batch, rng, true))
        .collect();
    let start = actor.initial_state(batch);
    let (rollout, actions, _) = act_episodes(actor, &steps, start.clone(), 0, None, rng);
    (rollout, start, actions)
}

fn bench(c: &mut Criterion) {
    let models = models();
    report(&models);
    let mut g = c.benchmark_group("agents");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for (kind, preset, model) in &models {
        for batch in BATCHES {
            let name = format!("{}/{}/b{batch}", kind.name(), preset.name());
            g.throughput(Throughput::Elements((STEPS * batch) as u64));
            let actor = model.valid();
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            // Inputs are drawn outside the timed loop: the benchmark times the network.
            let steps: Vec<Inputs> = (0..STEPS)
                .map(|_| inputs(&actor, batch, &mut rng, true))
                .collect();
            g.bench_function(BenchmarkId::new("act", &name), |b| {
                b.iter(|| {
                    let mut state = actor.initial_state(batch);
                    for i in &steps {
                        let out = actor.forward(i, state);
                        black_box(sample_actions(&out.logits, &mut rng));
                        state = out.state;
                    }
                    black_box(state)
                })
            });
            let (rollout, start, actions) = act(&actor, batch, &mut rng);
            let (advantages, returns) = seeded_targets(STEPS * batch, &mut rng);
            let mut global = model.clone();
            let mut opt = optimizer();
            let targets = Targets {
                actions,
                advantages,
                returns,
            };
            g.bench_function(BenchmarkId::new("update", &name), |b| {
                b.iter(|| {
                    global = a3c_update(&global, &mut opt, black_box(&rollout), &start, &targets)
                })
            });
        }
    }
    g.finish();
}

/// Seeded advantages and returns for `n` steps.
fn seeded_targets(n: usize, rng: &mut ChaCha8Rng) -> (Vec<f32>, Vec<f32>) {
    let advantages = (0..n).map(|_| rng.random::<f32>() - 0.5).collect();
    let returns = (0..n).map(|_| rng.random::<f32>()).collect();
    (advantages, returns)
}

/// The trainer's optimiser (shared Adam with AMSGrad).
fn optimizer() -> ModuleOptimizer {
    AdamConfig::new()
        .with_epsilon(1e-3)
        .with_amsgrad(true)
        .init()
}

/// What the loss of one rollout needs besides the network's outputs.
struct Targets {
    actions: Vec<usize>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
}

/// One A3C update as a worker makes it: fork the global model, re-forward the rollout with
/// autodiff from the state the acting pass started from, loss, backward, one Adam step.
fn a3c_update(
    global: &AnyModel,
    opt: &mut ModuleOptimizer,
    rollout: &Rollout,
    start: &agents::RecurrentState,
    t: &Targets,
) -> AnyModel {
    let local = global.clone().fork(&global.device());
    let out = local.unroll(rollout, start.clone());
    let loss = A3cLossConfig::new().loss(
        out.logits,
        out.values,
        LossTargets {
            actions: &t.actions,
            advantages: &t.advantages,
            returns: &t.returns,
            weights: None,
        },
    );
    let grads = GradientsParams::from_grads(loss.total.backward(), &local);
    opt.step(1e-4, global.clone(), grads)
}

/// The episode starts of the `batch` rows at global step `t`, for episodes of `len` steps
/// spread evenly over the rows (row `r`'s are `r·len/batch` steps out of phase with row 0's).
fn out_of_phase(t: usize, batch: usize, len: usize) -> Vec<bool> {
    (0..batch)
        .map(|row| (t + row * len / batch).is_multiple_of(len))
        .collect()
}

/// Acts one step per input of `steps` from `state` at global steps `t0..`, with the restarts
/// of [`out_of_phase`] for episodes of `len` steps (none when `len` is `None`); returns the
/// rollout, the actions and the state after the last step.
fn act_episodes(
    actor: &AnyModel,
    steps: &[Inputs],
    mut state: agents::RecurrentState,
    t0: usize,
    len: Option<usize>,
    rng: &mut ChaCha8Rng,
) -> (Rollout, Vec<usize>, agents::RecurrentState) {
    let batch = state.batch();
    let mut rollout = Rollout::new(actor.info().layout, batch);
    let mut actions = Vec::with_capacity(steps.len() * batch);
    for (k, i) in steps.iter().enumerate() {
        let starts = len.map_or_else(
            || vec![false; batch],
            |len| out_of_phase(t0 + k, batch, len),
        );
        state.reset_rows(&starts);
        let out = actor.forward(i, state);
        actions.extend(sample_actions(&out.logits, rng));
        rollout.push(i, &starts);
        state = out.state;
    }
    (rollout, actions, state)
}

/// SAVN's compact model at batch 8 over out-of-phase episodes of 5, 10 and 30 steps: one
/// acting rollout, and the update of one rollout, from the state one rollout into the
/// episodes (so that inner updates are in force, as in training).
fn savn_episodes(c: &mut Criterion) {
    let priors = Priors::load(&data_dir()).expect("the priors of the data directory");
    let dev = Device::flex().autodiff();
    let model = AnyConfig::preset(ModelKind::Savn, Preset::Compact)
        .init(&priors, &dev)
        .expect("the model builds");
    let batch = 8;
    let mut g = c.benchmark_group("agents");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .throughput(Throughput::Elements((STEPS * batch) as u64));
    for len in [5, 10, 30] {
        let actor = model.valid();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let steps: Vec<Inputs> = (0..STEPS)
            .map(|_| inputs(&actor, batch, &mut rng, true))
            .collect();
        let fresh = actor.initial_state(batch);
        let (_, _, warm) = act_episodes(&actor, &steps, fresh, 0, Some(len), &mut rng);
        let (advantages, returns) = seeded_targets(STEPS * batch, &mut rng);
        let mut global = model.clone();
        let mut opt = optimizer();
        let name = format!("compact/b{batch}/len{len}");
        g.bench_function(BenchmarkId::new("savn-episode/act", &name), |b| {
            b.iter(|| {
                black_box(act_episodes(
                    &actor,
                    &steps,
                    warm.clone(),
                    STEPS,
                    Some(len),
                    &mut rng,
                ))
            })
        });
        let (rollout, actions, _) =
            act_episodes(&actor, &steps, warm.clone(), STEPS, Some(len), &mut rng);
        let targets = Targets {
            actions,
            advantages,
            returns,
        };
        g.bench_function(BenchmarkId::new("savn-episode/update", &name), |b| {
            b.iter(|| global = a3c_update(&global, &mut opt, black_box(&rollout), &warm, &targets))
        });
    }
    g.finish();
}

/// The floor under every burn operation at the compact sizes: one elementwise operation on a
/// flex tensor (output allocation included) against the same arithmetic in a plain loop over
/// a reused buffer, at the LSTM gate sizes of compact A3C (`[B, 4·64]`) for B = 1, 8, 32; and
/// an addition with autodiff (forward and its share of the backward). Divided into a training
/// step's operation count, this says how far burn can go at these sizes
/// (docs/PERFORMANCE.md, "Training throughput").
fn ops(c: &mut Criterion) {
    let mut g = c.benchmark_group("ops");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    let dev = Device::flex();
    let ad = Device::flex().autodiff();
    for rows in [1usize, 8, 32] {
        let n = rows * 256;
        let data: Vec<f32> = (0..n).map(|i| (i % 17) as f32 * 0.1 - 0.8).collect();
        let x = Tensor::<2>::from_data(TensorData::new(data.clone(), [rows, 256]), &dev);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("tanh/flex/{rows}x256"), |b| {
            b.iter(|| black_box(x.clone().tanh()))
        });
        g.bench_function(format!("add/flex/{rows}x256"), |b| {
            b.iter(|| black_box(x.clone() + x.clone()))
        });
        let mut out = vec![0.0f32; n];
        g.bench_function(format!("tanh/loop/{rows}x256"), |b| {
            b.iter(|| {
                for (o, v) in out.iter_mut().zip(&data) {
                    *o = v.tanh();
                }
                black_box(&out);
            })
        });
        g.bench_function(format!("add/loop/{rows}x256"), |b| {
            b.iter(|| {
                for (o, v) in out.iter_mut().zip(&data) {
                    *o = v + v;
                }
                black_box(&out);
            })
        });
        let w =
            Tensor::<2>::from_data(TensorData::new(data.clone(), [rows, 256]), &ad).require_grad();
        g.bench_function(format!("add+backward/autodiff/{rows}x256"), |b| {
            b.iter(|| black_box((w.clone() + w.clone()).sum().backward()))
        });
        g.bench_function(format!("sum+backward/autodiff/{rows}x256"), |b| {
            b.iter(|| black_box(w.clone().sum().backward()))
        });
    }
    g.finish();
}

criterion_group!(agents_benches, bench, savn_episodes, ops);
criterion_main!(agents_benches);

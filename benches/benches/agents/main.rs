//! agents benches: for each model and preset, at batch 1 and 8 (lockstep environments),
//! - `act`: 30 inference steps as a training worker takes them (the `valid()` copy, fresh
//!   dropout masks, action sampling, SAVN's inner updates every 6 steps);
//! - `update`: the 30-step A3C update (fork, batched re-forward with autodiff, loss,
//!   backward, gradients by parameter id, one Adam step).
//!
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

/// One acting rollout of `STEPS` steps with the inference copy; returns the rollout, the
/// start state and the actions.
fn act(
    actor: &AnyModel,
    batch: usize,
    rng: &mut ChaCha8Rng,
) -> (Rollout, agents::RecurrentState, Vec<usize>) {
    let start = actor.initial_state(batch);
    let mut state = start.clone();
    let mut rollout = Rollout::new(actor.info().layout, batch);
    let mut actions = Vec::with_capacity(STEPS * batch);
    let starts = vec![false; batch];
    for _ in 0..STEPS {
        let i = inputs(actor, batch, rng, true);
        let out = actor.forward(&i, state);
        actions.extend(sample_actions(&out.logits, rng));
        rollout.push(&i, &starts);
        state = out.state;
    }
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
            let n = STEPS * batch;
            let advantages: Vec<f32> = (0..n).map(|_| rng.random::<f32>() - 0.5).collect();
            let returns: Vec<f32> = (0..n).map(|_| rng.random::<f32>()).collect();
            let dev = model.device();
            let mut global = model.clone();
            let mut opt: ModuleOptimizer = AdamConfig::new()
                .with_epsilon(1e-3)
                .with_amsgrad(true)
                .init();
            let loss_cfg = A3cLossConfig::new();
            g.bench_function(BenchmarkId::new("update", &name), |b| {
                b.iter(|| {
                    let local = global.clone().fork(&dev);
                    let out = local.unroll(black_box(&rollout), start.clone());
                    let loss = loss_cfg.loss(
                        out.logits,
                        out.values,
                        LossTargets {
                            actions: &actions,
                            advantages: &advantages,
                            returns: &returns,
                            weights: None,
                        },
                    );
                    let grads = GradientsParams::from_grads(loss.total.backward(), &local);
                    global = opt.step(1e-4, global.clone(), grads);
                })
            });
        }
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

criterion_group!(agents_benches, bench, ops);
criterion_main!(agents_benches);

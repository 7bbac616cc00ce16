//! trainer benches: the environment step, and end-to-end A3C training (environment, encoder,
//! network, loss, backward, shared Adam) in env-steps per second, per model, preset and number
//! of workers.
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use agents::{ModelKind, Preset};
use benches::data_dir;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nav_env::{NavEnv, Transitions, VecEnv};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reward_shaping::{RelationPrior, RewardConfig};
use scene_core::DataDir;
use scene_core::Silent;
use scene_core::{Action, ObjectType};
use trainer::config::{RunConfig, UpdateMode};
use trainer::optim::EpsPlacement;
use trainer::setup::load_scenes;

/// Prepared scenes for the benches live here (built on the first run, reused afterwards).
fn prepared_dir() -> std::path::PathBuf {
    std::env::temp_dir().join("objnav-bench-prepared")
}

fn config() -> RunConfig {
    let mut cfg = RunConfig::default();
    cfg.perception.resolution = 64;
    cfg.scenes.prepared_dir = prepared_dir();
    cfg.scenes.train = vec![
        "FloorPlan1".parse().expect("scene"),
        "FloorPlan201".parse().expect("scene"),
    ];
    cfg.train.progress = false;
    cfg.train.log_every = 1_000_000;
    cfg.train.checkpoint_every = 1_000_000;
    cfg
}

fn env_step(c: &mut Criterion) {
    let data = data_dir();
    let cfg = config();
    let world = load_scenes(&cfg, &data, &cfg.scenes.train, &Silent).expect("prepared scenes");
    let prior = Arc::new(
        RelationPrior::load_train_split(&data, cfg.scenes.split, &Default::default())
            .expect("prior"),
    );
    let mut g = c.benchmark_group("env");
    g.throughput(Throughput::Elements(1));
    for kind in ["binary", "depth"] {
        let reward = serde_json::from_value::<RewardConfig>(serde_json::json!({ "kind": kind }))
            .expect("config")
            .build(&prior)
            .expect("reward");
        let mut env = NavEnv::new(&world, &reward);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let task = &world.tasks()[0];
        let start = task.graph.state(scene_core::StateId(0));
        env.reset(&world, &reward, 0, start, ObjectType::Toaster, u32::MAX);
        g.bench_function(format!("step/{kind}"), |b| {
            b.iter(|| {
                // Moves and turns only, so the episode never ends.
                let a = Action::ALL[rng.random_range(0..5)];
                black_box(env.step(&world, &reward, a))
            })
        });
    }
    // The vectorised environment the workers step: 8 slots with auto-reset from the sampler;
    // one iteration is one environment step (a batch step is 8).
    let reward = RewardConfig::default().build(&prior).expect("reward");
    let targets = |room| cfg.scenes.targets.targets(room);
    let mut sampler =
        nav_env::episodes::TrainSampler::new(world.tasks(), &targets, 1).expect("sampler");
    let mut source = nav_env::Sampled::new(&mut sampler, &targets, 30);
    let mut envs = VecEnv::new(&world, &reward, 8).expect("envs");
    envs.reset(&mut source).expect("reset");
    let mut out = Transitions::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut actions = vec![Action::MoveAhead; 8];
    g.throughput(Throughput::Elements(8));
    g.bench_function("vec-step/binary/b8", |b| {
        b.iter(|| {
            for a in &mut actions {
                *a = Action::ALL[rng.random_range(0..6)];
            }
            envs.step(&actions, &mut source, &mut out).expect("step");
            black_box(out.rewards.len())
        })
    });
    g.finish();
}

fn training(c: &mut Criterion) {
    let data = data_dir();
    let mut g = c.benchmark_group("train");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements(1));
    for preset in [Preset::Compact, Preset::Paper] {
        for kind in ModelKind::ALL {
            for workers in [1usize, 2] {
                let mut cfg = config();
                cfg.model.kind = kind;
                cfg.model.preset = preset;
                cfg.a3c.workers = workers;
                cfg.a3c.envs_per_worker = if preset == Preset::Compact { 8 } else { 1 };
                cfg.a3c.rollout = if preset == Preset::Compact { 20 } else { 50 };
                cfg.train.episodes = if preset == Preset::Compact { 400 } else { 20 };
                let name = format!("{kind}/{preset}/b{}/w{workers}", cfg.a3c.envs_per_worker);
                bench_run(&mut g, &data, &cfg, name);
            }
        }
    }
    // Compact A3C with larger lockstep batches, and the update mode before the acting pass
    // kept its autodiff graph (a re-forward of the rollout), for the ratios in
    // docs/PERFORMANCE.md.
    for (b, workers, update) in [
        (8, 1, UpdateMode::Reforward),
        (8, 2, UpdateMode::Reforward),
        (16, 1, UpdateMode::Graph),
        (16, 2, UpdateMode::Graph),
        (32, 1, UpdateMode::Graph),
        (32, 2, UpdateMode::Graph),
    ] {
        let mut cfg = config();
        cfg.model.kind = ModelKind::A3c;
        cfg.model.preset = Preset::Compact;
        cfg.a3c.workers = workers;
        cfg.a3c.envs_per_worker = b;
        cfg.a3c.rollout = 20;
        cfg.a3c.update = update;
        cfg.train.episodes = 50 * b as u64;
        let mode = if update == UpdateMode::Reforward {
            "/reforward"
        } else {
            ""
        };
        bench_run(
            &mut g,
            &data,
            &cfg,
            format!("a3c/compact/b{b}/w{workers}{mode}"),
        );
    }
    // The reference's placement of Adam's ε (`trainer::optim::SharedAdam`) against burn's, at
    // paper size and B = 1, where the optimiser step is about a third of an update.
    for placement in [EpsPlacement::Corrected, EpsPlacement::Reference] {
        let mut cfg = config();
        cfg.model.kind = ModelKind::A3c;
        cfg.model.preset = Preset::Paper;
        cfg.a3c.workers = 1;
        cfg.a3c.adam_eps_placement = placement;
        cfg.train.episodes = 20;
        let name = format!("a3c/paper/b1/w1/eps-{}", eps_name(placement));
        bench_run(&mut g, &data, &cfg, name);
    }
    g.finish();
}

fn eps_name(p: EpsPlacement) -> &'static str {
    match p {
        EpsPlacement::Corrected => "corrected",
        EpsPlacement::Reference => "reference",
    }
}

/// One iteration is one environment step: each sample trains a fresh run and scales the time
/// of its training loop to the requested number of steps.
fn bench_run(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    data: &DataDir,
    cfg: &RunConfig,
    name: String,
) {
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let out = tempfile::tempdir().expect("a temporary run folder");
            let report =
                trainer::train::train(cfg, data, out.path(), &Silent).expect("training runs");
            let per_step = report.train_seconds / report.frames.max(1) as f64;
            Duration::from_secs_f64(per_step * iters as f64)
        })
    });
}

criterion_group!(benches, env_step, training);
criterion_main!(benches);

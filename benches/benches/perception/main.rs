//! perception benches: frames/s at 64, 128 and 300 px on a kitchen and a living room (one
//! thread, and rayon across frames), rays/s, full observation (render + detections +
//! features), `prepare` per scene at 64 and 300 px, and the prepared-observation lookup of the
//! training loop.
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use std::hint::black_box;

use benches::{data_dir, real_scene};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use perception::vocab::Vocabulary;
use perception::{
    CELLS, Frame, ObservationBuf, PerceptionConfig, PreparedScene, Scratch, Sensor,
    feature_channels,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scene_core::{Pose, Scene, StateId};

const SCENES: [&str; 2] = ["FloorPlan1", "FloorPlan201"];
const POSES: usize = 64;

/// `POSES` seeded states of the scene (all rotations and horizons).
fn poses(scene: &Scene, cfg: &PerceptionConfig) -> Vec<Pose> {
    let g = scene.state_graph(&cfg.nav).expect("graph");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..POSES)
        .map(|_| {
            cfg.nav
                .pose(&g.state(StateId(rng.random_range(0..g.len() as u32))))
        })
        .collect()
}

fn frames(c: &mut Criterion) {
    let vocab = Vocabulary::load(&data_dir()).expect("vocabulary");
    let mut g = c.benchmark_group("perception/render");
    for name in SCENES {
        let scene = real_scene(name);
        for res in [64u32, 128, 300] {
            let cfg = PerceptionConfig::with_resolution(res);
            let sensor = Sensor::new(&scene, &vocab, &cfg).expect("sensor");
            let poses = poses(&scene, &cfg);
            g.throughput(Throughput::Elements(POSES as u64));
            g.bench_function(format!("{name}/{res}px/1-thread"), |b| {
                let mut f = Frame::default();
                b.iter(|| {
                    for p in &poses {
                        sensor.render(black_box(p), &mut f);
                    }
                    black_box(f.depth()[0])
                })
            });
            g.bench_function(format!("{name}/{res}px/rayon"), |b| {
                b.iter(|| {
                    sensor.render_par(black_box(&poses), |_, f| {
                        black_box(f.depth()[0]);
                    })
                })
            });
        }
    }
    g.finish();
}

fn rays(c: &mut Criterion) {
    let vocab = Vocabulary::load(&data_dir()).expect("vocabulary");
    let scene = real_scene("FloorPlan1");
    let cfg = PerceptionConfig::with_resolution(128);
    let sensor = Sensor::new(&scene, &vocab, &cfg).expect("sensor");
    let poses = poses(&scene, &cfg);
    let mut g = c.benchmark_group("perception/rays");
    g.throughput(Throughput::Elements(POSES as u64 * 128 * 128));
    g.bench_function("FloorPlan1/128px/1-thread", |b| {
        let mut f = Frame::default();
        b.iter(|| {
            for p in &poses {
                sensor.render(black_box(p), &mut f);
            }
        })
    });
    g.finish();
}

fn observe(c: &mut Criterion) {
    let vocab = Vocabulary::load(&data_dir()).expect("vocabulary");
    let mut g = c.benchmark_group("perception/observe");
    for name in SCENES {
        let scene = real_scene(name);
        for res in [128u32, 300] {
            let cfg = PerceptionConfig::with_resolution(res);
            let sensor = Sensor::new(&scene, &vocab, &cfg).expect("sensor");
            let poses = poses(&scene, &cfg);
            g.throughput(Throughput::Elements(POSES as u64));
            g.bench_function(format!("{name}/{res}px/1-thread"), |b| {
                let mut s = Scratch::default();
                let mut o = ObservationBuf::default();
                b.iter(|| {
                    for (i, p) in poses.iter().enumerate() {
                        sensor.observe(black_box(p), i as u64, &mut s, &mut o);
                    }
                    black_box(o.visible.len())
                })
            });
        }
    }
    g.finish();
}

/// `PreparedScene::build` of a whole scene (every state, rayon over states) at 64 px and at
/// the default 300 px, which is what `objnav prepare` spends its time on.
fn prepare(c: &mut Criterion) {
    let vocab = Vocabulary::load(&data_dir()).expect("vocabulary");
    let mut g = c.benchmark_group("perception/prepare");
    g.sample_size(10);
    for name in SCENES {
        let scene = real_scene(name);
        for res in [64u32, 300] {
            let cfg = PerceptionConfig::with_resolution(res);
            g.throughput(Throughput::Elements(
                (scene.grid.len() * 8 * cfg.nav.horizons.len()) as u64,
            ));
            g.bench_function(format!("{name}/{res}px"), |b| {
                b.iter(|| black_box(PreparedScene::build(&scene, &vocab, &cfg).expect("builds")))
            });
        }
    }
    g.finish();
}

fn lookup(c: &mut Criterion) {
    let vocab = Vocabulary::load(&data_dir()).expect("vocabulary");
    let scene = real_scene("FloorPlan1");
    let cfg = PerceptionConfig::with_resolution(64);
    let p = PreparedScene::build(&scene, &vocab, &cfg).expect("builds");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let ids: Vec<StateId> = (0..1024)
        .map(|_| StateId(rng.random_range(0..p.len() as u32)))
        .collect();
    let mut g = c.benchmark_group("perception/lookup");
    g.throughput(Throughput::Elements(ids.len() as u64));
    g.bench_function("observation", |b| {
        b.iter(|| {
            let mut n = 0;
            for id in &ids {
                let o = p.observation(black_box(*id));
                n += o.visible.len() + o.detections.len();
            }
            black_box(n)
        })
    });
    let mut buf = vec![0.0f32; feature_channels(p.nodes()) * CELLS];
    g.bench_function("observation+write_features", |b| {
        b.iter(|| {
            for id in &ids {
                p.observation(black_box(*id)).write_features(&mut buf);
            }
            black_box(buf[0])
        })
    });
    g.finish();
}

criterion_group!(benches, frames, rays, observe, prepare, lookup);
criterion_main!(benches);

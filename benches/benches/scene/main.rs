//! scene-core benches: loading a scene, building its state graph, BFS over the largest scene.
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use std::hint::black_box;

use benches::{data_dir, real_scene};
use criterion::{Criterion, criterion_group, criterion_main};
use scene_core::{NavConfig, SceneId, StateId};

fn load(c: &mut Criterion) {
    let data = data_dir();
    // Warm the asset database once; loading it is a per-process cost.
    data.assets().expect("asset database");
    let mut g = c.benchmark_group("scene");
    for name in ["FloorPlan1", "FloorPlan201"] {
        let id: SceneId = name.parse().expect("scene name");
        g.bench_function(format!("load/{name}"), |b| {
            b.iter(|| black_box(data.load_scene(black_box(id)).expect("loads")))
        });
    }
    g.finish();
}

fn graph(c: &mut Criterion) {
    let cfg = NavConfig::default();
    // FloorPlan1 is a mid-size kitchen; the largest layout (498 points) is a living room.
    let largest = largest_scene();
    let mut g = c.benchmark_group("scene");
    for scene in [real_scene("FloorPlan1"), largest.clone()] {
        g.bench_function(format!("state_graph/{}", scene.name), |b| {
            b.iter(|| black_box(scene.state_graph(black_box(&cfg)).expect("valid config")))
        });
    }
    let sg = largest.state_graph(&cfg).expect("valid config");
    // A realistic goal set: every state at one tenth of the points.
    let goals: Vec<StateId> = (0..sg.len())
        .step_by(10 * 16)
        .map(|i| StateId(i as u32))
        .collect();
    g.bench_function(format!("bfs/{}", largest.name), |b| {
        b.iter(|| black_box(sg.distances_to(black_box(goals.iter().copied()))))
    });
    g.finish();
}

fn largest_scene() -> scene_core::Scene {
    let data = data_dir();
    SceneId::all()
        .map(|id| data.load_scene(id).expect("loads"))
        .max_by_key(|s| s.grid.len())
        .expect("120 scenes")
}

criterion_group!(benches, load, graph);
criterion_main!(benches);

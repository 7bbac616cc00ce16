//! reward-shaping benches: evaluations per second of every reward variant on realistic seeded
//! steps (real iTHOR scenes, about 8 objects in frame of which 3 visible, 30-step episodes with
//! a reset before each).
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use benches::{data_dir, real_scene};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reward_shaping::{
    AnyReward, AreaConfig, BinaryConfig, DepthConfig, DepthReward, DeriveOptions, GeodesicConfig,
    ParentConfig, PotentialConfig, ReferenceConfig, ReferenceVariant, RelationPrior, Reward,
    RewardConfig, ScaledConfig, Sighting, StateKey, StepContext, SumConfig, TargetSet,
};
use scene_core::{Action, ObjectType, RoomType, Split};

const EPISODES: usize = 64;
const EPISODE_LEN: usize = 30;
const IN_FRAME: usize = 8;
const VISIBLE: usize = 3;

/// One recorded step; its sightings are `sightings[range]` of the fixture.
struct StepData {
    episode_start: bool,
    range: (usize, usize),
    action: Action,
    success: bool,
    terminal: bool,
    target: ObjectType,
    room: RoomType,
    scene: u32,
    state: StateKey,
    geodesic: f32,
    moved: f32,
}

struct Fixture {
    sightings: Vec<Sighting>,
    steps: Vec<StepData>,
}

impl Fixture {
    #[inline]
    fn ctx(&self, s: &StepData) -> StepContext<'_> {
        StepContext {
            action: s.action,
            success: s.success,
            terminal: s.terminal,
            target: s.target.into(),
            room: s.room,
            scene: s.scene,
            sightings: &self.sightings[s.range.0..s.range.1],
            privileged: Some(reward_shaping::Privileged {
                geodesic: s.geodesic,
                moved: s.moved,
            }),
            state: Some(s.state),
        }
    }
}

/// Seeded episodes in one real scene per room type, round-robin: each step sees 8 distinct
/// objects of the scene (a target instance with probability 0.3), 3 of them visible, with
/// log-uniform box areas in [0.002, 0.4] and depths in [0.5, 6] m.
fn fixture() -> Fixture {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let scenes: Vec<_> = ["FloorPlan1", "FloorPlan201", "FloorPlan301", "FloorPlan401"]
        .into_iter()
        .map(real_scene)
        .collect();
    let (mut sightings, mut steps) = (Vec::new(), Vec::new());
    for e in 0..EPISODES {
        let scene = &scenes[e % scenes.len()];
        let room = scene.room_type;
        // The paper's targets are single types.
        let present: Vec<ObjectType> = TargetSet::Paper
            .targets(room)
            .iter()
            .filter_map(|t| t.single())
            .filter(|t| scene.objects_of(*t).next().is_some())
            .collect();
        let target = present[rng.random_range(0..present.len())];
        let target_ids: Vec<usize> = scene.objects_of(target).collect();
        let mut state = StateKey {
            x: rng.random_range(0..12),
            z: rng.random_range(0..12),
            rotation: rng.random_range(0..8),
            horizon: 0,
        };
        let mut geodesic = rng.random_range(1.0f32..6.0);
        for t in 0..EPISODE_LEN {
            let last = t + 1 == EPISODE_LEN;
            let action = if last {
                Action::Done
            } else {
                Action::ALL[rng.random_range(0..5)]
            };
            let mut moved = 0.0;
            match action {
                Action::MoveAhead => {
                    if rng.random_bool(0.7) {
                        state.x = (state.x + 1).min(11);
                        moved = 0.25;
                        geodesic = (geodesic + rng.random_range(-0.25f32..0.2)).max(0.0);
                    }
                }
                Action::RotateLeft => state.rotation = (state.rotation + 7) % 8,
                Action::RotateRight => state.rotation = (state.rotation + 1) % 8,
                Action::LookUp => state.horizon = 0,
                Action::LookDown => state.horizon = 30,
                Action::Done => {}
            }
            let mut objects: Vec<usize> = Vec::with_capacity(IN_FRAME);
            if rng.random_bool(0.3) {
                objects.push(target_ids[rng.random_range(0..target_ids.len())]);
            }
            while objects.len() < IN_FRAME.min(scene.objects.len()) {
                let o = rng.random_range(0..scene.objects.len());
                if !objects.contains(&o) {
                    objects.push(o);
                }
            }
            let visible: Vec<usize> = objects[..VISIBLE].to_vec();
            objects.sort_unstable();
            let start = sightings.len();
            for o in objects {
                sightings.push(Sighting {
                    object: o as u32,
                    object_type: scene.objects[o].object_type,
                    visible: visible.contains(&o),
                    box_area: rng.random_range(0.002f32.ln()..0.4f32.ln()).exp(),
                    mean_box_depth: rng.random_range(0.5f32..6.0),
                });
            }
            steps.push(StepData {
                range: (start, sightings.len()),
                action,
                success: last && rng.random_bool(0.5),
                terminal: last,
                target,
                room,
                scene: scene.id.map_or(0, |id| id.number()),
                state,
                geodesic,
                moved,
                episode_start: t == 0,
            });
        }
    }
    Fixture { sightings, steps }
}

/// Steps every context, resetting the memory before each episode.
fn run<R: Reward>(steps: &[(bool, StepContext<'_>)], reward: &R, memory: &mut R::Memory) -> f32 {
    let mut total = 0.0;
    for (episode_start, ctx) in steps {
        if *episode_start {
            reward.reset(memory);
        }
        total += reward.step(memory, black_box(ctx)).total();
    }
    total
}

fn rewards(c: &mut Criterion) {
    let fx = fixture();
    let steps: Vec<(bool, StepContext<'_>)> = fx
        .steps
        .iter()
        .map(|s| (s.episode_start, fx.ctx(s)))
        .collect();
    let prior = Arc::new(
        RelationPrior::load_train_split(&data_dir(), Split::Paper, &DeriveOptions::default())
            .expect("the training scenes load"),
    );
    let reference = |variant| {
        RewardConfig::ReferenceCode(ReferenceConfig {
            variant,
            ..ReferenceConfig::default()
        })
    };
    let variants = [
        ("binary", RewardConfig::Binary(BinaryConfig::default())),
        ("parent", RewardConfig::Parent(ParentConfig::default())),
        ("depth", RewardConfig::Depth(DepthConfig::default())),
        ("area", RewardConfig::Area(AreaConfig::default())),
        ("reference-sparse", reference(ReferenceVariant::Sparse)),
        (
            "reference-dense-bbox",
            reference(ReferenceVariant::DenseBbox),
        ),
        (
            "reference-dense-depth",
            reference(ReferenceVariant::DenseDepth),
        ),
        (
            "geodesic",
            RewardConfig::Geodesic(GeodesicConfig::default()),
        ),
        (
            "potential",
            RewardConfig::Potential(PotentialConfig::default()),
        ),
        (
            "sum-depth-scaled-geodesic",
            RewardConfig::Sum(SumConfig {
                terms: vec![
                    RewardConfig::Depth(DepthConfig::default()),
                    RewardConfig::Scaled(ScaledConfig {
                        factor: 0.5,
                        reward: Box::new(RewardConfig::Geodesic(GeodesicConfig {
                            step_penalty: 0.0,
                            success: 0.0,
                            ..GeodesicConfig::default()
                        })),
                    }),
                ],
            }),
        ),
    ];
    let mut g = c.benchmark_group("reward");
    g.throughput(Throughput::Elements(steps.len() as u64));
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(3));
    for (name, cfg) in &variants {
        let reward: AnyReward = cfg.build(&prior).expect("valid config");
        let mut memory = reward.new_memory();
        g.bench_function(format!("step/{name}"), |b| {
            b.iter(|| black_box(run(&steps, &reward, &mut memory)))
        });
    }
    // The typed reward, without AnyReward's dispatch.
    let typed = DepthReward::new(DepthConfig::default(), prior.clone()).expect("valid config");
    let mut memory = typed.new_memory();
    g.bench_function("step/depth-typed", |b| {
        b.iter(|| black_box(run(&steps, &typed, &mut memory)))
    });
    g.finish();
}

criterion_group!(benches, rewards);
criterion_main!(benches);

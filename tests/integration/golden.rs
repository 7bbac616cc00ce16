//! Goldens for seeded rollouts.
//!
//! `GOLDEN_ROLLOUT` protects the whole simulation stack below the networks: the scene loader,
//! the grid controller, the ray-cast renderer (64 px), detections and visibility, the depth
//! reward with its payout rule, and the episode sampler. It is the digest of a seeded
//! 100-step random-action rollout over FloorPlan1 (states, reward terms, done and success
//! flags, bit for bit). If a change alters any of these on purpose, re-mint it: run
//! `cargo test --release -p nav-tests golden -- --nocapture`, check that the change explains
//! the difference, and paste the printed digest here.

use nav_env::NavEnv;
use nav_env::episodes::TrainSampler;
use nav_tests::{reward_of, small_world};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scene_core::Action;

const GOLDEN_ROLLOUT: u64 = 0x0e05_04a5_81a1_bab2;

/// FNV-1a over the rollout's bytes.
fn digest(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn rollout() -> u64 {
    let dir = tempfile::tempdir().unwrap();
    let (cfg, world) = small_world(dir.path());
    let reward = reward_of(&cfg, "depth");
    let targets = |room| cfg.scenes.targets.targets(room);
    let mut sampler = TrainSampler::new(world.tasks(), &targets, 7).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut env = NavEnv::new(&world, &reward);
    let mut bytes = Vec::new();
    let mut new_episode = |env: &mut NavEnv, bytes: &mut Vec<u8>| {
        let (scene, start, target) = sampler.sample(world.tasks(), &targets);
        env.reset(&world, &reward, scene, start, target, 30);
        // A single type's target index is its type index, so the digest is the one of the
        // days when targets were types.
        bytes.extend_from_slice(&(target.index() as u32).to_le_bytes());
    };
    new_episode(&mut env, &mut bytes);
    for _ in 0..100 {
        // Done is rare so that episodes run long enough to move around.
        let a = if rng.random_range(0..20) == 0 {
            5
        } else {
            rng.random_range(0..5)
        };
        let o = env.step(&world, &reward, Action::ALL[a]);
        bytes.extend_from_slice(&env.state().0.to_le_bytes());
        for t in [
            o.terms.step_penalty,
            o.terms.success,
            o.terms.partial_target,
            o.terms.partial_parents,
            o.terms.shaping,
        ] {
            bytes.extend_from_slice(&t.to_bits().to_le_bytes());
        }
        bytes.push(u8::from(o.done) | (u8::from(o.success) << 1));
        if o.done {
            new_episode(&mut env, &mut bytes);
        }
    }
    digest(&bytes)
}

#[test]
fn seeded_rollout_matches_its_golden_digest() {
    let d = rollout();
    eprintln!("rollout digest: {d:#018x}");
    assert_eq!(rollout(), d, "the rollout is deterministic");
    assert_eq!(
        d, GOLDEN_ROLLOUT,
        "re-mint GOLDEN_ROLLOUT only for an intended change (see the module docs)"
    );
}

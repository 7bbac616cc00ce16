//! A short training run of every model on a real iTHOR scene: perception's observations of
//! FloorPlan1's states, the encoder, acting with an inference copy, the batched re-forward,
//! the A3C loss and Adam. The task is a stand-in with an unmistakable signal (reward 1 for
//! `MoveAhead`, 0 otherwise), so a few updates must raise the policy's probability of it.

mod common;

use std::collections::HashMap;
use std::sync::Arc;

use agents::{
    A3cLossConfig, ActorCritic, AnyConfig, AnyModel, Encoder, Inputs, LossTargets, ModelKind,
    Preset, Priors, Rollout, TargetCode, sample_actions, to_vec,
};
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use perception::{ObservationBuf, PerceptionConfig, Scratch, Sensor};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scene_core::{Action, DataDir, NavConfig, ObjectType, StateGraph, StateId};

struct World {
    graph: StateGraph,
    sensor: Sensor,
    nav: NavConfig,
    cache: HashMap<StateId, ObservationBuf>,
    scratch: Scratch,
}

impl World {
    fn load() -> World {
        let data =
            DataDir::new(ithor_data::shipped().expect("the shipped data")).expect("a data folder");
        let scene = data
            .load_scene("FloorPlan1".parse().expect("a scene name"))
            .expect("FloorPlan1 loads");
        let vocab = perception::vocab::Vocabulary::load(&data).expect("the vocabulary");
        let cfg = PerceptionConfig::with_resolution(64);
        let nav = cfg.nav.clone();
        World {
            graph: scene.state_graph(&nav).expect("a state graph"),
            sensor: Sensor::new(&scene, &vocab, &cfg).expect("a sensor"),
            nav,
            cache: HashMap::new(),
            scratch: Scratch::default(),
        }
    }

    fn observe(&mut self, id: StateId) -> &ObservationBuf {
        let World {
            graph,
            sensor,
            nav,
            cache,
            scratch,
        } = self;
        cache.entry(id).or_insert_with(|| {
            let mut out = ObservationBuf::default();
            sensor.observe(
                &nav.pose(&graph.state(id)),
                u64::from(id.0),
                scratch,
                &mut out,
            );
            out
        })
    }
}

/// Trains `updates` rollouts of 10 steps of 4 environments; returns the mean probability of
/// `MoveAhead` in the first and in the last rollout, and the trained model.
fn train(
    model: AnyModel,
    world: &mut World,
    enc: &Encoder,
    updates: usize,
    lr: f64,
) -> (f32, f32, AnyModel) {
    let (batch, steps) = (4, 10);
    let target: TargetCode = enc.target(ObjectType::Toaster).expect("a target");
    let layout = model.info().layout;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut opt: ModuleOptimizer = AdamConfig::new().with_amsgrad(true).init();
    let mut global = model;
    let (mut first, mut last) = (None, 0.0);
    for _ in 0..updates {
        let local = global.clone().fork(&global.device());
        let actor = local.valid();
        let start = actor.initial_state(batch);
        let mut state = start.clone();
        let mut ids: Vec<StateId> = (0..batch)
            .map(|_| StateId(rng.random_range(0..world.graph.len() as u32)))
            .collect();
        let mut rollout = Rollout::new(layout, batch);
        let (mut actions, mut rewards, mut values) = (Vec::new(), Vec::new(), Vec::new());
        let mut p_move = 0.0;
        for t in 0..steps {
            let mut inputs = Inputs::zeros(layout, batch);
            for (b, id) in ids.iter().enumerate() {
                enc.write(&mut inputs, b, &world.observe(*id).view(), &target);
            }
            inputs.sample_dropout(&mut rng);
            // Every rollout is one episode per environment.
            let starts = vec![t == 0; batch];
            state.reset_rows(&starts);
            let out = actor.forward(&inputs, state);
            let probs = to_vec(burn::tensor::activation::softmax(out.logits.clone(), 1));
            p_move += probs.chunks(6).map(|p| p[0]).sum::<f32>() / (batch * steps) as f32;
            let a = sample_actions(&out.logits, &mut rng);
            values.extend(to_vec(out.value));
            for (b, act) in a.iter().enumerate() {
                let action = Action::from_index(*act).expect("an action");
                rewards.push(if action == Action::MoveAhead {
                    1.0
                } else {
                    0.0
                });
                ids[b] = world.graph.next(ids[b], action);
            }
            actions.extend(a);
            rollout.push(&inputs, &starts);
            state = out.state;
        }
        // Monte-Carlo returns (the episode ends with the rollout) and R − V advantages.
        let mut returns = vec![0.0f32; batch * steps];
        for b in 0..batch {
            let mut r = 0.0;
            for t in (0..steps).rev() {
                r = rewards[t * batch + b] + 0.99 * r;
                returns[t * batch + b] = r;
            }
        }
        let advantages: Vec<f32> = returns.iter().zip(&values).map(|(r, v)| r - v).collect();
        let out = local.unroll(&rollout, start);
        let loss = A3cLossConfig::new().loss(
            out.logits,
            out.values,
            LossTargets {
                actions: &actions,
                advantages: &advantages,
                returns: &returns,
                weights: None,
            },
        );
        assert!(to_vec(loss.total.clone())[0].is_finite());
        let grads = GradientsParams::from_grads(loss.total.backward(), &local);
        global = opt.step(lr, global, grads);
        first.get_or_insert(p_move);
        last = p_move;
    }
    (first.unwrap_or(0.0), last, global)
}

#[test]
fn every_model_trains_on_real_observations_at_both_presets() {
    let mut world = World::load();
    let priors = Arc::new(
        Priors::load(
            &DataDir::new(ithor_data::shipped().expect("the shipped data")).expect("a data folder"),
        )
        .expect("the shipped priors"),
    );
    let dev = Device::flex().autodiff();
    for kind in ModelKind::ALL {
        let cfg = AnyConfig::preset(kind, Preset::Compact);
        let enc = Encoder::for_config(priors.clone(), &cfg);
        let m = cfg.init(&priors, &dev).expect("builds");
        let (first, last, _) = train(m, &mut world, &enc, 30, 3e-3);
        assert!(
            first < 0.25 && last > first + 0.15,
            "{kind}: P(MoveAhead) went from {first} to {last}"
        );
    }
    // The paper sizes run the same loop (two updates each: they are slow on two cores).
    for kind in ModelKind::ALL {
        let cfg = AnyConfig::preset(kind, Preset::Paper);
        let enc = Encoder::for_config(priors.clone(), &cfg);
        let m = cfg.init(&priors, &dev).expect("builds");
        let before = common::param_values(&m);
        let (first, last, trained) = train(m, &mut world, &enc, 2, 1e-4);
        assert!(first.is_finite() && last.is_finite(), "{kind}");
        let after = common::param_values(&trained);
        assert!(
            before
                .iter()
                .zip(&after)
                .any(|(b, a)| common::max_diff(b, a) > 0.0),
            "{kind}: the paper-size parameters moved"
        );
    }
}

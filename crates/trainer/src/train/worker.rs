//! One A3C worker: a local fork of the shared model, a lockstep [`VecEnv`] of the run's
//! environments fed by the reference's sampler, and the update loop (act for a rollout,
//! bootstrap, A3C loss with GAE on the acting pass's graph (or a batched re-forward), global-norm
//! clip, shared Adam step).

use std::sync::Mutex;
use std::sync::atomic::Ordering;
use std::sync::mpsc::Sender;

use agents::burn::optim::GradientsParams;
use agents::burn::prelude::*;
use agents::{
    A3cLossConfig, ActorCritic, AnyModel, Encoder, Inputs, LossTargets, ModelKind, ParamEntry,
    RecurrentState, Rollout, TargetCode, sample_actions,
};
use nav_env::episodes::TrainSampler;
use nav_env::{Sampled, Transitions, VecEnv};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use reward_shaping::StateKey;
use scene_core::Action;

use super::{Counters, Ctx, Event, Shared, poisoned, scalar, worker_seed};
use crate::checkpoint::Carried;
use crate::grads::clip_global_norm;
use crate::rollout::batched_returns_and_advantages;
use crate::{Error, Result};

/// What a worker carries from one rollout to the next.
struct Acting {
    inputs: Inputs,
    rollout: Rollout,
    /// Each slot's target code, refreshed when its episode starts.
    codes: Vec<TargetCode>,
    actions: Vec<usize>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
    acting_values: Vec<Tensor<2>>,
    /// The acting pass's logits, kept for the loss in [`UpdateMode::Graph`].
    acting_logits: Vec<Tensor<2>>,
    steps: Transitions,
    env_actions: Vec<Action>,
}

impl Acting {
    /// Writes every slot's observation and target into the input batch, refreshing the codes of
    /// slots whose episode just started.
    fn encode(&mut self, envs: &VecEnv<'_>, encoder: &Encoder) -> Result<()> {
        for i in 0..envs.num_envs() {
            if envs.starts()[i] {
                self.codes[i] = encoder.target(envs.env(i).target())?;
            }
            encoder.write(&mut self.inputs, i, &envs.observation(i), &self.codes[i]);
        }
        Ok(())
    }
}

pub(super) fn worker(
    rank: usize,
    ctx: &Ctx<'_>,
    shared: &Mutex<Shared>,
    counters: &Counters,
    tx: &Sender<Event>,
) -> Result<()> {
    let cfg = ctx.cfg;
    let seed = worker_seed(cfg.train.seed, rank, ctx.resumes);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let targets = |room| cfg.scenes.targets.targets(room);
    let mut sampler = TrainSampler::new(ctx.scenes.tasks(), &targets, seed)?;
    let mut source = Sampled::new(&mut sampler, &targets, cfg.train.limits.train);
    let b = cfg.a3c.envs_per_worker;
    let mut envs = VecEnv::new(ctx.scenes, ctx.reward, b)?;
    let (layout, mut synced) = {
        let g = shared.lock().map_err(poisoned)?;
        (g.model.info().layout, restore(rank, &g.carried, &mut envs)?)
    };
    envs.reset(&mut source)?;
    let first = ctx.encoder.target(envs.env(0).target())?;
    let mut acting = Acting {
        inputs: Inputs::zeros(layout, b),
        rollout: Rollout::new(layout, b),
        codes: vec![first; b],
        actions: Vec::new(),
        rewards: Vec::new(),
        dones: Vec::new(),
        acting_values: Vec::new(),
        acting_logits: Vec::new(),
        steps: Transitions::default(),
        env_actions: vec![Action::Done; b],
    };
    let mut carried: Option<RecurrentState> = None;
    let mut params = None;
    while counters.episodes.load(Ordering::SeqCst) < ctx.total
        && !counters.stop.load(Ordering::SeqCst)
    {
        let local = {
            let g = shared.lock().map_err(poisoned)?;
            g.model.clone()
        }
        .fork(&ctx.device);
        let params = params.get_or_insert_with(|| agents::parameters(&local));
        // With the graph kept, the acting pass is the pass the loss differentiates; otherwise
        // it runs on an inference copy and the update re-forwards the rollout.
        let inference = local.valid();
        let actor = if cfg.a3c.update.keeps_graph(cfg.model.preset) {
            &local
        } else {
            &inference
        };
        let start_state = carried.take().unwrap_or_else(|| actor.initial_state(b));
        let state = act(
            ctx,
            counters,
            tx,
            actor,
            &mut envs,
            &mut source,
            &mut acting,
            &mut rng,
            start_state.clone(),
        )?;
        let bootstrap = bootstrap_values(ctx, &inference, &envs, &mut acting, &state)?;
        let new_states = new_visited(&envs, &mut synced);
        update(
            rank,
            ctx,
            shared,
            counters,
            tx,
            &local,
            params,
            &acting,
            start_state,
            &bootstrap,
            new_states,
        )?;
        carried = Some(state.detach());
    }
    Ok(())
}

/// Restores worker `rank`'s saved visited lists (if `carried` has any) into its environments'
/// reward memories; returns how many keys each list then holds, `[environment][list]`.
///
/// # Errors
/// [`Error::Checkpoint`] when the saved lists do not fit the run's environments (another
/// number of environments or of lists per environment).
fn restore(rank: usize, carried: &Carried, envs: &mut VecEnv<'_>) -> Result<Vec<Vec<usize>>> {
    if let Some(saved) = carried.worker(rank) {
        if saved.len() != envs.num_envs() {
            return Err(Error::Checkpoint(format!(
                "the checkpoint's visited lists are for {} environments of worker {rank}, the \
                 run has {}",
                saved.len(),
                envs.num_envs()
            )));
        }
        for (i, lists) in saved.iter().enumerate() {
            let mut into = envs.memory_mut(i).visited_lists_mut();
            if lists.len() != into.len() {
                return Err(Error::Checkpoint(format!(
                    "the checkpoint has {} visited lists for environment {i} of worker {rank}, \
                     the run's reward has {}",
                    lists.len(),
                    into.len()
                )));
            }
            for (list, keys) in into.iter_mut().zip(lists) {
                for k in keys {
                    list.insert(*k);
                }
            }
        }
    }
    Ok((0..envs.num_envs())
        .map(|i| {
            let lists = envs.env(i).memory().visited_lists();
            lists.iter().map(|v| v.len()).collect()
        })
        .collect())
}

/// The keys the environments' visited lists gained since `synced` (`[environment][list]`,
/// the lengths last reported), which it then advances.
fn new_visited(envs: &VecEnv<'_>, synced: &mut [Vec<usize>]) -> Vec<Vec<Vec<StateKey>>> {
    synced
        .iter_mut()
        .enumerate()
        .map(|(i, seen)| {
            let lists = envs.env(i).memory().visited_lists();
            seen.resize(lists.len(), 0);
            lists
                .iter()
                .zip(seen.iter_mut())
                .map(|(v, n)| {
                    let new = v.keys_from(*n).collect();
                    *n = v.len();
                    new
                })
                .collect()
        })
        .collect()
}

/// Acts for one rollout (at most `a3c.rollout` steps; with one environment, until its episode
/// ends, as the reference), recording inputs, actions, rewards and the acting pass's values.
/// Returns the recurrent state after the last step.
#[expect(
    clippy::too_many_arguments,
    reason = "the worker's loop state, passed by parts"
)]
fn act(
    ctx: &Ctx<'_>,
    counters: &Counters,
    tx: &Sender<Event>,
    actor: &AnyModel,
    envs: &mut VecEnv<'_>,
    source: &mut Sampled<'_>,
    a: &mut Acting,
    rng: &mut ChaCha8Rng,
    mut state: RecurrentState,
) -> Result<RecurrentState> {
    let b = envs.num_envs();
    a.rollout.clear();
    a.actions.clear();
    a.rewards.clear();
    a.dones.clear();
    a.acting_values.clear();
    a.acting_logits.clear();
    let replay = !ctx.cfg.a3c.update.keeps_graph(ctx.cfg.model.preset);
    for _ in 0..ctx.cfg.a3c.rollout {
        a.encode(envs, ctx.encoder)?;
        a.inputs.sample_dropout(rng);
        state.reset_rows(envs.starts());
        if replay {
            a.rollout.push(&a.inputs, envs.starts());
        }
        let out = actor.forward(&a.inputs, state);
        let acts = sample_actions(&out.logits, rng);
        a.acting_logits.push(out.logits);
        // Kept as tensors: read back once per rollout, not once per step.
        a.acting_values.push(out.value);
        state = out.state;
        for (e, i) in a.env_actions.iter_mut().zip(&acts) {
            *e = Action::ALL[*i];
        }
        envs.step(&a.env_actions, source, &mut a.steps)?;
        a.actions.extend_from_slice(&acts);
        a.rewards.extend_from_slice(&a.steps.rewards);
        a.dones.extend_from_slice(&a.steps.dones);
        for f in a.steps.finished.drain(..) {
            counters.episodes.fetch_add(1, Ordering::SeqCst);
            // The monitor may have stopped; a closed channel only loses a log line.
            let _ = tx.send(Event::Episode(Box::new(f.result), f.terms));
        }
        counters.frames.fetch_add(b as u64, Ordering::Relaxed);
        // With one environment, a rollout ends with its episode (the reference's loop).
        if b == 1 && a.dones.last() == Some(&true) {
            break;
        }
    }
    Ok(state)
}

/// Bootstrap values V(s_T) of rows whose episode goes on past the rollout, as constants (on
/// the inference copy `actor`) and without dropout (never needed in the reference, whose rollouts cover whole episodes; its
/// model would be in training mode there).
fn bootstrap_values(
    ctx: &Ctx<'_>,
    actor: &AnyModel,
    envs: &VecEnv<'_>,
    a: &mut Acting,
    state: &RecurrentState,
) -> Result<Vec<f32>> {
    let b = envs.num_envs();
    let last = &a.dones[a.dones.len() - b..];
    if last.iter().all(|d| *d) {
        return Ok(vec![0.0; b]);
    }
    a.encode(envs, ctx.encoder)?;
    a.inputs.clear_dropout();
    let mut s = state.clone().without_autodiff();
    s.reset_rows(envs.starts());
    let v = agents::to_vec(actor.forward(&a.inputs, s).value);
    let last = &a.dones[a.dones.len() - b..];
    Ok(v.iter()
        .zip(last)
        .map(|(v, d)| if *d { 0.0 } else { *v })
        .collect())
}

/// Re-forwards the rollout with the autodiff graph, computes the A3C loss, clips the global
/// gradient norm and applies the gradients to the shared model.
#[expect(
    clippy::too_many_arguments,
    reason = "the worker's loop state, passed by parts"
)]
fn update(
    rank: usize,
    ctx: &Ctx<'_>,
    shared: &Mutex<Shared>,
    counters: &Counters,
    tx: &Sender<Event>,
    local: &AnyModel,
    params: &[ParamEntry],
    a: &Acting,
    start_state: RecurrentState,
    bootstrap: &[f32],
    new_states: Vec<Vec<Vec<StateKey>>>,
) -> Result<()> {
    let cfg = ctx.cfg;
    let b = cfg.a3c.envs_per_worker;
    let savn = cfg.model.kind == ModelKind::Savn;
    let clip = if savn && !cfg.a3c.clip_savn {
        0.0
    } else {
        cfg.a3c.max_grad_norm
    };
    let acting_values = Tensor::cat(a.acting_values.clone(), 0);
    let (logits, values_t, value_gap) = if cfg.a3c.update.keeps_graph(cfg.model.preset) {
        // The acting pass's outputs carry the autodiff graph: the loss is built on them.
        (Tensor::cat(a.acting_logits.clone(), 0), acting_values, 0.0)
    } else {
        // The re-forward starts from the state the acting pass started from (before the
        // resets of step 0, which `rollout.starts` replays) and sees the same dropout masks;
        // `value_gap` measures how far it lands from the acting pass.
        let unrolled = local.unroll(&a.rollout, start_state);
        let again = agents::to_vec(unrolled.values.clone());
        let acting = agents::to_vec(acting_values);
        let gap = again
            .iter()
            .zip(&acting)
            .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
        (unrolled.logits, unrolled.values, gap)
    };
    let values = agents::to_vec(values_t.clone());
    let (returns, advantages) = batched_returns_and_advantages(
        &a.rewards,
        &a.dones,
        &values,
        bootstrap,
        b,
        cfg.a3c.gamma,
        cfg.a3c.tau,
    );
    let loss = A3cLossConfig::new()
        .with_entropy(f64::from(cfg.a3c.entropy))
        .with_value(f64::from(cfg.a3c.value))
        .loss(
            logits,
            values_t,
            LossTargets {
                actions: &a.actions,
                advantages: &advantages,
                returns: &returns,
                weights: None,
            },
        );
    let parts = [
        scalar(&loss.total),
        scalar(&loss.policy),
        scalar(&loss.value),
        scalar(&loss.entropy),
    ];
    if !parts.iter().all(|x| x.is_finite()) {
        return Err(Error::Diverged(format!(
            "worker {rank}: loss {parts:?} after {} episodes",
            counters.episodes.load(Ordering::SeqCst)
        )));
    }
    let mut grads = GradientsParams::from_grads(loss.total.backward(), local);
    let grad_norm = clip_global_norm(&mut grads, params, clip);
    if !grad_norm.is_finite() {
        return Err(Error::Diverged(format!(
            "worker {rank}: gradient norm {grad_norm}"
        )));
    }
    {
        let mut g = shared.lock().map_err(poisoned)?;
        let s = &mut *g;
        s.model = s.opt.step(cfg.a3c.lr, s.model.clone(), grads);
        s.updates += 1;
        // The states the rollout visited join the checkpoints with the update they fed.
        s.carried.append(rank, new_states);
    }
    let _ = tx.send(Event::Update {
        loss: parts,
        steps: a.actions.len(),
        grad_norm,
        value_gap,
    });
    Ok(())
}

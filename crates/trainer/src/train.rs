//! Asynchronous advantage actor-critic (A3C) training, as the reference runs it (protocol §3),
//! with lockstep environments per worker as an option.
//!
//! N worker threads each hold their own environments and a local copy of the model, forked from
//! the shared one before every rollout (`fork` gives the copy its own autodiff graph and keeps
//! the parameter ids). A worker acts with an inference copy, re-runs the rollout once with the
//! autodiff graph, computes the A3C loss, clips the global gradient norm and applies the
//! gradients to the shared model through one mutex-guarded Adam (AMSGrad). The main thread
//! gathers episode and update records, draws the progress bar, writes the JSONL log and the
//! checkpoints.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use agents::burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use agents::burn::prelude::*;
use agents::{
    A3cLossConfig, ActorCritic, AnyModel, Encoder, Inputs, LossTargets, ModelKind, Priors,
    RecurrentState, Rollout, TargetCode, sample_actions,
};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use reward_shaping::{AnyReward, RewardTerms};
use scene_core::{Action, DataDir};
use serde::{Deserialize, Serialize};

use crate::checkpoint::{self, TrainState};
use crate::config::RunConfig;
use crate::env::{NavEnv, World};
use crate::episodes::TrainSampler;
use crate::grads::clip_global_norm;
use crate::io::{read_if_exists, remove_if_exists, write_atomic};
use crate::metrics::EpisodeResult;
use crate::rollout::batched_returns_and_advantages;
use crate::world::{load_world, reward_for};
use crate::{Error, Result};

/// What a finished training run reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Episodes trained in all (this run and earlier runs it resumed).
    pub episodes: u64,
    /// Environment steps in all.
    pub frames: u64,
    /// Gradient updates in all.
    pub updates: u64,
    /// Wall-clock seconds of this invocation.
    pub seconds: f64,
    /// Seconds spent in the training loop itself (without loading and preparing scenes).
    pub train_seconds: f64,
    /// Environment steps per second of this invocation.
    pub steps_per_second: f64,
    /// Success rate over the last logging window.
    pub recent_success: f64,
    /// The final checkpoint.
    pub checkpoint: PathBuf,
}

/// The training log's file name in a run folder.
const LOG_FILE: &str = "train.jsonl";

/// A line of the training log (`train.jsonl`), aggregated over the episodes since the last
/// line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogLine {
    /// Episodes trained so far.
    pub episodes: u64,
    /// Environment steps so far.
    pub frames: u64,
    /// Updates so far.
    pub updates: u64,
    /// Seconds since this invocation started.
    pub elapsed_s: f64,
    /// Environment steps per second over the window.
    pub steps_per_s: f64,
    /// Episodes in the window.
    pub window: usize,
    /// Success rate in the window.
    pub success: f64,
    /// Mean episode length.
    pub length: f64,
    /// Mean episode return.
    pub reward: f64,
    /// Mean per-episode sum of each reward term.
    pub terms: TermMeans,
    /// Mean total loss per update.
    pub loss: f64,
    /// Mean policy loss per update.
    pub policy_loss: f64,
    /// Mean value loss per update.
    pub value_loss: f64,
    /// Mean entropy per step.
    pub entropy: f64,
    /// Mean gradient norm before clipping.
    pub grad_norm: f64,
    /// Largest difference, over the window's updates, between a value the acting pass
    /// computed and the same value in the batched re-forward (rounding only, about 1e-6; a
    /// larger gap means the update does not see what the policy saw).
    #[serde(default)]
    pub value_gap: f64,
}

/// Per-episode means of the reward terms.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TermMeans {
    /// Step penalties.
    pub step_penalty: f64,
    /// Success rewards.
    pub success: f64,
    /// Partial rewards for the target.
    pub partial_target: f64,
    /// Partial rewards for parents.
    pub partial_parents: f64,
    /// Shaping.
    pub shaping: f64,
}

enum Event {
    Episode(Box<EpisodeResult>, RewardTerms),
    Update {
        loss: [f32; 4],
        steps: usize,
        grad_norm: f32,
        /// Largest difference between a value of the acting pass and the same value of the
        /// batched re-forward (zero up to rounding when the re-forward starts from the right
        /// state, resets the right rows and reuses the acting pass's dropout masks).
        value_gap: f32,
    },
}

struct Shared {
    model: AnyModel,
    opt: ModuleOptimizer,
    updates: u64,
}

struct Counters {
    /// Episodes finished.
    episodes: AtomicU64,
    /// Environment steps.
    frames: AtomicU64,
    stop: AtomicBool,
}

/// Everything a worker reads.
struct Ctx<'a> {
    cfg: &'a RunConfig,
    world: &'a World,
    reward: &'a AnyReward,
    encoder: &'a Encoder,
    device: Device,
    total: u64,
    /// How often the run was resumed, this invocation included (moves the workers' seeds).
    resumes: u64,
}

/// Trains a model as `cfg` says, writing the run into `out`: `config.toml` (resolved),
/// `train.jsonl`, `checkpoints/`.
///
/// # Errors
/// Configuration, data, preparation and I/O errors (also when `out` already holds a run: use
/// [`resume`]); [`Error::Diverged`] when a loss is not finite (the last good checkpoint stays
/// in place).
pub fn train(cfg: &RunConfig, data: &DataDir, out: &Path) -> Result<TrainReport> {
    cfg.validate()?;
    if checkpoint::latest(out)?.is_some() {
        return Err(Error::Config(format!(
            "{} already holds a run; resume it (objnav train --resume --out {0}) or choose another --out",
            out.display()
        )));
    }
    run(cfg.clone(), None, data, out)
}

/// Continues the run in `out` from its last checkpoint, with its saved configuration; a
/// larger `episodes` raises the run's total.
///
/// # Errors
/// [`Error::NotARun`] when `out` holds no run, [`Error::Checkpoint`] when it has no
/// checkpoint; otherwise as [`train`].
pub fn resume(data: &DataDir, out: &Path, episodes: Option<u64>) -> Result<TrainReport> {
    resume_with(
        data,
        out,
        &ResumeOverrides {
            episodes,
            ..ResumeOverrides::default()
        },
    )
}

/// What a resumed run may change in its saved configuration; everything else (model,
/// reward, scenes, A3C settings) stays as the run was started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ResumeOverrides {
    /// Raises the run's total of training episodes (a smaller value is ignored).
    pub episodes: Option<u64>,
    /// `train.log_every`.
    pub log_every: Option<u64>,
    /// `train.checkpoint_every`.
    pub checkpoint_every: Option<u64>,
    /// `train.progress`.
    pub progress: Option<bool>,
}

/// [`resume`] with overrides of the saved configuration's bookkeeping settings.
///
/// # Errors
/// As [`resume`]; [`Error::Config`] when an override is invalid.
pub fn resume_with(data: &DataDir, out: &Path, o: &ResumeOverrides) -> Result<TrainReport> {
    let mut cfg = RunConfig::load_run(out)?;
    if let Some(n) = o.episodes {
        cfg.train.episodes = cfg.train.episodes.max(n);
    }
    if let Some(n) = o.log_every {
        cfg.train.log_every = n;
    }
    if let Some(n) = o.checkpoint_every {
        cfg.train.checkpoint_every = n;
    }
    if let Some(p) = o.progress {
        cfg.train.progress = p;
    }
    cfg.validate()?;
    let state = checkpoint::latest(out)?.ok_or_else(|| {
        Error::Checkpoint(format!(
            "{}: no checkpoint to resume from (the run was stopped before its first one; start it again with objnav train)",
            out.display()
        ))
    })?;
    run(cfg, Some(state), data, out)
}

/// The seed of worker `rank`'s streams (episodes, dropout, actions): `seed + rank` as the
/// reference, moved by a large offset per resume so that a resumed run draws fresh episodes
/// rather than replaying its first ones.
fn worker_seed(seed: u64, rank: usize, resumes: u64) -> u64 {
    seed.wrapping_add(rank as u64)
        .wrapping_add(resumes.wrapping_mul(1_000_003))
}

/// Keeps the lines of a run's log up to the checkpoint a resume starts from (a killed run may
/// have logged past it, and its last line may be cut short), so the log reads as one run.
fn trim_log(path: &Path, episodes: u64) -> Result<()> {
    let Some(text) = read_if_exists(path)? else {
        return Ok(());
    };
    let mut kept = String::with_capacity(text.len());
    for line in text.lines() {
        let ok = serde_json::from_str::<serde_json::Value>(line)
            .ok()
            .and_then(|v| v.get("episodes").and_then(serde_json::Value::as_u64))
            .is_some_and(|e| e <= episodes);
        if ok {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    if kept.len() != text.len() {
        write_atomic(path, kept.as_bytes())?;
    }
    Ok(())
}

fn run(
    cfg: RunConfig,
    state: Option<checkpoint::Found>,
    data: &DataDir,
    out: &Path,
) -> Result<TrainReport> {
    let started = Instant::now();
    let resume = state.is_some();
    std::fs::create_dir_all(out).map_err(Error::io(out))?;
    write_atomic(&out.join("config.toml"), cfg.to_toml().as_bytes())?;
    let priors = Arc::new(Priors::load(data)?);
    let reward = reward_for(&cfg, data)?;
    let world = load_world(&cfg, data, &cfg.scenes.train_scenes(), cfg.train.progress)?;
    let device = Device::flex().autodiff();
    let (model, opt, mut progress) = match &state {
        Some(s) => checkpoint::load(s, &device, &cfg)?,
        None => {
            let model = cfg.model_config().init(&priors, &device)?;
            (model, adam_for(&cfg), TrainState::default())
        }
    };
    let log_path = out.join(LOG_FILE);
    match &state {
        Some(s) => trim_log(&log_path, s.state.episodes)?,
        // A fresh run: a log left by a run killed before its first checkpoint is stale.
        None => remove_if_exists(&log_path)?,
    }
    let encoder = Encoder::for_config(priors.clone(), &model.config());
    let shared = Mutex::new(Shared {
        model,
        opt,
        updates: progress.updates,
    });
    let counters = Counters {
        episodes: AtomicU64::new(progress.episodes),
        frames: AtomicU64::new(progress.frames),
        stop: AtomicBool::new(false),
    };
    // Counted before the streams are seeded, so the first resume already draws fresh ones.
    progress.resumes += u64::from(resume);
    let ctx = Ctx {
        cfg: &cfg,
        world: &world,
        reward: &reward,
        encoder: &encoder,
        device,
        total: cfg.train.episodes,
        resumes: progress.resumes,
    };
    let workers = cfg.workers();
    let loop_started = Instant::now();
    let (tx, rx) = mpsc::channel();
    let start_frames = progress.frames;
    let outcome = std::thread::scope(|scope| {
        let mut handles = Vec::new();
        for rank in 0..workers {
            let tx = tx.clone();
            let (ctx, shared, counters) = (&ctx, &shared, &counters);
            handles.push(scope.spawn(move || {
                let r = worker(rank, ctx, shared, counters, &tx);
                if r.is_err() {
                    counters.stop.store(true, Ordering::SeqCst);
                }
                r
            }));
        }
        drop(tx);
        let monitored = monitor(&ctx, &shared, &counters, rx, out, &mut progress, started);
        if monitored.is_err() {
            // The log or a checkpoint could not be written: stop the workers rather than
            // train on without them.
            counters.stop.store(true, Ordering::SeqCst);
        }
        let mut first_err = monitored.err();
        for h in handles {
            let r = h
                .join()
                .unwrap_or_else(|_| Err(Error::Worker("a worker panicked".into())));
            if let Err(e) = r {
                first_err.get_or_insert(e);
            }
        }
        match first_err {
            Some(e) => Err(e),
            None => Ok(()),
        }
    });
    outcome?;
    let train_seconds = loop_started.elapsed().as_secs_f64();
    // Final checkpoint.
    progress.episodes = counters.episodes.load(Ordering::SeqCst);
    progress.frames = counters.frames.load(Ordering::SeqCst);
    let ckpt = {
        let g = shared
            .lock()
            .expect("no worker panicked while holding the lock");
        progress.updates = g.updates;
        checkpoint::save(out, &g.model, &g.opt, &progress)?
    };
    let seconds = started.elapsed().as_secs_f64();
    Ok(TrainReport {
        episodes: progress.episodes,
        frames: progress.frames,
        updates: progress.updates,
        seconds,
        train_seconds,
        steps_per_second: (progress.frames - start_frames) as f64 / train_seconds.max(1e-9),
        recent_success: progress.recent_success,
        checkpoint: ckpt,
    })
}

/// The shared optimiser: Adam with the run's settings (AMSGrad, ε = 1e-3 by default).
pub(crate) fn adam_for(cfg: &RunConfig) -> ModuleOptimizer {
    AdamConfig::new()
        .with_beta_1(cfg.a3c.beta1)
        .with_beta_2(cfg.a3c.beta2)
        .with_epsilon(cfg.a3c.adam_eps)
        .with_amsgrad(cfg.a3c.amsgrad)
        .init()
}

fn worker(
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
    let mut sampler = TrainSampler::new(ctx.world.tasks(), &targets, seed)?;
    let b = cfg.a3c.envs_per_worker;
    let limit = cfg.train.limits.train;
    let mut envs: Vec<NavEnv> = (0..b).map(|_| NavEnv::new(ctx.world, ctx.reward)).collect();
    let mut codes: Vec<TargetCode> = Vec::with_capacity(b);
    for env in &mut envs {
        let (scene, start, target) = sampler.sample(ctx.world.tasks(), &targets);
        env.reset(ctx.world, ctx.reward, scene, start, target, limit);
        codes.push(ctx.encoder.target(target)?);
    }
    let savn = cfg.model.kind == ModelKind::Savn;
    let clip = if savn && !cfg.a3c.clip_savn {
        0.0
    } else {
        cfg.a3c.max_grad_norm
    };
    let loss_cfg = A3cLossConfig::new()
        .with_entropy(f64::from(cfg.a3c.entropy))
        .with_value(f64::from(cfg.a3c.value));
    let layout = shared.lock().map_err(poisoned)?.model.info().layout;
    let mut inputs = Inputs::zeros(layout, b);
    let mut rollout = Rollout::new(layout, b);
    let mut carried: Option<RecurrentState> = None;
    let mut starts = vec![true; b];
    let (mut actions, mut rewards, mut dones) = (Vec::new(), Vec::new(), Vec::new());
    let mut acting_values = Vec::new();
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
        let actor = local.valid();
        let start_state = carried.take().unwrap_or_else(|| actor.initial_state(b));
        let mut state = start_state.clone();
        rollout.clear();
        actions.clear();
        rewards.clear();
        dones.clear();
        for _ in 0..cfg.a3c.rollout {
            for (i, env) in envs.iter().enumerate() {
                ctx.encoder
                    .write(&mut inputs, i, &env.observation(ctx.world), &codes[i]);
            }
            inputs.sample_dropout(&mut rng);
            state.reset_rows(&starts);
            rollout.push(&inputs, &starts);
            let out = actor.forward(&inputs, state);
            let acts = sample_actions(&out.logits, &mut rng);
            // Kept as tensors: read back once per rollout, not once per step.
            acting_values.push(out.value);
            state = out.state;
            let mut any_done = false;
            for (i, env) in envs.iter_mut().enumerate() {
                let o = env.step(ctx.world, ctx.reward, Action::ALL[acts[i]]);
                actions.push(acts[i]);
                rewards.push(o.terms.total());
                dones.push(o.done);
                starts[i] = o.done;
                if o.done {
                    any_done = true;
                    let result = env.result(ctx.world);
                    let terms = env.terms_total();
                    let (scene, start, target) = sampler.sample(ctx.world.tasks(), &targets);
                    env.reset(ctx.world, ctx.reward, scene, start, target, limit);
                    codes[i] = ctx.encoder.target(target)?;
                    counters.episodes.fetch_add(1, Ordering::SeqCst);
                    // The monitor may have stopped; a closed channel only loses a log line.
                    let _ = tx.send(Event::Episode(Box::new(result), terms));
                }
            }
            counters.frames.fetch_add(b as u64, Ordering::Relaxed);
            // With one environment, a rollout ends with its episode (the reference's loop).
            if b == 1 && any_done {
                break;
            }
        }
        // Bootstrap values V(s_T) of rows whose episode goes on past the rollout, as constants
        // and without dropout (never needed in the reference, whose rollouts cover whole
        // episodes; its model would be in training mode there).
        let last = &dones[dones.len() - b..];
        let bootstrap = if last.iter().all(|d| *d) {
            vec![0.0; b]
        } else {
            for (i, env) in envs.iter().enumerate() {
                ctx.encoder
                    .write(&mut inputs, i, &env.observation(ctx.world), &codes[i]);
            }
            inputs.clear_dropout();
            let mut s = state.clone();
            s.reset_rows(&starts);
            let v = agents::to_vec(actor.forward(&inputs, s).value);
            v.iter()
                .zip(last)
                .map(|(v, d)| if *d { 0.0 } else { *v })
                .collect()
        };
        // The re-forward starts from the state the acting pass started from (before the
        // resets of step 0, which `rollout.starts` replays) and sees the same dropout masks.
        let unrolled = local.unroll(&rollout, start_state);
        let values = agents::to_vec(unrolled.values.clone());
        let acting = agents::to_vec(Tensor::cat(std::mem::take(&mut acting_values), 0));
        let value_gap = values
            .iter()
            .zip(&acting)
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        let (returns, advantages) = batched_returns_and_advantages(
            &rewards,
            &dones,
            &values,
            &bootstrap,
            b,
            cfg.a3c.gamma,
            cfg.a3c.tau,
        );
        let loss = loss_cfg.loss(
            unrolled.logits,
            unrolled.values,
            LossTargets {
                actions: &actions,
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
        let mut grads = GradientsParams::from_grads(loss.total.backward(), &local);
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
        }
        let _ = tx.send(Event::Update {
            loss: parts,
            steps: actions.len(),
            grad_norm,
            value_gap,
        });
        carried = Some(state.detach());
    }
    Ok(())
}

fn scalar(t: &Tensor<1>) -> f32 {
    agents::to_vec(t.clone())
        .first()
        .copied()
        .unwrap_or(f32::NAN)
}

fn poisoned<T>(_: T) -> Error {
    Error::Worker("the shared model's lock is poisoned (a worker panicked)".into())
}

/// Window accumulators of the monitor.
#[derive(Default)]
struct Window {
    episodes: usize,
    successes: usize,
    length: f64,
    reward: f64,
    terms: TermMeans,
    updates: usize,
    loss: [f64; 4],
    steps: usize,
    grad_norm: f64,
    value_gap: f64,
}

fn monitor(
    ctx: &Ctx<'_>,
    shared: &Mutex<Shared>,
    counters: &Counters,
    rx: Receiver<Event>,
    out: &Path,
    progress: &mut TrainState,
    started: Instant,
) -> Result<()> {
    let cfg = ctx.cfg;
    let bar = if cfg.train.progress {
        ProgressBar::new(ctx.total)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] {wide_bar} {pos}/{len} episodes {msg}")
            .expect("a valid template"),
    );
    bar.set_position(counters.episodes.load(Ordering::SeqCst));
    let log_path = out.join(LOG_FILE);
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(Error::io(&log_path))?;
    let mut w = Window::default();
    let mut window_start = (Instant::now(), counters.frames.load(Ordering::SeqCst));
    let mut next_log = (progress.episodes / cfg.train.log_every + 1) * cfg.train.log_every;
    let mut next_ckpt =
        (progress.episodes / cfg.train.checkpoint_every + 1) * cfg.train.checkpoint_every;
    let mut done = progress.episodes;
    loop {
        let event = rx.recv_timeout(Duration::from_millis(200));
        match event {
            Ok(Event::Episode(r, terms)) => {
                done += 1;
                w.episodes += 1;
                w.successes += usize::from(r.success);
                w.length += f64::from(r.length);
                w.reward += f64::from(r.reward);
                w.terms.step_penalty += f64::from(terms.step_penalty);
                w.terms.success += f64::from(terms.success);
                w.terms.partial_target += f64::from(terms.partial_target);
                w.terms.partial_parents += f64::from(terms.partial_parents);
                w.terms.shaping += f64::from(terms.shaping);
            }
            Ok(Event::Update {
                loss,
                steps,
                grad_norm,
                value_gap,
            }) => {
                w.updates += 1;
                for (a, l) in w.loss.iter_mut().zip(loss) {
                    *a += f64::from(l);
                }
                w.steps += steps;
                w.grad_norm += f64::from(grad_norm);
                w.value_gap = w.value_gap.max(f64::from(value_gap));
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        bar.set_position(done);
        if done >= next_log && w.episodes > 0 {
            let frames = counters.frames.load(Ordering::SeqCst);
            let dt = window_start.0.elapsed().as_secs_f64().max(1e-9);
            let line = log_line(
                &w,
                done,
                frames,
                shared,
                started,
                (frames - window_start.1) as f64 / dt,
            );
            progress.recent_success = line.success;
            bar.set_message(format!(
                "SR {:.1}% reward {:.2} {:.0} steps/s",
                100.0 * line.success,
                line.reward,
                line.steps_per_s
            ));
            use std::io::Write as _;
            writeln!(
                log,
                "{}",
                serde_json::to_string(&line).expect("a log line serialises")
            )
            .map_err(Error::io(&log_path))?;
            w = Window::default();
            window_start = (Instant::now(), frames);
            next_log = (done / cfg.train.log_every + 1) * cfg.train.log_every;
        }
        if done >= next_ckpt && done < ctx.total && !counters.stop.load(Ordering::SeqCst) {
            let g = shared.lock().map_err(poisoned)?;
            progress.episodes = done;
            progress.frames = counters.frames.load(Ordering::SeqCst);
            progress.updates = g.updates;
            checkpoint::save(out, &g.model, &g.opt, progress)?;
            drop(g);
            next_ckpt = (done / cfg.train.checkpoint_every + 1) * cfg.train.checkpoint_every;
        }
    }
    bar.finish_and_clear();
    Ok(())
}

fn log_line(
    w: &Window,
    episodes: u64,
    frames: u64,
    shared: &Mutex<Shared>,
    started: Instant,
    steps_per_s: f64,
) -> LogLine {
    let n = w.episodes.max(1) as f64;
    let u = w.updates.max(1) as f64;
    let updates = shared.lock().map_or(0, |g| g.updates);
    LogLine {
        episodes,
        frames,
        updates,
        elapsed_s: started.elapsed().as_secs_f64(),
        steps_per_s,
        window: w.episodes,
        success: w.successes as f64 / n,
        length: w.length / n,
        reward: w.reward / n,
        terms: TermMeans {
            step_penalty: w.terms.step_penalty / n,
            success: w.terms.success / n,
            partial_target: w.terms.partial_target / n,
            partial_parents: w.terms.partial_parents / n,
            shaping: w.terms.shaping / n,
        },
        loss: w.loss[0] / u,
        policy_loss: w.loss[1] / u,
        value_loss: w.loss[2] / u,
        entropy: w.loss[3] / w.steps.max(1) as f64,
        grad_norm: w.grad_norm / u,
        value_gap: w.value_gap,
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;

    use super::*;
    use crate::rollout::returns_and_advantages;

    /// A resume keeps the log lines up to its checkpoint and drops later ones and a line
    /// that a kill cut short.
    #[test]
    fn trim_log_keeps_lines_up_to_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("train.jsonl");
        trim_log(&p, 10).unwrap();
        assert!(!p.exists(), "a missing log stays missing");
        std::fs::write(
            &p,
            "{\"episodes\": 5}\n{\"episodes\": 10}\n{\"episodes\": 15}\n{\"episo",
        )
        .unwrap();
        trim_log(&p, 10).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "{\"episodes\": 5}\n{\"episodes\": 10}\n"
        );
    }

    /// Workers of one run get distinct seeds, and every resume moves all of them.
    #[test]
    fn worker_seeds_differ_by_rank_and_resume() {
        let mut seen = std::collections::HashSet::new();
        for resumes in 0..3 {
            for rank in 0..16 {
                assert!(seen.insert(worker_seed(7, rank, resumes)));
            }
        }
        assert_eq!(worker_seed(7, 2, 0), 9, "seed + rank as the reference");
    }

    /// The A3C loss of a scripted 3-step rollout, by hand: the returns and advantages of this
    /// module, then the agents crate's loss on known logits and values.
    #[test]
    fn loss_of_a_three_step_rollout_by_hand() {
        let dev = Device::flex();
        // Rewards -0.01, -0.01, 5 (success at the third step); V = 0.5, 1.0, 2.0; γ = 0.99.
        let rewards = [-0.01f32, -0.01, 5.0];
        let values = [0.5f32, 1.0, 2.0];
        let dones = [false, false, true];
        let (ret, adv) =
            batched_returns_and_advantages(&rewards, &dones, &values, &[0.0], 1, 0.99, 1.0);
        let r2 = 5.0f64;
        let r1 = -0.01 + 0.99 * r2;
        let r0 = -0.01 + 0.99 * r1;
        for (got, want) in ret.iter().zip([r0, r1, r2]) {
            assert_relative_eq!(f64::from(*got), want, epsilon = 1e-5);
        }
        for (t, want) in [r0 - 0.5, r1 - 1.0, r2 - 2.0].iter().enumerate() {
            assert_relative_eq!(f64::from(adv[t]), *want, epsilon = 1e-5);
        }
        // Logits: step 0 uniform; step 1 favours MoveAhead; step 2 favours Done.
        let logits: Vec<f32> = [
            [0.0f32, 0.0, 0.0, 0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ]
        .concat();
        let actions = [1usize, 0, 5];
        let log_softmax = |row: &[f32]| -> Vec<f64> {
            let m = row.iter().map(|x| f64::from(*x)).fold(f64::MIN, f64::max);
            let z: f64 = row.iter().map(|x| (f64::from(*x) - m).exp()).sum();
            row.iter().map(|x| f64::from(*x) - m - z.ln()).collect()
        };
        let (mut pg, mut ent, mut vl) = (0.0f64, 0.0f64, 0.0f64);
        for t in 0..3 {
            let lp = log_softmax(&logits[t * 6..(t + 1) * 6]);
            pg -= lp[actions[t]] * f64::from(adv[t]);
            ent -= lp.iter().map(|l| l.exp() * l).sum::<f64>();
            vl += 0.5 * (f64::from(ret[t]) - f64::from(values[t])).powi(2);
        }
        let want_total = pg - 0.01 * ent + 0.5 * vl;
        let loss = A3cLossConfig::new().loss(
            Tensor::<2>::from_data(TensorData::new(logits, [3, 6]), &dev),
            Tensor::<2>::from_data(TensorData::new(values.to_vec(), [3, 1]), &dev),
            LossTargets {
                actions: &actions,
                advantages: &adv,
                returns: &ret,
                weights: None,
            },
        );
        assert_relative_eq!(f64::from(scalar(&loss.value)), vl, epsilon = 1e-4);
        assert_relative_eq!(f64::from(scalar(&loss.entropy)), ent, epsilon = 1e-4);
        assert_relative_eq!(f64::from(scalar(&loss.total)), want_total, epsilon = 1e-4);
    }

    #[test]
    fn batched_targets_match_per_episode_returns() {
        // Two environments over 4 steps; env 0's episode ends at t = 1 and a new one runs on,
        // env 1 runs through and is bootstrapped.
        let b = 2;
        let rewards = [-0.01, 1.0, 5.0, -0.01, 0.5, 0.0, -0.01, 0.2];
        let dones = [false, false, true, false, false, false, false, false];
        let values = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8];
        let bootstrap = [0.9, 1.1];
        let (r, a) =
            batched_returns_and_advantages(&rewards, &dones, &values, &bootstrap, b, 0.9, 1.0);
        // Env 0, first episode: steps 0..2 ended (bootstrap 0).
        let (r0, a0) = returns_and_advantages(&[-0.01, 5.0], &[0.1, 0.3], 0.0, 0.9, 1.0);
        // Env 0, second episode: steps 2..4, bootstrapped.
        let (r1, a1) = returns_and_advantages(&[0.5, -0.01], &[0.5, 0.7], 0.9, 0.9, 1.0);
        // Env 1: all four steps, bootstrapped.
        let (r2, a2) = returns_and_advantages(
            &[1.0, -0.01, 0.0, 0.2],
            &[0.2, 0.4, 0.6, 0.8],
            1.1,
            0.9,
            1.0,
        );
        let env0_r = [r[0], r[2], r[4], r[6]];
        let env0_a = [a[0], a[2], a[4], a[6]];
        for (got, want) in env0_r.iter().zip(r0.iter().chain(&r1)) {
            assert_relative_eq!(got, want, epsilon = 1e-6);
        }
        for (got, want) in env0_a.iter().zip(a0.iter().chain(&a1)) {
            assert_relative_eq!(got, want, epsilon = 1e-6);
        }
        for (k, t) in [1usize, 3, 5, 7].iter().enumerate() {
            assert_relative_eq!(r[*t], r2[k], epsilon = 1e-6);
            assert_relative_eq!(a[*t], a2[k], epsilon = 1e-6);
        }
    }
}

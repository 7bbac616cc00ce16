//! Evaluation: replay a fixed episode set with a trained model and score it as the reference
//! does (protocol §5).

use std::path::{Path, PathBuf};

use agents::burn::prelude::*;
use agents::burn::tensor::activation::softmax;
use agents::{ActorCritic, AnyModel, Encoder, Inputs, Priors, TargetCode, sample_actions};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use reward_shaping::AnyReward;
use scene_core::{Action, DataDir};
use serde::{Deserialize, Serialize};

use crate::checkpoint;
use crate::config::RunConfig;
use crate::env::{NavEnv, StepLimits, World};
use crate::episodes::{Episode, EpisodeSet, generate};
use crate::io::write_atomic;
use crate::metrics::{EpisodeResult, PathMetric, Summary};
use crate::world::{load_world, reward_for};
use crate::{Error, Result};

/// How to act during evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalOptions {
    /// Most likely action instead of a sample.
    pub greedy: bool,
    /// Seed of the action sampling.
    pub seed: u64,
    /// Environments stepped in lockstep.
    pub envs: usize,
    /// Step limits.
    pub limits: StepLimits,
}

/// Plays every episode of `episodes` with `model` and returns one result per episode, in order.
///
/// Episodes run in lockstep batches of `opts.envs`; each environment takes the next episode
/// when its own ends, so results do not depend on the batch size except through the sampled
/// actions' random stream.
///
/// # Errors
/// [`Error::Episodes`] when an episode does not fit the world, and agents' errors for targets
/// without an embedding.
pub fn play(
    model: &AnyModel,
    encoder: &Encoder,
    world: &World,
    reward: &AnyReward,
    episodes: &[Episode],
    opts: &EvalOptions,
    bar: &ProgressBar,
) -> Result<Vec<EpisodeResult>> {
    if episodes.is_empty() {
        return Ok(Vec::new());
    }
    world.check(episodes)?;
    // Every target must have an embedding before the first episode starts.
    for e in episodes {
        encoder.target(e.target)?;
    }
    let b = opts.envs.min(episodes.len()).max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut envs: Vec<NavEnv> = (0..b).map(|_| NavEnv::new(world, reward)).collect();
    let mut slot: Vec<Option<usize>> = vec![None; b];
    let mut codes: Vec<Option<TargetCode>> = vec![None; b];
    let mut results: Vec<Option<EpisodeResult>> = vec![None; episodes.len()];
    let mut next = 0usize;
    let mut starts = vec![true; b];
    let mut inputs = Inputs::zeros(model.info().layout, b);
    let mut state = model.initial_state(b);
    let start_episode =
        |i: usize, env: &mut NavEnv, next: &mut usize| -> Result<Option<(usize, TargetCode)>> {
            if *next >= episodes.len() {
                return Ok(None);
            }
            let e = &episodes[*next];
            let scene = world.index_of(e.scene).expect("checked above");
            let limit = opts.limits.eval_for(e.scene.room_type());
            env.reset(world, reward, scene, e.start.state()?, e.target, limit);
            let _ = i;
            let code = encoder.target(e.target)?;
            *next += 1;
            Ok(Some((*next - 1, code)))
        };
    for i in 0..b {
        if let Some((k, code)) = start_episode(i, &mut envs[i], &mut next)? {
            slot[i] = Some(k);
            codes[i] = Some(code);
        }
    }
    while slot.iter().any(Option::is_some) {
        for i in 0..b {
            if let (Some(_), Some(code)) = (slot[i], &codes[i]) {
                encoder.write(&mut inputs, i, &envs[i].observation(world), code);
            }
        }
        state.reset_rows(&starts);
        let out = model.forward(&inputs, state);
        let actions = if opts.greedy {
            let p = agents::to_vec(softmax(out.logits.clone(), 1));
            p.chunks_exact(6)
                .map(|row| {
                    row.iter()
                        .enumerate()
                        .max_by(|a, b| a.1.total_cmp(b.1))
                        .map_or(0, |(i, _)| i)
                })
                .collect()
        } else {
            sample_actions(&out.logits, &mut rng)
        };
        state = out.state;
        for i in 0..b {
            starts[i] = false;
            let Some(k) = slot[i] else { continue };
            let o = envs[i].step(world, reward, Action::ALL[actions[i]]);
            if o.done {
                results[k] = Some(envs[i].result(world));
                bar.inc(1);
                starts[i] = true;
                match start_episode(i, &mut envs[i], &mut next)? {
                    Some((k2, code)) => {
                        slot[i] = Some(k2);
                        codes[i] = Some(code);
                    }
                    None => {
                        slot[i] = None;
                        codes[i] = None;
                    }
                }
            }
        }
    }
    Ok(results
        .into_iter()
        .map(|r| r.expect("every episode ran"))
        .collect())
}

/// The result file of `objnav eval`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// The run evaluated.
    pub run: PathBuf,
    /// The checkpoint evaluated.
    pub checkpoint: PathBuf,
    /// Episodes trained when it was written.
    pub trained_episodes: u64,
    /// The episode file, or `generated` with its split and seed.
    pub episodes: String,
    /// Whether actions were greedy.
    pub greedy: bool,
    /// The SPL path metric of the headline numbers ([`EvalReport::headline`]): the run's
    /// `eval.path_metric` or the command line's choice.
    #[serde(default)]
    pub metric: PathMetric,
    /// The scores, with path lengths in actions.
    pub summary: Summary,
    /// The scores with SPL in metres.
    pub summary_metres: Summary,
    /// One result per episode.
    pub results: Vec<EpisodeResult>,
}

impl EvalReport {
    /// The scores under the report's [`metric`](EvalReport::metric).
    pub fn headline(&self) -> &Summary {
        match self.metric {
            PathMetric::Actions => &self.summary,
            PathMetric::Metres => &self.summary_metres,
        }
    }
}

/// Evaluates the latest checkpoint of run `run` on `episodes_file` (or on the run's generated
/// evaluation set) and writes `run/eval/<name>.json`.
///
/// # Errors
/// [`Error::NotARun`] when `run` holds no run; checkpoint, data and episode errors (an empty
/// episode set is one).
pub fn evaluate_run(
    run: &Path,
    data: &DataDir,
    episodes_file: Option<&Path>,
    overrides: &EvalOverrides,
) -> Result<(EvalReport, PathBuf)> {
    let mut cfg = RunConfig::load_run(run)?;
    if let Some(g) = overrides.greedy {
        cfg.eval.greedy = g;
    }
    if let Some(n) = overrides.per_room {
        cfg.eval.per_room = n;
    }
    if let Some(s) = overrides.seed {
        cfg.eval.seed = s;
    }
    if let Some(m) = overrides.path_metric {
        cfg.eval.path_metric = m;
    }
    cfg.validate()?;
    let found = checkpoint::latest(run)?
        .ok_or_else(|| Error::Checkpoint(format!("{}: no checkpoint", run.display())))?;
    let device = Device::flex();
    let (model, _) = agents::checkpoint::load_kind(&found.model(), cfg.model.kind, &device)?;
    let priors = std::sync::Arc::new(Priors::load(data)?);
    let encoder = Encoder::for_config(priors, &model.config());
    let reward = reward_for(&cfg, data)?;
    let (set, label) = match episodes_file.or(cfg.eval.episodes.as_deref()) {
        Some(p) => (EpisodeSet::load(p)?, p.display().to_string()),
        None => {
            let world = load_world(&cfg, data, &cfg.scenes.eval_scenes(), overrides.progress)?;
            let targets = |room| cfg.scenes.targets.targets(room);
            let set = generate(
                world.tasks(),
                &targets,
                cfg.scenes.split,
                cfg.scenes.eval_part,
                cfg.eval.per_room,
                cfg.eval.episode_seed,
            )?;
            let path = run.join("eval").join(format!(
                "episodes-{}-{}-{}.json",
                cfg.scenes.split, cfg.scenes.eval_part, cfg.eval.episode_seed
            ));
            set.save(&path)?;
            (set, path.display().to_string())
        }
    };
    if set.episodes.is_empty() {
        return Err(Error::Episodes(format!(
            "{label}: the episode set is empty"
        )));
    }
    let mut scenes: Vec<_> = set.episodes.iter().map(|e| e.scene).collect();
    scenes.sort_unstable();
    scenes.dedup();
    let world = load_world(&cfg, data, &scenes, overrides.progress)?;
    let bar = if overrides.progress {
        ProgressBar::new(set.episodes.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "[{elapsed_precise}] {wide_bar} {pos}/{len} episodes ({per_sec})",
        )
        .expect("a valid template"),
    );
    let opts = EvalOptions {
        greedy: cfg.eval.greedy,
        seed: cfg.eval.seed,
        envs: cfg.eval.envs,
        limits: cfg.train.limits,
    };
    let results = play(
        &model,
        &encoder,
        &world,
        &reward,
        &set.episodes,
        &opts,
        &bar,
    )?;
    bar.finish_and_clear();
    let report = EvalReport {
        run: run.to_owned(),
        checkpoint: found.dir.clone(),
        trained_episodes: found.state.episodes,
        episodes: label,
        greedy: cfg.eval.greedy,
        metric: cfg.eval.path_metric,
        summary: Summary::of(&results, PathMetric::Actions),
        summary_metres: Summary::of(&results, PathMetric::Metres),
        results,
    };
    let name = overrides
        .name
        .clone()
        .unwrap_or_else(|| format!("eval-ep{:09}", found.state.episodes));
    let out = run.join("eval").join(format!("{name}.json"));
    write_atomic(
        &out,
        serde_json::to_string_pretty(&report)
            .expect("serialises")
            .as_bytes(),
    )?;
    Ok((report, out))
}

/// Command-line overrides of the run's `[eval]` section.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EvalOverrides {
    /// Greedy actions.
    pub greedy: Option<bool>,
    /// Episodes per room type of the generated set.
    pub per_room: Option<usize>,
    /// Sampling seed.
    pub seed: Option<u64>,
    /// SPL path metric of the headline numbers.
    pub path_metric: Option<PathMetric>,
    /// Name of the result file (without `.json`).
    pub name: Option<String>,
    /// Draw progress bars.
    pub progress: bool,
}

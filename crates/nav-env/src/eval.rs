//! The evaluation protocol: play every episode of a fixed set once with a [`Policy`] and
//! return one [`EpisodeResult`] per episode, in order, for [`crate::metrics::Summary`] (SR,
//! SPL, `L ≥ 5`, per room type). Step limits are the evaluation ones (100 actions, 200 in
//! living rooms); every action counts, Done and failed moves included (see docs/PROTOCOL.md
//! §5).

use reward_shaping::AnyReward;
use scene_core::{Action, Progress};

use crate::env::StepLimits;
use crate::episodes::Episode;
use crate::metrics::EpisodeResult;
use crate::policy::Policy;
use crate::scenes::SceneSet;
use crate::vec_env::{EpisodeList, Transitions, VecEnv};
use crate::{Error, Result};

/// How to run an evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlayOptions {
    /// Environments stepped in lockstep (at most one per episode).
    pub envs: usize,
    /// Step limits.
    pub limits: StepLimits,
}

impl Default for PlayOptions {
    fn default() -> Self {
        PlayOptions {
            envs: 8,
            limits: StepLimits::default(),
        }
    }
}

/// Plays every episode of `episodes` with `policy` and returns one result per episode, in
/// order; `progress` advances by one per finished episode.
///
/// Episodes run in lockstep batches of `opts.envs`; each slot takes the next episode when its
/// own ends, so results depend on the batch size only through a stochastic policy's stream.
///
/// # Errors
/// [`Error::Episodes`] when an episode does not fit `set` (checked before the first step), and
/// the policy's errors.
pub fn play(
    policy: &mut dyn Policy,
    set: &SceneSet,
    reward: &AnyReward,
    episodes: &[Episode],
    opts: &PlayOptions,
    progress: &dyn Progress,
) -> Result<Vec<EpisodeResult>> {
    if episodes.is_empty() {
        return Ok(Vec::new());
    }
    set.check(episodes)?;
    let b = opts.envs.min(episodes.len()).max(1);
    let mut source = EpisodeList::new(episodes, opts.limits);
    let mut envs = VecEnv::new(set, reward, b)?;
    // Results keep each episode's path and reward terms (`objnav episode` draws them).
    envs.record_trajectories(true);
    envs.reset(&mut source)?;
    policy.begin(b)?;
    progress.start("episodes", episodes.len() as u64);
    let mut results: Vec<Option<EpisodeResult>> = vec![None; episodes.len()];
    let mut actions = vec![Action::Done; b];
    let mut out = Transitions::default();
    while envs.any_active() {
        policy.act(&envs, &mut actions)?;
        envs.step(&actions, &mut source, &mut out)?;
        for f in out.finished.drain(..) {
            results[f.episode as usize] = Some(f.result);
            progress.advance(1, "");
        }
    }
    progress.finish();
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| r.ok_or_else(|| Error::Episodes(format!("episode {i} never ended"))))
        .collect()
}

//! A lockstep vectorised environment: `B` navigation episodes stepped together, each slot
//! starting its next episode by itself when its current one ends (auto-reset), with the masks a
//! recurrent policy needs. The shape is Gymnasium's `VectorEnv` and EnvPool's: one call steps
//! every environment; observations, rewards and "episode ended" flags come back per slot.
//!
//! Where the next episode comes from is an [`EpisodeSource`]: the reference's training sampler
//! ([`Sampled`]), which never runs out, or a fixed list ([`EpisodeList`]), after whose last
//! episode a slot goes idle. Training and evaluation both drive environments through this type.
//!
//! ```no_run
//! # fn demo(set: &nav_env::SceneSet, reward: &reward_shaping::AnyReward,
//! #         episodes: &[nav_env::episodes::Episode]) -> nav_env::Result<()> {
//! use nav_env::{EpisodeList, StepLimits, Transitions, VecEnv};
//! use scene_core::Action;
//! let mut source = EpisodeList::new(episodes, StepLimits::default());
//! let mut envs = VecEnv::new(set, reward, 8)?;
//! envs.reset(&mut source)?;
//! let mut out = Transitions::default();
//! while envs.any_active() {
//!     let actions = vec![Action::RotateLeft; envs.num_envs()];
//!     envs.step(&actions, &mut source, &mut out)?;
//!     for f in &out.finished {
//!         println!("episode {}: success {}", f.episode, f.result.success);
//!     }
//! }
//! # Ok(()) }
//! ```

use perception::Observation;
use reward_shaping::{AnyMemory, AnyReward, RewardTerms};
use scene_core::{Action, AgentState, Target};

use crate::env::{NavEnv, StepLimits};
use crate::episodes::{Episode, Targets, TrainSampler};
use crate::metrics::EpisodeResult;
use crate::scenes::SceneSet;
use crate::{Error, Result};

/// The episode a slot starts next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStart {
    /// The source's number of the episode (its index in a fixed list; a running count for a
    /// sampler).
    pub id: u64,
    /// Scene index in the [`SceneSet`].
    pub scene: usize,
    /// Start state.
    pub start: AgentState,
    /// The target.
    pub target: Target,
    /// Step limit.
    pub max_steps: u32,
}

impl EpisodeStart {
    /// Checks that the start is a state of its scene in `set` (what [`NavEnv::reset`] needs).
    ///
    /// # Errors
    /// [`Error::Episodes`] naming the episode, the start and the scene.
    pub fn check(&self, set: &SceneSet) -> Result<()> {
        let task = &set.tasks()[self.scene];
        if task.graph.id(&self.start).is_none() {
            return Err(Error::Episodes(format!(
                "episode {}: start ({}, {}, {}°, {}°) is not a state of {}",
                self.id,
                self.start.x,
                self.start.z,
                self.start.rotation.degrees(),
                self.start.horizon,
                task.id
            )));
        }
        Ok(())
    }
}

/// Where a [`VecEnv`] takes its episodes from when a slot resets.
pub trait EpisodeSource {
    /// The next episode, or `None` when there are no more (the slot then idles).
    ///
    /// # Errors
    /// When the next episode cannot be placed in `set`.
    fn next_episode(&mut self, set: &SceneSet) -> Result<Option<EpisodeStart>>;
}

/// The reference's training sampler as an endless [`EpisodeSource`].
pub struct Sampled<'a> {
    sampler: &'a mut TrainSampler,
    targets: &'a dyn Targets,
    max_steps: u32,
    count: u64,
}

impl<'a> Sampled<'a> {
    /// Draws from `sampler` with the room types' `targets`; every episode ends after
    /// `max_steps` actions at most.
    pub fn new(sampler: &'a mut TrainSampler, targets: &'a dyn Targets, max_steps: u32) -> Self {
        Sampled {
            sampler,
            targets,
            max_steps,
            count: 0,
        }
    }
}

impl EpisodeSource for Sampled<'_> {
    fn next_episode(&mut self, set: &SceneSet) -> Result<Option<EpisodeStart>> {
        let (scene, start, target) = self.sampler.sample(set.tasks(), self.targets);
        self.count += 1;
        Ok(Some(EpisodeStart {
            id: self.count - 1,
            scene,
            start,
            target,
            max_steps: self.max_steps,
        }))
    }
}

/// A fixed list of episodes, played once each in order, with the evaluation step limits.
#[derive(Debug, Clone)]
pub struct EpisodeList<'a> {
    episodes: &'a [Episode],
    limits: StepLimits,
    next: usize,
}

impl<'a> EpisodeList<'a> {
    /// The episodes of `episodes`, each capped at `limits.eval_for(room type)` actions.
    pub fn new(episodes: &'a [Episode], limits: StepLimits) -> Self {
        EpisodeList {
            episodes,
            limits,
            next: 0,
        }
    }
}

impl EpisodeSource for EpisodeList<'_> {
    fn next_episode(&mut self, set: &SceneSet) -> Result<Option<EpisodeStart>> {
        let Some(e) = self.episodes.get(self.next) else {
            return Ok(None);
        };
        let scene = set.index_of(e.scene).ok_or_else(|| {
            Error::Episodes(format!(
                "episode {}: scene {} is not loaded",
                self.next, e.scene
            ))
        })?;
        self.next += 1;
        Ok(Some(EpisodeStart {
            id: (self.next - 1) as u64,
            scene,
            start: e.start.state()?,
            target: e.target,
            max_steps: self.limits.eval_for(e.scene.room_type()),
        }))
    }
}

/// An episode that ended during a [`VecEnv::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Finished {
    /// The slot it ran in.
    pub slot: usize,
    /// The source's number of the episode ([`EpisodeStart::id`]).
    pub episode: u64,
    /// Its result.
    pub result: EpisodeResult,
    /// The sum of its reward terms.
    pub terms: RewardTerms,
}

/// What one [`VecEnv::step`] returned, per slot; reused between steps (no allocation once
/// grown).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Transitions {
    /// Each slot's reward of this step (0 for an idle slot).
    pub rewards: Vec<f32>,
    /// Whether the slot's episode ended with this step (false for an idle slot).
    pub dones: Vec<bool>,
    /// The episodes that ended, in slot order.
    pub finished: Vec<Finished>,
}

/// `B` navigation environments stepped in lockstep, with auto-reset.
#[derive(Debug, Clone)]
pub struct VecEnv<'s> {
    set: &'s SceneSet,
    reward: &'s AnyReward,
    envs: Vec<NavEnv>,
    /// The episode each slot plays; `None` once the source ran out.
    playing: Vec<Option<u64>>,
    /// Slots whose episode began at the last reset or step.
    starts: Vec<bool>,
}

impl<'s> VecEnv<'s> {
    /// `num_envs` environments over `set`, paying `reward`; call [`VecEnv::reset`] first.
    ///
    /// # Errors
    /// [`Error::Config`] when `num_envs` is 0 or the set is empty.
    pub fn new(set: &'s SceneSet, reward: &'s AnyReward, num_envs: usize) -> Result<Self> {
        if num_envs == 0 {
            return Err(Error::Config(
                "a vectorised environment needs at least one environment".into(),
            ));
        }
        if set.is_empty() {
            return Err(Error::Config("the scene set is empty".into()));
        }
        Ok(VecEnv {
            set,
            reward,
            envs: (0..num_envs).map(|_| NavEnv::new(set, reward)).collect(),
            playing: vec![None; num_envs],
            starts: vec![true; num_envs],
        })
    }

    /// Starts a new episode from `source` in every slot (slots for which it has none idle).
    ///
    /// # Errors
    /// As the source's [`EpisodeSource::next_episode`].
    pub fn reset(&mut self, source: &mut dyn EpisodeSource) -> Result<()> {
        for i in 0..self.envs.len() {
            self.start(i, source)?;
        }
        Ok(())
    }

    fn start(&mut self, i: usize, source: &mut dyn EpisodeSource) -> Result<()> {
        self.starts[i] = true;
        self.playing[i] = None;
        if let Some(e) = source.next_episode(self.set)? {
            e.check(self.set)?;
            self.envs[i].reset(
                self.set,
                self.reward,
                e.scene,
                e.start,
                e.target,
                e.max_steps,
            );
            self.playing[i] = Some(e.id);
        }
        Ok(())
    }

    /// Applies `actions[i]` in every active slot (idle slots ignore theirs), fills `out`, and
    /// starts the next episode from `source` in each slot whose episode ended, in slot order.
    ///
    /// # Errors
    /// [`Error::Config`] when `actions` has not one entry per slot; as the source's
    /// [`EpisodeSource::next_episode`].
    pub fn step(
        &mut self,
        actions: &[Action],
        source: &mut dyn EpisodeSource,
        out: &mut Transitions,
    ) -> Result<()> {
        let b = self.envs.len();
        if actions.len() != b {
            return Err(Error::Config(format!(
                "{} actions for {b} environments",
                actions.len()
            )));
        }
        out.rewards.clear();
        out.dones.clear();
        out.finished.clear();
        for (i, &action) in actions.iter().enumerate() {
            self.starts[i] = false;
            let Some(id) = self.playing[i] else {
                out.rewards.push(0.0);
                out.dones.push(false);
                continue;
            };
            let o = self.envs[i].step(self.set, self.reward, action);
            out.rewards.push(o.terms.total());
            out.dones.push(o.done);
            if o.done {
                out.finished.push(Finished {
                    slot: i,
                    episode: id,
                    result: self.envs[i].result(self.set),
                    terms: self.envs[i].terms_total(),
                });
                self.start(i, source)?;
            }
        }
        Ok(())
    }

    /// Whether the episodes started from now on record their trajectory into
    /// [`EpisodeResult::trajectory`] ([`NavEnv::record_trajectory`]); off by default.
    pub fn record_trajectories(&mut self, on: bool) {
        for e in &mut self.envs {
            e.record_trajectory(on);
        }
    }

    /// Number of slots `B`.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Slot `i`'s environment (its state, target, distances, episode so far).
    pub fn env(&self, i: usize) -> &NavEnv {
        &self.envs[i]
    }

    /// Slot `i`'s reward memory, to restore what a checkpoint saved of it (the
    /// `reference-code` reward's visited lists, [`reward_shaping::AnyMemory::visited_lists`]).
    pub fn memory_mut(&mut self, i: usize) -> &mut AnyMemory {
        self.envs[i].memory_mut()
    }

    /// Slot `i`'s current observation (of its last episode when the slot is idle).
    pub fn observation(&self, i: usize) -> Observation<'s> {
        self.envs[i].observation(self.set)
    }

    /// Whether slot `i` plays an episode.
    pub fn is_active(&self, i: usize) -> bool {
        self.playing[i].is_some()
    }

    /// Whether any slot plays an episode.
    pub fn any_active(&self) -> bool {
        self.playing.iter().any(Option::is_some)
    }

    /// The source's number of the episode slot `i` plays.
    pub fn episode(&self, i: usize) -> Option<u64> {
        self.playing[i]
    }

    /// Per slot, whether its episode began at the last reset or step (also true for a slot that
    /// went idle): a recurrent policy resets its state in these rows.
    pub fn starts(&self) -> &[bool] {
        &self.starts
    }

    /// The scenes.
    pub fn scenes(&self) -> &'s SceneSet {
        self.set
    }

    /// The reward.
    pub fn reward(&self) -> &'s AnyReward {
        self.reward
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episodes::TrainSampler;
    use crate::testutil::{binary, episodes, world};
    use reward_shaping::TargetSet;

    #[test]
    fn the_reference_rewards_visited_lists_persist_and_restore() {
        let set = world();
        let reward = reward_shaping::RewardConfig::ReferenceCode(Default::default())
            .build(&std::sync::Arc::new(reward_shaping::RelationPrior::empty()))
            .unwrap();
        let list = episodes(6, 4);
        let mut source = EpisodeList::new(&list, StepLimits::default());
        let mut envs = VecEnv::new(set, &reward, 2).unwrap();
        envs.reset(&mut source).unwrap();
        let mut out = Transitions::default();
        for a in [
            Action::RotateLeft,
            Action::LookDown,
            Action::Done,
            Action::RotateRight,
        ] {
            envs.step(&[a; 2], &mut source, &mut out).unwrap();
        }
        let keys = |envs: &VecEnv<'_>, i: usize| -> Vec<reward_shaping::StateKey> {
            let lists = envs.env(i).memory().visited_lists();
            assert_eq!(lists.len(), 1);
            lists[0].keys_from(0).collect()
        };
        // Three states: the Done's is the LookDown's, and the last step is the next
        // episode's: the list outlives the episode.
        let first = keys(&envs, 0);
        assert_eq!(first.len(), 3, "{first:?}");
        assert_eq!(first[1].horizon, first[0].horizon + 30);
        // Restored into fresh environments, the lists are the same.
        let mut again = VecEnv::new(set, &reward, 2).unwrap();
        for i in 0..2 {
            let saved = keys(&envs, i);
            let mut lists = again.memory_mut(i).visited_lists_mut();
            for k in saved {
                assert!(lists[0].insert(k));
            }
        }
        again.reset(&mut source).unwrap();
        assert_eq!(keys(&again, 0), first);
        assert_eq!(keys(&again, 1), keys(&envs, 1));
        // The binary reward carries nothing.
        let binary = binary();
        let plain = VecEnv::new(set, &binary, 1).unwrap();
        assert!(plain.env(0).memory().visited_lists().is_empty());
    }

    #[test]
    fn a_fixed_list_plays_each_episode_once_then_idles() {
        let (set, reward) = (world(), binary());
        let list = episodes(5, 3);
        let mut source = EpisodeList::new(&list, StepLimits::default());
        let mut envs = VecEnv::new(set, &reward, 2).unwrap();
        envs.reset(&mut source).unwrap();
        assert_eq!(envs.starts(), &[true, true]);
        assert_eq!((envs.episode(0), envs.episode(1)), (Some(0), Some(1)));
        let mut out = Transitions::default();
        let mut seen = Vec::new();
        let mut steps = 0;
        while envs.any_active() {
            // Done at once: every episode lasts one step.
            envs.step(&[Action::Done; 2], &mut source, &mut out)
                .unwrap();
            steps += 1;
            assert_eq!(out.rewards.len(), 2);
            for f in &out.finished {
                assert!(envs.starts()[f.slot], "a slot whose episode ended restarts");
                assert_eq!(f.result.length, 1);
                seen.push(f.episode);
            }
        }
        seen.sort_unstable();
        assert_eq!(seen, vec![0, 1, 2, 3, 4]);
        assert_eq!(steps, 3);
        // Idle slots ignore their actions and pay nothing.
        envs.step(&[Action::MoveAhead; 2], &mut source, &mut out)
            .unwrap();
        assert_eq!(out.rewards, vec![0.0, 0.0]);
        assert!(out.finished.is_empty());
    }

    #[test]
    fn the_sampler_never_runs_out_and_numbers_its_episodes() {
        let (set, reward) = (world(), binary());
        let targets = |room| TargetSet::Paper.targets(room);
        let mut sampler = TrainSampler::new(set.tasks(), &targets, 1).unwrap();
        let mut source = Sampled::new(&mut sampler, &targets, 4);
        let mut envs = VecEnv::new(set, &reward, 3).unwrap();
        envs.reset(&mut source).unwrap();
        let mut out = Transitions::default();
        let mut ended = 0;
        for step in 1..=8 {
            envs.step(&[Action::RotateLeft; 3], &mut source, &mut out)
                .unwrap();
            // The cap of 4 ends all three episodes every fourth step.
            assert_eq!(out.finished.len(), if step % 4 == 0 { 3 } else { 0 });
            assert_eq!(out.dones.iter().filter(|d| **d).count(), out.finished.len());
            ended += out.finished.len();
        }
        assert_eq!(ended, 6);
        assert!(envs.any_active());
        assert_eq!(envs.episode(2), Some(8));
    }

    #[test]
    fn bad_batches_are_errors() {
        let (set, reward) = (world(), binary());
        assert!(VecEnv::new(set, &reward, 0).is_err());
        let list = episodes(1, 3);
        let mut source = EpisodeList::new(&list, StepLimits::default());
        let mut envs = VecEnv::new(set, &reward, 2).unwrap();
        envs.reset(&mut source).unwrap();
        assert!(!envs.is_active(1));
        let err = envs
            .step(&[Action::Done], &mut source, &mut Transitions::default())
            .unwrap_err();
        assert!(
            err.to_string().contains("1 actions for 2 environments"),
            "{err}"
        );
    }
}

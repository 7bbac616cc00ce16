//! Policies: what chooses the actions of a [`VecEnv`]'s environments. Evaluation takes any
//! [`Policy`], so the baselines here and the trained networks (in `trainer`) are scored by the
//! same code.
//!
//! - [`RandomPolicy`]: uniform over the six actions, seeded: the floor of every table.
//! - [`OraclePolicy`]: follows a shortest path of the state graph to the nearest state where
//!   the target is visible, then calls Done: the ceiling (SR and SPL 100 % on any solvable
//!   episode set, which tests BFS, success and SPL together).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scene_core::{Action, NUM_ACTIONS};

use crate::Result;
use crate::env::NavEnv;
use crate::scenes::SceneSet;
use crate::vec_env::VecEnv;

/// Chooses one action per environment of a [`VecEnv`].
///
/// A recurrent policy keeps its own state between calls and resets it in the rows
/// [`VecEnv::starts`] marks.
pub trait Policy {
    /// Called once before the first [`Policy::act`] of a run over `num_envs` environments.
    ///
    /// # Errors
    /// When the policy cannot serve that many environments.
    fn begin(&mut self, num_envs: usize) -> Result<()> {
        let _ = num_envs;
        Ok(())
    }

    /// Writes an action for every slot of `envs` into `actions` (one per slot; the actions
    /// of idle slots are ignored).
    ///
    /// # Errors
    /// [`crate::Error::Policy`] when the policy fails (a network without an embedding for a
    /// target, say).
    fn act(&mut self, envs: &VecEnv<'_>, actions: &mut [Action]) -> Result<()>;
}

/// The policy names the command line accepts, with a line of help each.
pub const BASELINES: &[(&str, &str)] = &[
    ("random", "uniform over the six actions (seeded): the floor"),
    (
        "oracle",
        "a shortest path to the nearest state seeing the target, then Done: the ceiling",
    ),
];

/// Uniform random actions from a seeded stream.
#[derive(Debug, Clone)]
pub struct RandomPolicy {
    rng: ChaCha8Rng,
}

impl RandomPolicy {
    /// A random policy whose action stream is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        RandomPolicy {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Draws one action per entry of `actions`, in order: the stream [`Policy::act`] uses, for
    /// drivers that step environments without a [`VecEnv`] (the Python package).
    pub fn fill(&mut self, actions: &mut [Action]) {
        for a in actions.iter_mut() {
            *a = Action::ALL[self.rng.random_range(0..NUM_ACTIONS)];
        }
    }
}

impl Policy for RandomPolicy {
    fn act(&mut self, envs: &VecEnv<'_>, actions: &mut [Action]) -> Result<()> {
        debug_assert_eq!(actions.len(), envs.num_envs());
        self.fill(actions);
        Ok(())
    }
}

/// Follows a shortest path of the state graph to the episode's goal states, then calls Done.
///
/// Ties between equally short moves go to the first in [`Action::ALL`] order, so the oracle
/// is deterministic. Where no goal state is reachable it calls Done at once.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OraclePolicy;

impl OraclePolicy {
    /// The oracle's action in slot `i` of `envs`.
    pub fn action(envs: &VecEnv<'_>, i: usize) -> Action {
        Self::action_for(envs.scenes(), envs.env(i))
    }

    /// The oracle's action for `env`, an environment over `set` (for drivers that step
    /// environments without a [`VecEnv`]).
    pub fn action_for(set: &SceneSet, env: &NavEnv) -> Action {
        let graph = &set.tasks()[env.scene()].graph;
        let d = env.distances();
        let here = env.state();
        match d.actions(here) {
            None | Some(0) => Action::Done,
            Some(n) => Action::ALL
                .iter()
                .copied()
                .filter(|a| *a != Action::Done)
                .find(|a| d.actions(graph.next(here, *a)) == Some(n - 1))
                .unwrap_or(Action::Done),
        }
    }
}

impl Policy for OraclePolicy {
    fn act(&mut self, envs: &VecEnv<'_>, actions: &mut [Action]) -> Result<()> {
        for (i, a) in actions.iter_mut().enumerate() {
            *a = if envs.is_active(i) {
                OraclePolicy::action(envs, i)
            } else {
                Action::Done
            };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::StepLimits;
    use crate::eval::{PlayOptions, play};
    use crate::metrics::{PathMetric, Summary};
    use crate::testutil::{binary, episodes, world};
    use scene_core::Silent;

    fn opts(envs: usize) -> PlayOptions {
        PlayOptions {
            envs,
            limits: StepLimits::default(),
        }
    }

    #[test]
    fn the_oracle_succeeds_on_the_shortest_path() {
        let (set, reward) = (world(), binary());
        let list = episodes(40, 11);
        let results = play(&mut OraclePolicy, set, &reward, &list, &opts(8), &Silent).unwrap();
        assert_eq!(results.len(), 40);
        for r in &results {
            assert!(r.success, "{r:?}");
            assert_eq!(Some(r.length), r.optimal, "{r:?}");
        }
        let s = Summary::of(&results, PathMetric::Actions);
        approx::assert_relative_eq!(s.all.success, 1.0);
        approx::assert_relative_eq!(s.all.spl, 1.0);
        // A deterministic policy's results do not depend on the batch size.
        let one = play(&mut OraclePolicy, set, &reward, &list, &opts(1), &Silent).unwrap();
        assert_eq!(one, results);
    }

    #[test]
    fn the_random_policy_is_seeded_and_far_from_the_oracle() {
        let (set, reward) = (world(), binary());
        let list = episodes(40, 11);
        let run = |seed| {
            play(
                &mut RandomPolicy::new(seed),
                set,
                &reward,
                &list,
                &opts(8),
                &Silent,
            )
            .unwrap()
        };
        let a = run(5);
        assert_eq!(a, run(5));
        assert_ne!(a, run(6));
        let s = Summary::of(&a, PathMetric::Actions);
        assert!(s.all.success < 0.5, "{s:?}");
        assert!(s.all.spl <= s.all.success);
    }

    #[test]
    fn fill_draws_the_stream_act_draws_and_action_for_is_the_oracle() {
        let (set, reward) = (world(), binary());
        let list = episodes(6, 4);
        let mut source = crate::EpisodeList::new(&list, StepLimits::default());
        let mut envs = VecEnv::new(set, &reward, 3).unwrap();
        envs.reset(&mut source).unwrap();
        let (mut a, mut b) = (RandomPolicy::new(9), RandomPolicy::new(9));
        for _ in 0..20 {
            let mut x = [Action::Done; 3];
            let mut y = [Action::Done; 3];
            a.act(&envs, &mut x).unwrap();
            b.fill(&mut y);
            assert_eq!(x, y);
        }
        for i in 0..3 {
            assert_eq!(
                OraclePolicy::action(&envs, i),
                OraclePolicy::action_for(set, envs.env(i))
            );
            assert_eq!(
                envs.env(i).optimal(),
                envs.env(i).distances().episode_len(envs.env(i).state())
            );
        }
    }

    #[test]
    fn empty_sets_give_no_results() {
        let (set, reward) = (world(), binary());
        assert!(
            play(&mut OraclePolicy, set, &reward, &[], &opts(8), &Silent)
                .unwrap()
                .is_empty()
        );
    }
}

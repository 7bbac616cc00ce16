//! The [`Reward`] trait, the do-nothing reward, forwarding impls and the combinators.

use std::sync::Arc;

use crate::{RewardTerms, StepContext};

/// A reward function: an immutable, shareable spec plus an explicit per-episode memory.
///
/// The spec (`self`) holds the configuration and is shared by all workers; the memory holds
/// what the reward remembers of the episode so far (first-seen box areas, best distances,
/// parents already rewarded). The caller owns one memory per running episode, calls
/// [`Reward::reset`] before each episode and [`Reward::step`] after each action. A property
/// test can thus drive any sequence of steps through one reward, and a rollout can be
/// replayed from a cloned memory.
///
/// `step` is infallible and allocation-free for the rewards of this crate once the memory has
/// been through `reset` (see each memory's docs for its capacity).
pub trait Reward: Send + Sync {
    /// What the reward remembers within (and, for the `reference-code` mode, across)
    /// episodes.
    type Memory: Default + Clone + Send;

    /// The reward of one step; updates `memory`.
    fn step(&self, memory: &mut Self::Memory, ctx: &StepContext<'_>) -> RewardTerms;

    /// Prepares `memory` for a new episode. The default forgets everything; the
    /// `reference-code` mode keeps what the reference keeps across episodes.
    fn reset(&self, memory: &mut Self::Memory) {
        *memory = Default::default();
    }

    /// A memory ready for a first episode (`Default` followed by [`Reward::reset`]).
    fn new_memory(&self) -> Self::Memory {
        let mut m = Self::Memory::default();
        self.reset(&mut m);
        m
    }
}

/// The reward that pays nothing, ever.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoReward;

impl Reward for NoReward {
    type Memory = ();

    #[inline]
    fn step(&self, _memory: &mut (), _ctx: &StepContext<'_>) -> RewardTerms {
        RewardTerms::ZERO
    }
}

impl<R: Reward + ?Sized> Reward for &R {
    type Memory = R::Memory;

    #[inline]
    fn step(&self, memory: &mut R::Memory, ctx: &StepContext<'_>) -> RewardTerms {
        (**self).step(memory, ctx)
    }

    fn reset(&self, memory: &mut R::Memory) {
        (**self).reset(memory);
    }
}

impl<R: Reward + ?Sized> Reward for Box<R> {
    type Memory = R::Memory;

    #[inline]
    fn step(&self, memory: &mut R::Memory, ctx: &StepContext<'_>) -> RewardTerms {
        (**self).step(memory, ctx)
    }

    fn reset(&self, memory: &mut R::Memory) {
        (**self).reset(memory);
    }
}

impl<R: Reward + ?Sized> Reward for Arc<R> {
    type Memory = R::Memory;

    #[inline]
    fn step(&self, memory: &mut R::Memory, ctx: &StepContext<'_>) -> RewardTerms {
        (**self).step(memory, ctx)
    }

    fn reset(&self, memory: &mut R::Memory) {
        (**self).reset(memory);
    }
}

/// The sum of two rewards, term by term; each keeps its own memory.
///
/// Each variant of this crate includes the binary base reward (step penalty and success), so
/// when summing two of them, zero the base of one (`step_penalty = 0`, `success = 0`); a
/// partial reward whose `success` is zeroed keeps its scale `R_t` through its `r_t` option.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sum<A, B>(pub A, pub B);

impl<A: Reward, B: Reward> Reward for Sum<A, B> {
    type Memory = (A::Memory, B::Memory);

    #[inline]
    fn step(&self, memory: &mut Self::Memory, ctx: &StepContext<'_>) -> RewardTerms {
        self.0.step(&mut memory.0, ctx) + self.1.step(&mut memory.1, ctx)
    }

    fn reset(&self, memory: &mut Self::Memory) {
        self.0.reset(&mut memory.0);
        self.1.reset(&mut memory.1);
    }
}

/// A reward with every term multiplied by a constant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Scaled<R> {
    /// The factor.
    pub factor: f32,
    /// The scaled reward.
    pub inner: R,
}

impl<R> Scaled<R> {
    /// `inner` scaled by `factor`.
    pub fn new(factor: f32, inner: R) -> Self {
        Scaled { factor, inner }
    }
}

impl<R: Reward> Reward for Scaled<R> {
    type Memory = R::Memory;

    #[inline]
    fn step(&self, memory: &mut R::Memory, ctx: &StepContext<'_>) -> RewardTerms {
        self.inner.step(memory, ctx).scaled(self.factor)
    }

    fn reset(&self, memory: &mut R::Memory) {
        self.inner.reset(memory);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Binary, BinaryConfig};
    use approx::assert_relative_eq;
    use scene_core::{Action, ObjectType, RoomType};

    /// Pays 1 per step and counts steps in its memory; reset keeps the count (to check that
    /// forwarding impls forward `reset`).
    struct Counter;
    impl Reward for Counter {
        type Memory = u32;
        fn step(&self, memory: &mut u32, _ctx: &StepContext<'_>) -> RewardTerms {
            *memory += 1;
            RewardTerms {
                shaping: *memory as f32,
                ..RewardTerms::ZERO
            }
        }
        fn reset(&self, memory: &mut u32) {
            *memory += 100;
        }
    }

    fn ctx(action: Action) -> StepContext<'static> {
        StepContext::new(action, ObjectType::Apple, RoomType::Kitchen, &[])
    }

    fn run<R: Reward>(r: R) -> (f32, R::Memory) {
        let mut m = r.new_memory();
        let a = r.step(&mut m, &ctx(Action::MoveAhead)).total();
        (a, m)
    }

    #[test]
    fn null_reward_pays_nothing() {
        let mut m = ();
        let t = NoReward.step(&mut m, &ctx(Action::Done).with_success(true));
        assert_relative_eq!(t.total(), 0.0);
    }

    #[test]
    fn forwarding_impls_forward_step_and_reset() {
        assert_eq!(run(Counter), (101.0, 101));
        assert_eq!(run(&Counter), (101.0, 101));
        assert_eq!(run(Box::new(Counter)), (101.0, 101));
        assert_eq!(run(Arc::new(Counter)), (101.0, 101));
        let boxed: Box<dyn Reward<Memory = u32>> = Box::new(Counter);
        assert_eq!(run(boxed), (101.0, 101));
    }

    #[test]
    fn sum_and_scale() {
        let bin = Binary::new(BinaryConfig::default()).unwrap();
        let r = Sum(Scaled::new(2.0, bin), Counter);
        let mut m = r.new_memory();
        assert_eq!(m.1, 100);
        let t = r.step(&mut m, &ctx(Action::MoveAhead));
        assert_relative_eq!(t.step_penalty, -0.02);
        assert_relative_eq!(t.shaping, 101.0);
        let t = r.step(&mut m, &ctx(Action::Done).with_success(true));
        assert_relative_eq!(t.success, 10.0);
        assert_relative_eq!(t.total(), 10.0 + 102.0);
    }
}

//! `parent` (r_base): MJOLNIR's partial reward `R_p = R_t · Pr(t | p) · k` for seeing a parent
//! of the target, once per parent instance per episode.

use serde::{Deserialize, Serialize};

use crate::error::finite;
use crate::{
    Aggregate, BinaryConfig, Error, Measure, PartialConfig, PartialReward, PartialSettings, Payout,
    PenaltyMode, Result, SightingRule,
};

/// Configuration of [`ParentReward`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParentConfig {
    /// Step penalty (−0.01).
    pub step_penalty: f32,
    /// Success reward (5); also `R_t` unless [`Self::r_t`] is set.
    pub success: f32,
    /// `R_t` of the partial reward `R_t · Pr · k'`, when it must differ from `success` (unset:
    /// `success`). Set it with `success = 0` and `step_penalty = 0` to add this reward to
    /// another in a [`crate::Sum`] without paying the base reward twice.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r_t: Option<f32>,
    /// The constant `k` (0.1), so a parent with Pr = 1 pays 0.5.
    pub k: f32,
    /// Pay only parents whose mean box depth is at most this many metres: the paper describes
    /// MJOLNIR's reward with a 1 m threshold. Off by default because MJOLNIR's code has none
    /// (visibility, about 1.5 m, is its only gate; docs/PROTOCOL.md §2.2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_distance: Option<f32>,
    /// Which sightings count (`visible`: MJOLNIR rewards visible parents).
    pub sighting: SightingRule,
    /// How several newly seen parents in one step combine (`sum`: each pays; MJOLNIR pays
    /// only the most probable one per step, `max`).
    pub aggregate: Aggregate,
    /// Whether the partial reward replaces the step penalty (`add`).
    pub penalty: PenaltyMode,
}

impl Default for ParentConfig {
    fn default() -> Self {
        let base = BinaryConfig::default();
        ParentConfig {
            step_penalty: base.step_penalty,
            success: base.success,
            r_t: None,
            k: 0.1,
            max_distance: None,
            sighting: SightingRule::Visible,
            aggregate: Aggregate::Sum,
            penalty: PenaltyMode::Add,
        }
    }
}

impl ParentConfig {
    /// `R_t`: [`Self::r_t`] if set, else `success`.
    #[inline]
    pub fn target_reward(&self) -> f32 {
        self.settings().target_reward()
    }

    /// The base reward.
    #[inline]
    pub fn base(&self) -> BinaryConfig {
        self.settings().base
    }

    /// Checks the values.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a non-finite value, a negative `k` or a non-positive
    /// `max_distance`.
    pub fn validate(&self) -> Result<()> {
        self.validate_all()
    }
}

impl PartialConfig for ParentConfig {
    fn settings(&self) -> PartialSettings {
        PartialSettings {
            base: BinaryConfig {
                step_penalty: self.step_penalty,
                success: self.success,
            },
            r_t: self.r_t,
            k: self.k,
            measure: Measure::Constant,
            // Distance-free: `new-best` and `first-sight` are the same, paying once.
            payout: Payout::FirstSight,
            aggregate: self.aggregate,
            sighting: self.sighting,
            max_distance: self.max_distance,
            // The target itself earns no partial reward under r_base.
            target: false,
            parents: true,
            penalty: self.penalty,
        }
    }

    fn validate_own(&self) -> Result<()> {
        if let Some(d) = self.max_distance {
            finite("max_distance", d)?;
            if d <= 0.0 {
                return Err(Error::config(
                    "max_distance",
                    format!("must be > 0, got {d}"),
                ));
            }
        }
        Ok(())
    }
}

/// r_base: for each parent instance of the target seen in an episode, once,
/// `R_t · Pr(t | p) · k`, on top of the binary reward.
///
/// ```
/// use std::sync::Arc;
/// use reward_shaping::{ParentConfig, ParentReward, RelationPrior, Reward, Sighting, StepContext};
/// use scene_core::{Action, ObjectType::*, RoomType::Kitchen};
/// let prior = Arc::new(RelationPrior::from_entries([(Kitchen, Toaster, CounterTop, 0.9)])?);
/// let r = ParentReward::new(ParentConfig::default(), prior)?;
/// let mut m = r.new_memory();
/// let seen = [Sighting { object: 3, object_type: CounterTop, visible: true, box_area: 0.3, mean_box_depth: 1.2 }];
/// let ctx = StepContext::new(Action::MoveAhead, Toaster, Kitchen, &seen);
/// assert!((r.step(&mut m, &ctx).partial_parents - 0.45).abs() < 1e-6);
/// assert!(r.step(&mut m, &ctx).partial_parents.abs() < 1e-6, "once per instance");
/// # Ok::<(), reward_shaping::Error>(())
/// ```
pub type ParentReward = PartialReward<ParentConfig>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Reward;
    use crate::partial::test_util::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use scene_core::Action;
    use scene_core::ObjectType::*;

    fn reward(cfg: ParentConfig) -> ParentReward {
        ParentReward::new(cfg, kitchen_prior()).unwrap()
    }

    #[test]
    fn pays_r_t_pr_k_once_per_visible_parent_instance() {
        let r = reward(ParentConfig::default());
        let mut m = r.new_memory();
        let seen = [
            see(1, CounterTop, true, 0.3, 2.0),
            see(2, CounterTop, true, 0.1, 3.0),
            see(3, DiningTable, false, 0.2, 4.0),
            see(4, Toaster, true, 0.01, 2.0),
        ];
        let t = r.step(&mut m, &toaster_step(&seen));
        // Two visible counter tops at 5 · 0.9 · 0.1 each; the dining table is not visible and
        // the target earns nothing under r_base.
        assert_relative_eq!(t.partial_parents, 0.9);
        assert_relative_eq!(t.partial_target, 0.0);
        assert_relative_eq!(t.step_penalty, -0.01);
        assert_relative_eq!(t.total(), 0.89);
        let seen2 = [
            see(3, DiningTable, true, 0.2, 4.0),
            see(1, CounterTop, true, 0.3, 1.0),
        ];
        let t = r.step(&mut m, &toaster_step(&seen2));
        assert_relative_eq!(t.partial_parents, 0.05);
        r.reset(&mut m);
        let t = r.step(&mut m, &toaster_step(&seen2));
        assert_relative_eq!(t.partial_parents, 0.5);
    }

    #[test]
    fn distance_threshold_and_replace() {
        let r = reward(ParentConfig {
            max_distance: Some(1.0),
            penalty: PenaltyMode::Replace,
            ..ParentConfig::default()
        });
        let mut m = r.new_memory();
        let far = [see(1, CounterTop, true, 0.3, 1.4)];
        let t = r.step(&mut m, &toaster_step(&far));
        assert_relative_eq!(t.total(), -0.01);
        // An unknown depth is not within the threshold.
        let unknown = [see(1, CounterTop, true, 0.3, 0.0)];
        assert_relative_eq!(r.step(&mut m, &toaster_step(&unknown)).total(), -0.01);
        let near = [see(1, CounterTop, true, 0.3, 0.9)];
        let t = r.step(&mut m, &toaster_step(&near));
        assert_relative_eq!(t.total(), 0.45);
        assert_relative_eq!(t.step_penalty, 0.0);
        assert!(
            ParentReward::new(
                ParentConfig {
                    max_distance: Some(0.0),
                    ..ParentConfig::default()
                },
                kitchen_prior()
            )
            .is_err()
        );
    }

    #[test]
    fn success_pays_five_and_no_partial_on_done() {
        let r = reward(ParentConfig::default());
        let mut m = r.new_memory();
        let seen = [see(1, CounterTop, true, 0.3, 1.0)];
        let mut ctx = toaster_step(&seen).with_success(true);
        ctx.action = Action::Done;
        let t = r.step(&mut m, &ctx);
        assert_relative_eq!(t.total(), 5.0);
    }

    proptest! {
        #[test]
        fn parent_pays_each_instance_at_most_once(episode in arb_episode(), max in any::<bool>()) {
            let r = reward(ParentConfig {
                aggregate: if max { Aggregate::Max } else { Aggregate::Sum },
                ..ParentConfig::default()
            });
            let mut m = r.new_memory();
            let mut total = 0.0f32;
            let mut paid_first_step = None;
            for frame in &episode {
                let t = r.step(&mut m, &toaster_step(frame));
                prop_assert!(t.total().is_finite());
                // Bounded by what the frame's visible parents can pay at most.
                let cap: f32 = frame.iter().filter(|s| s.visible && s.object_type != Toaster)
                    .map(|s| 0.5 * weight_of(s.object)).sum();
                prop_assert!(t.partial_parents <= cap + 1e-6);
                prop_assert!(t.partial_parents >= 0.0);
                paid_first_step.get_or_insert(t.partial_parents);
                total += t.partial_parents;
            }
            // Never more than once per instance: at most 0.5 · Pr per distinct instance, even
            // when the episode is replayed without a reset.
            let mut objects: Vec<u32> = episode.iter().flatten()
                .filter(|s| s.visible).map(|s| s.object).collect();
            objects.sort_unstable();
            objects.dedup();
            let cap: f32 = objects.iter().filter(|o| TYPES[**o as usize % 6] != Toaster)
                .map(|o| 0.5 * weight_of(*o)).sum();
            prop_assert!(total <= cap + 1e-5);
            if !max {
                // With sum, every visible parent is paid exactly once.
                prop_assert!((total - cap).abs() < 1e-5);
            }
            for frame in &episode {
                total += r.step(&mut m, &toaster_step(frame)).partial_parents;
            }
            prop_assert!(total <= cap + 1e-5);
            r.reset(&mut m);
            let first = r.step(&mut m, &toaster_step(&episode[0])).partial_parents;
            prop_assert!((first - paid_first_step.unwrap_or(0.0)).abs() < 1e-6);
        }
    }
}

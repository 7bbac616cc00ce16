//! `area` (r_area): the partial reward `R_t · Pr(t | p) · k'` with
//! `k' = k · (1 − sqrt(A1 / A2))`, `A1` the object's box area at its first sighting in the
//! episode and `A2` the current one, for the target (Pr = 1) and its parents.

use serde::{Deserialize, Serialize};

use crate::{
    Aggregate, BinaryConfig, Error, Measure, PartialConfig, PartialReward, PartialSettings, Payout,
    PenaltyMode, Result, SightingRule,
};

/// `k' / k = clamp(1 − sqrt(A1 / A2), 0, 1)`: 0 at first sight, approaching 1 as the box grows.
///
/// ```
/// assert!((reward_shaping::area_factor(0.04, 0.09) - 1.0 / 3.0).abs() < 1e-6);
/// ```
#[inline]
pub fn area_factor(first: f32, current: f32) -> f32 {
    Measure::Area.factor(current, first)
}

/// Configuration of [`AreaReward`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AreaConfig {
    /// Step penalty (−0.01).
    pub step_penalty: f32,
    /// Success reward (5); also `R_t` unless [`Self::r_t`] is set.
    pub success: f32,
    /// `R_t` of the partial reward `R_t · Pr · k'`, when it must differ from `success` (unset:
    /// `success`). Set it with `success = 0` and `step_penalty = 0` to add this reward to
    /// another in a [`crate::Sum`] without paying the base reward twice.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r_t: Option<f32>,
    /// Scale `k` (0.1).
    pub k: f32,
    /// Payout rule (`new-best`, the reference code's); `first-sight` is rejected because the
    /// value at first sight is always 0.
    pub payout: Payout,
    /// How several objects in one step combine (`sum`).
    pub aggregate: Aggregate,
    /// Which sightings count (`in-frame`; `A1` is taken at the first sighting that counts).
    pub sighting: SightingRule,
    /// Pay for the target itself (true, as in the paper).
    pub target: bool,
    /// Pay for the target's parents (true).
    pub parents: bool,
    /// Whether the partial reward replaces the step penalty (`add`).
    pub penalty: PenaltyMode,
}

impl Default for AreaConfig {
    fn default() -> Self {
        let base = BinaryConfig::default();
        AreaConfig {
            step_penalty: base.step_penalty,
            success: base.success,
            r_t: None,
            k: 0.1,
            payout: Payout::NewBest,
            aggregate: Aggregate::Sum,
            sighting: SightingRule::InFrame,
            target: true,
            parents: true,
            penalty: PenaltyMode::Add,
        }
    }
}

impl AreaConfig {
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
    /// [`Error::InvalidConfig`] for a non-finite value, a negative `k`, or the `first-sight`
    /// payout (which would never pay).
    pub fn validate(&self) -> Result<()> {
        self.validate_all()
    }
}

impl PartialConfig for AreaConfig {
    fn settings(&self) -> PartialSettings {
        PartialSettings {
            base: BinaryConfig {
                step_penalty: self.step_penalty,
                success: self.success,
            },
            r_t: self.r_t,
            k: self.k,
            measure: Measure::Area,
            payout: self.payout,
            aggregate: self.aggregate,
            sighting: self.sighting,
            max_distance: None,
            target: self.target,
            parents: self.parents,
            penalty: self.penalty,
        }
    }

    fn validate_own(&self) -> Result<()> {
        if self.payout == Payout::FirstSight {
            return Err(Error::config(
                "payout",
                "`first-sight` never pays for `area`: k·(1 − sqrt(A1/A1)) = 0",
            ));
        }
        Ok(())
    }
}

/// r_area: `R_t · Pr · k · (1 − sqrt(A1/A2))` for the target and its parents, paid by the
/// configured [`Payout`] rule, on top of the binary reward.
///
/// ```
/// use std::sync::Arc;
/// use reward_shaping::{AreaConfig, AreaReward, RelationPrior, Reward, Sighting, StepContext};
/// use scene_core::{Action, ObjectType::*, RoomType::Kitchen};
/// let r = AreaReward::new(AreaConfig::default(), Arc::new(RelationPrior::empty()))?;
/// let mut m = r.new_memory();
/// let mut seen = [Sighting { object: 0, object_type: Toaster, visible: false, box_area: 0.04, mean_box_depth: 3.0 }];
/// let t = r.step(&mut m, &StepContext::new(Action::MoveAhead, Toaster, Kitchen, &seen));
/// assert!(t.partial_target.abs() < 1e-6, "nothing at first sight");
/// seen[0].box_area = 0.09;
/// let t = r.step(&mut m, &StepContext::new(Action::MoveAhead, Toaster, Kitchen, &seen));
/// assert!((t.partial_target - 0.5 / 3.0).abs() < 1e-6);
/// # Ok::<(), reward_shaping::Error>(())
/// ```
pub type AreaReward = PartialReward<AreaConfig>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partial::test_util::*;
    use crate::{Reward, RewardTerms};
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use scene_core::ObjectType::*;

    fn reward(payout: Payout) -> AreaReward {
        AreaReward::new(
            AreaConfig {
                payout,
                ..AreaConfig::default()
            },
            kitchen_prior(),
        )
        .unwrap()
    }

    fn walk(payout: Payout, areas: &[f32]) -> Vec<f32> {
        let r = reward(payout);
        let mut m = r.new_memory();
        areas
            .iter()
            .map(|a| {
                let seen = [see(1, CounterTop, true, *a, 2.0)];
                r.step(&mut m, &toaster_step(&seen)).partial_parents
            })
            .collect()
    }

    #[test]
    fn payout_rules_on_a_scripted_approach() {
        // A counter top (Pr 0.9, cap 0.45) first seen at 0.04, then 0.09, 0.0625, 0.16:
        // factors 0, 1/3, 0.2, 0.5.
        let areas = [0.04, 0.09, 0.0625, 0.16];
        let expect = |got: Vec<f32>, want: [f32; 4]| {
            for (g, w) in got.iter().zip(want) {
                assert_relative_eq!(*g, w, epsilon = 1e-6);
            }
        };
        expect(walk(Payout::NewBest, &areas), [0.0, 0.15, 0.0, 0.225]);
        expect(walk(Payout::Increment, &areas), [0.0, 0.15, 0.0, 0.075]);
        expect(walk(Payout::EveryStep, &areas), [0.0, 0.15, 0.09, 0.225]);
        assert!(
            AreaReward::new(
                AreaConfig {
                    payout: Payout::FirstSight,
                    ..AreaConfig::default()
                },
                kitchen_prior()
            )
            .is_err()
        );
    }

    #[test]
    fn first_area_is_per_episode_and_per_instance() {
        let r = reward(Payout::NewBest);
        let mut m = r.new_memory();
        let a = [see(0, Toaster, false, 0.01, 3.0)];
        let b = [
            see(0, Toaster, false, 0.04, 2.0),
            see(5, CounterTop, true, 0.3, 2.0),
        ];
        assert_relative_eq!(r.step(&mut m, &toaster_step(&a)).partial(), 0.0);
        let t = r.step(&mut m, &toaster_step(&b));
        assert_relative_eq!(t.partial_target, 0.25, epsilon = 1e-6);
        assert_relative_eq!(t.partial_parents, 0.0);
        r.reset(&mut m);
        assert_relative_eq!(r.step(&mut m, &toaster_step(&b)).partial(), 0.0);
    }

    fn payout() -> impl Strategy<Value = Payout> {
        prop_oneof![
            Just(Payout::NewBest),
            Just(Payout::Increment),
            Just(Payout::EveryStep)
        ]
    }

    proptest! {
        #[test]
        fn area_is_zero_at_first_sight_finite_and_bounded(episode in arb_episode(), payout in payout()) {
            let r = reward(payout);
            let mut m = r.new_memory();
            let mut seen_before = [false; 12];
            for frame in &episode {
                let t = r.step(&mut m, &toaster_step(frame));
                prop_assert!(t.total().is_finite());
                let cap: f32 = frame.iter().map(|s| 0.5 * weight_of(s.object)).sum();
                prop_assert!(t.partial() >= 0.0 && t.partial() <= cap + 1e-5);
                if frame.iter().all(|s| !seen_before[s.object as usize]) {
                    prop_assert!(t.partial().abs() < 1e-6, "only first sightings pay 0");
                }
                for s in frame {
                    seen_before[s.object as usize] = true;
                }
            }
        }

        #[test]
        fn area_is_non_decreasing_in_a2(a1 in 0.001f32..1.0, x in 0.001f32..1.0, y in 0.001f32..1.0) {
            let (small, large) = if x <= y { (x, y) } else { (y, x) };
            let pay = |a2: f32| {
                let r = reward(Payout::NewBest);
                let mut m = r.new_memory();
                let first = [see(0, Toaster, true, a1, 3.0)];
                prop_assert!(r.step(&mut m, &toaster_step(&first)).partial().abs() < 1e-7);
                let now = [see(0, Toaster, true, a2, 3.0)];
                Ok(r.step(&mut m, &toaster_step(&now)).partial_target)
            };
            prop_assert!(pay(large)? >= pay(small)? - 1e-6);
            prop_assert!(area_factor(a1, large) >= area_factor(a1, small));
        }

        #[test]
        fn area_increment_total_never_exceeds_its_cap(
            areas in proptest::collection::vec(0.001f32..1.0, 1..40),
        ) {
            let r = reward(Payout::Increment);
            let mut m = r.new_memory();
            let mut total = 0.0f32;
            for a in &areas {
                let seen = [see(1, CounterTop, true, *a, 2.0)];
                total += r.step(&mut m, &toaster_step(&seen)).partial_parents;
            }
            let best = areas.iter().copied().fold(0.0, f32::max);
            prop_assert!((total - 0.45 * area_factor(areas[0], best)).abs() < 1e-5);
            prop_assert!(total <= 0.45 + 1e-6);
        }

        #[test]
        fn area_reset_restores_first_step_behaviour(
            episode in arb_episode(),
            before in arb_episode(),
            payout in payout(),
        ) {
            // After any other episode and a reset, an episode pays exactly what it pays with a
            // fresh memory, step by step (so first-seen areas were forgotten).
            let r = reward(payout);
            let mut fresh = r.new_memory();
            let want: Vec<RewardTerms> = episode.iter().map(|f| r.step(&mut fresh, &toaster_step(f))).collect();
            let mut m = r.new_memory();
            for frame in before.iter().chain(&episode) {
                r.step(&mut m, &toaster_step(frame));
            }
            r.reset(&mut m);
            prop_assert!(r.step(&mut m, &toaster_step(&episode[0])).partial().abs() < 1e-7);
            r.reset(&mut m);
            for (frame, w) in episode.iter().zip(&want) {
                prop_assert_eq!(&r.step(&mut m, &toaster_step(frame)), w);
            }
        }

        #[test]
        fn area_increment_never_pays_more_than_the_caps_of_the_objects_seen(episode in arb_episode()) {
            let r = reward(Payout::Increment);
            let mut m = r.new_memory();
            let total: f32 = episode.iter().map(|f| r.step(&mut m, &toaster_step(f)).partial()).sum();
            let mut objects: Vec<u32> = episode.iter().flatten().map(|s| s.object).collect();
            objects.sort_unstable();
            objects.dedup();
            let caps: f32 = objects.iter().map(|o| 0.5 * weight_of(*o)).sum();
            prop_assert!(total <= caps + 1e-4, "{} > {}", total, caps);
        }
    }
}

//! `depth` (r_depth): the partial reward `R_t · Pr(t | p) · k'(d)` with
//! `k'(d) = k · (m·d + c)` clamped to `[0, k]`, `d` the mean depth inside the object's box, for
//! the target (Pr = 1) and its parents.

use serde::{Deserialize, Serialize};

use crate::error::finite;
use crate::{
    Aggregate, BinaryConfig, Error, Measure, PartialConfig, PartialReward, PartialSettings, Payout,
    PenaltyMode, Result, SightingRule,
};

/// `k'(d) / k = clamp(m·d + c, 0, 1)`: 1 at `d ≤ (1 − c)/m`, falling linearly to 0 at
/// `d = −c/m` (6.67 m with the paper's `m = −0.15`, `c = 1`).
///
/// ```
/// assert!((reward_shaping::depth_factor(2.0, -0.15, 1.0) - 0.7).abs() < 1e-6);
/// ```
#[inline]
pub fn depth_factor(d: f32, m: f32, c: f32) -> f32 {
    (m * d + c).clamp(0.0, 1.0)
}

/// Configuration of [`DepthReward`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthConfig {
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
    /// Slope `m` per metre (−0.15); must not be positive.
    pub m: f32,
    /// Intercept `c` (1).
    pub c: f32,
    /// Payout rule (`new-best`, the reference code's).
    pub payout: Payout,
    /// How several objects in one step combine (`sum`).
    pub aggregate: Aggregate,
    /// Which sightings count (`in-frame`: a distance-based reward must see objects beyond the
    /// 1.5 m of AI2-THOR's visibility).
    pub sighting: SightingRule,
    /// Pay for the target itself (true, as in the paper).
    pub target: bool,
    /// Pay for the target's parents (true).
    pub parents: bool,
    /// Whether the partial reward replaces the step penalty (`add`).
    pub penalty: PenaltyMode,
}

impl Default for DepthConfig {
    fn default() -> Self {
        let base = BinaryConfig::default();
        DepthConfig {
            step_penalty: base.step_penalty,
            success: base.success,
            r_t: None,
            k: 0.1,
            m: -0.15,
            c: 1.0,
            payout: Payout::NewBest,
            aggregate: Aggregate::Sum,
            sighting: SightingRule::InFrame,
            target: true,
            parents: true,
            penalty: PenaltyMode::Add,
        }
    }
}

impl DepthConfig {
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
    /// [`Error::InvalidConfig`] for a non-finite value, a negative `k` or a positive `m` (the
    /// reward must not grow with distance).
    pub fn validate(&self) -> Result<()> {
        self.validate_all()
    }
}

impl PartialConfig for DepthConfig {
    fn settings(&self) -> PartialSettings {
        PartialSettings {
            base: BinaryConfig {
                step_penalty: self.step_penalty,
                success: self.success,
            },
            r_t: self.r_t,
            k: self.k,
            measure: Measure::Depth {
                m: self.m,
                c: self.c,
            },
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
        finite("m", self.m)?;
        finite("c", self.c)?;
        if self.m > 0.0 {
            return Err(Error::config(
                "m",
                format!(
                    "must be <= 0 so the reward does not grow with distance, got {}",
                    self.m
                ),
            ));
        }
        Ok(())
    }
}

/// r_depth: `R_t · Pr · k · clamp(m·d + c, 0, 1)` for the target and its parents, paid by the
/// configured [`Payout`] rule, on top of the binary reward.
///
/// ```
/// use std::sync::Arc;
/// use reward_shaping::{DepthConfig, DepthReward, RelationPrior, Reward, Sighting, StepContext};
/// use scene_core::{Action, ObjectType::*, RoomType::Kitchen};
/// let r = DepthReward::new(DepthConfig::default(), Arc::new(RelationPrior::empty()))?;
/// let mut m = r.new_memory();
/// let seen = [Sighting { object: 0, object_type: Toaster, visible: false, box_area: 0.01, mean_box_depth: 2.0 }];
/// let t = r.step(&mut m, &StepContext::new(Action::MoveAhead, Toaster, Kitchen, &seen));
/// assert!((t.partial_target - 5.0 * 0.1 * 0.7).abs() < 1e-6);
/// # Ok::<(), reward_shaping::Error>(())
/// ```
pub type DepthReward = PartialReward<DepthConfig>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partial::test_util::*;
    use crate::{Reward, RewardTerms};
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use scene_core::ObjectType::*;

    fn reward(payout: Payout) -> DepthReward {
        DepthReward::new(
            DepthConfig {
                payout,
                ..DepthConfig::default()
            },
            kitchen_prior(),
        )
        .unwrap()
    }

    /// The target's partial terms over a walk at depths `ds`.
    fn walk(payout: Payout, ds: &[f32]) -> Vec<f32> {
        let r = reward(payout);
        let mut m = r.new_memory();
        ds.iter()
            .map(|d| {
                let seen = [see(0, Toaster, false, 0.01, *d)];
                r.step(&mut m, &toaster_step(&seen)).partial_target
            })
            .collect()
    }

    #[test]
    fn factor_by_hand() {
        assert_relative_eq!(depth_factor(0.0, -0.15, 1.0), 1.0);
        assert_relative_eq!(depth_factor(1.0, -0.15, 1.0), 0.85);
        assert_relative_eq!(depth_factor(6.0, -0.15, 1.0), 0.1, epsilon = 1e-6);
        assert_relative_eq!(depth_factor(7.0, -0.15, 1.0), 0.0);
        assert_relative_eq!(depth_factor(-1.0, -0.15, 1.0), 1.0);
    }

    #[test]
    fn payout_rules_on_a_scripted_walk() {
        // Target at 3 m, 2 m, 2.5 m, 1 m: values 0.5 · (0.55, 0.7, 0.625, 0.85).
        let ds = [3.0, 2.0, 2.5, 1.0];
        let expect = |got: Vec<f32>, want: [f32; 4]| {
            for (g, w) in got.iter().zip(want) {
                assert_relative_eq!(*g, w, epsilon = 1e-6);
            }
        };
        expect(walk(Payout::NewBest, &ds), [0.275, 0.35, 0.0, 0.425]);
        expect(walk(Payout::Increment, &ds), [0.275, 0.075, 0.0, 0.075]);
        expect(walk(Payout::FirstSight, &ds), [0.275, 0.0, 0.0, 0.0]);
        expect(walk(Payout::EveryStep, &ds), [0.275, 0.35, 0.3125, 0.425]);
    }

    #[test]
    fn unknown_depths_pay_nothing() {
        // Perception reports a box depth of 0 when noise left no valid pixel in the box: that
        // is no measurement, not the nearest possible object.
        for payout in [Payout::NewBest, Payout::EveryStep] {
            assert_eq!(walk(payout, &[0.0, f32::NAN, -1.0]), [0.0, 0.0, 0.0]);
            // A later real measurement is the object's first.
            assert_relative_eq!(walk(payout, &[0.0, 2.0])[1], 0.35, epsilon = 1e-6);
        }
    }

    #[test]
    fn r_t_decouples_the_partial_scale_from_the_success_reward() {
        let r = DepthReward::new(
            DepthConfig {
                step_penalty: 0.0,
                success: 0.0,
                r_t: Some(5.0),
                ..DepthConfig::default()
            },
            kitchen_prior(),
        )
        .unwrap();
        let mut m = r.new_memory();
        let seen = [see(0, Toaster, false, 0.01, 2.0)];
        let t = r.step(&mut m, &toaster_step(&seen));
        assert_relative_eq!(t.partial_target, 0.35, epsilon = 1e-6);
        assert_relative_eq!(t.step_penalty, 0.0);
        let mut done = toaster_step(&seen).with_success(true);
        done.action = scene_core::Action::Done;
        assert_relative_eq!(r.step(&mut m, &done).total(), 0.0);
        assert!(
            DepthReward::new(
                DepthConfig {
                    r_t: Some(f32::NAN),
                    ..DepthConfig::default()
                },
                kitchen_prior()
            )
            .is_err()
        );
    }

    #[test]
    fn a_group_target_pays_for_instances_of_any_of_its_types() {
        use crate::{RelationPrior, Sighting, StepContext};
        use scene_core::RoomType::Bedroom;
        use scene_core::{Action, Target, TargetGroup};
        let lamp = Target::Group(TargetGroup::Lamp);
        let prior = RelationPrior::from_entries([(Bedroom, lamp, Desk, 0.8)]).unwrap();
        let r = DepthReward::new(DepthConfig::default(), std::sync::Arc::new(prior)).unwrap();
        let mut m = r.new_memory();
        fn step(seen: &[Sighting]) -> StepContext<'_> {
            StepContext::new(Action::MoveAhead, TargetGroup::Lamp, Bedroom, seen)
        }
        // A floor lamp at 2 m is the target: 0.5 · 0.7; the floor is nothing.
        let seen = [
            see(1, Floor, true, 0.5, 1.0),
            see(4, FloorLamp, false, 0.05, 2.0),
        ];
        let t = r.step(&mut m, &step(&seen));
        assert_relative_eq!(t.partial_target, 0.35, epsilon = 1e-6);
        assert_relative_eq!(t.partial_parents, 0.0);
        // A desk lamp at 1 m is another instance of the target, its desk (Pr 0.8) a parent.
        let seen = [
            see(2, Desk, false, 0.2, 3.0),
            see(5, DeskLamp, true, 0.05, 1.0),
        ];
        let t = r.step(&mut m, &step(&seen));
        assert_relative_eq!(t.partial_target, 0.5 * 0.85, epsilon = 1e-6);
        assert_relative_eq!(t.partial_parents, 0.5 * 0.8 * 0.55, epsilon = 1e-6);
        // A single-type target does not count the other member's instances.
        let mut m = r.new_memory();
        let seen = [see(4, FloorLamp, false, 0.05, 2.0)];
        let ctx = StepContext::new(Action::MoveAhead, DeskLamp, Bedroom, &seen);
        assert_relative_eq!(r.step(&mut m, &ctx).partial_target, 0.0);
    }

    #[test]
    fn parents_are_weighted_by_pr() {
        let r = reward(Payout::NewBest);
        let mut m = r.new_memory();
        // CounterTop (0.9) at 2 m, DiningTable (0.1) at 0.5 m, Apple is no parent.
        let seen = [
            see(1, CounterTop, false, 0.2, 2.0),
            see(2, DiningTable, true, 0.2, 0.5),
            see(3, Apple, true, 0.01, 0.5),
        ];
        let t = r.step(&mut m, &toaster_step(&seen));
        let want = 0.5 * 0.9 * 0.7 + 0.5 * 0.1 * (1.0 - 0.075);
        assert_relative_eq!(t.partial_parents, want, epsilon = 1e-6);
        assert_relative_eq!(t.total(), want - 0.01, epsilon = 1e-6);
        assert!(
            DepthReward::new(
                DepthConfig {
                    m: 0.1,
                    ..DepthConfig::default()
                },
                kitchen_prior()
            )
            .is_err()
        );
    }

    fn payout() -> impl Strategy<Value = Payout> {
        prop_oneof![
            Just(Payout::NewBest),
            Just(Payout::Increment),
            Just(Payout::FirstSight),
            Just(Payout::EveryStep),
        ]
    }

    proptest! {
        #[test]
        fn depth_is_finite_bounded_and_non_increasing_in_d(
            episode in arb_episode(),
            payout in payout(),
            d1 in 0.001f32..10.0,
            d2 in 0.001f32..10.0,
        ) {
            let r = reward(payout);
            let mut m = r.new_memory();
            let mut per_object = [0.0f32; 12];
            for frame in &episode {
                let t = r.step(&mut m, &toaster_step(frame));
                prop_assert!(t.total().is_finite());
                let cap: f32 = frame.iter().map(|s| 0.5 * weight_of(s.object)).sum();
                prop_assert!(t.partial() >= 0.0 && t.partial() <= cap + 1e-5);
                for s in frame {
                    // Attribute payments in single-object frames only.
                    if frame.len() == 1 {
                        per_object[s.object as usize] += t.partial();
                    }
                }
            }
            if payout == Payout::Increment {
                for (o, paid) in per_object.iter().enumerate() {
                    prop_assert!(*paid <= 0.5 * weight_of(o as u32) + 1e-5);
                }
            }
            // Over the whole episode, increment pays each object at most its cap, so the
            // total is at most the caps of the distinct objects seen; first-sight too.
            if matches!(payout, Payout::Increment | Payout::FirstSight) {
                let mut m = r.new_memory();
                let total: f32 = episode.iter().map(|f| r.step(&mut m, &toaster_step(f)).partial()).sum();
                let mut objects: Vec<u32> = episode.iter().flatten().map(|s| s.object).collect();
                objects.sort_unstable();
                objects.dedup();
                let caps: f32 = objects.iter().map(|o| 0.5 * weight_of(*o)).sum();
                prop_assert!(total <= caps + 1e-4, "{} > {}", total, caps);
            }
            // All else equal, a nearer object pays at least as much (first step, fresh memory).
            let (near, far) = if d1 <= d2 { (d1, d2) } else { (d2, d1) };
            let pay = |d: f32| {
                let mut m = r.new_memory();
                let seen = [see(1, CounterTop, true, 0.2, d), see(0, Toaster, true, 0.1, d)];
                r.step(&mut m, &toaster_step(&seen)).partial()
            };
            prop_assert!(pay(near) >= pay(far) - 1e-6);
            prop_assert!(depth_factor(near, -0.15, 1.0) >= depth_factor(far, -0.15, 1.0));
        }

        #[test]
        fn depth_increment_total_per_object_never_exceeds_its_cap(
            depths in proptest::collection::vec(0.001f32..10.0, 1..40),
        ) {
            let r = reward(Payout::Increment);
            let mut m = r.new_memory();
            let mut total = 0.0f32;
            for d in &depths {
                let seen = [see(1, CounterTop, true, 0.2, *d)];
                total += r.step(&mut m, &toaster_step(&seen)).partial_parents;
            }
            let best = depths.iter().copied().fold(f32::INFINITY, f32::min);
            // Increment pays exactly the best value reached, which is at most the cap.
            prop_assert!((total - 0.45 * depth_factor(best, -0.15, 1.0)).abs() < 1e-5);
            prop_assert!(total <= 0.45 + 1e-6);
        }

        #[test]
        fn depth_reset_restores_first_step_behaviour(
            episode in arb_episode(),
            before in arb_episode(),
            payout in payout(),
        ) {
            // After any other episode and a reset, an episode pays exactly what it pays with a
            // fresh memory, step by step.
            let r = reward(payout);
            let mut fresh = r.new_memory();
            let want: Vec<RewardTerms> = episode.iter().map(|f| r.step(&mut fresh, &toaster_step(f))).collect();
            let mut m = r.new_memory();
            for frame in before.iter().chain(&episode) {
                r.step(&mut m, &toaster_step(frame));
            }
            r.reset(&mut m);
            for (frame, w) in episode.iter().zip(&want) {
                prop_assert_eq!(&r.step(&mut m, &toaster_step(frame)), w);
            }
        }
    }
}

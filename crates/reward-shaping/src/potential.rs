//! `potential`: potential-based shaping `F = γ·Φ(s′) − Φ(s)` (Ng, Harada, Russell 1999) with
//! `Φ` built from the depth or area closeness of the target and its parents in view.
//!
//! `Φ(s) = aggregate over the counted objects in view of R_t · Pr · k · closeness`, with the
//! closeness of [`crate::depth_factor`] or [`crate::area_factor`]. Along any episode the
//! discounted shaping sums to `γ^T·Φ(s_T) − Φ(s_0)`, so with `γ` equal to the return's discount
//! it changes no optimal policy. `Φ(s_0)` is 0 (the first observation is never shown to the
//! reward), and `Φ` of the final state is 0 when [`PotentialConfig::zero_at_terminal`] is set,
//! as episodic potential shaping requires.
//!
//! The area potential depends on the first-seen area `A1`, i.e. on the episode so far, not on
//! the state alone: it still telescopes, but the policy-invariance theorem only covers the
//! depth potential.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::Measure;
use crate::error::finite;
use crate::partial::{PartialSpec, validate_scale, weight_table};
use crate::{
    Aggregate, BinaryConfig, Error, ObjectMemory, Payout, RelationPrior, Result, Reward,
    RewardTerms, SightingRule, StepContext,
};

/// Which closeness the potential is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phi {
    /// `clamp(m·d + c, 0, 1)` of the mean box depth.
    #[default]
    Depth,
    /// `clamp(1 − sqrt(A1/A2), 0, 1)` of the box area.
    Area,
}

/// Configuration of [`PotentialReward`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PotentialConfig {
    /// Step penalty (−0.01).
    pub step_penalty: f32,
    /// Success reward (5); also `R_t` unless [`Self::r_t`] is set.
    pub success: f32,
    /// `R_t` of the partial reward `R_t · Pr · k'`, when it must differ from `success` (unset:
    /// `success`). Set it with `success = 0` and `step_penalty = 0` to add this reward to
    /// another in a [`crate::Sum`] without paying the base reward twice.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r_t: Option<f32>,
    /// The potential's closeness (`depth`).
    pub phi: Phi,
    /// Scale `k` (0.1): `Φ ≤ R_t · k` with `max` aggregation.
    pub k: f32,
    /// Depth slope `m` (−0.15).
    pub m: f32,
    /// Depth intercept `c` (1).
    pub c: f32,
    /// Discount `γ`; equal to the return's (0.99) for policy invariance.
    pub gamma: f32,
    /// How objects in view combine into `Φ` (`max`: the closest relevant object).
    pub aggregate: Aggregate,
    /// Which sightings count (`in-frame`).
    pub sighting: SightingRule,
    /// Count the target (true).
    pub target: bool,
    /// Count the target's parents (true).
    pub parents: bool,
    /// Take `Φ` of the state after a terminal step as 0 (true).
    pub zero_at_terminal: bool,
}

impl Default for PotentialConfig {
    fn default() -> Self {
        let base = BinaryConfig::default();
        PotentialConfig {
            step_penalty: base.step_penalty,
            success: base.success,
            r_t: None,
            phi: Phi::Depth,
            k: 0.1,
            m: -0.15,
            c: 1.0,
            gamma: 0.99,
            aggregate: Aggregate::Max,
            sighting: SightingRule::InFrame,
            target: true,
            parents: true,
            zero_at_terminal: true,
        }
    }
}

impl PotentialConfig {
    /// `R_t`: [`Self::r_t`] if set, else `success`.
    #[inline]
    pub fn target_reward(&self) -> f32 {
        self.r_t.unwrap_or(self.success)
    }

    /// The base reward.
    #[inline]
    pub fn base(&self) -> BinaryConfig {
        BinaryConfig {
            step_penalty: self.step_penalty,
            success: self.success,
        }
    }

    /// Checks the values.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a non-finite value, a negative `k`, a positive `m`, or
    /// `gamma` outside `(0, 1]`.
    pub fn validate(&self) -> Result<()> {
        validate_scale(self.base(), self.r_t, self.k)?;
        finite("m", self.m)?;
        finite("c", self.c)?;
        finite("gamma", self.gamma)?;
        if self.m > 0.0 {
            return Err(Error::config("m", format!("must be <= 0, got {}", self.m)));
        }
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return Err(Error::config(
                "gamma",
                format!("must be in (0, 1], got {}", self.gamma),
            ));
        }
        Ok(())
    }
}

/// What [`PotentialReward`] remembers: `Φ` of the previous state and the first-seen areas.
#[derive(Debug, Clone, Default)]
pub struct PotentialMemory {
    previous: f32,
    objects: ObjectMemory,
}

impl PotentialMemory {
    /// `Φ` of the state after the last step (0 at the start of an episode).
    pub fn previous_potential(&self) -> f32 {
        self.previous
    }
}

/// Potential-based shaping on top of the binary reward; the shaping goes to
/// [`RewardTerms::shaping`].
///
/// ```
/// use std::sync::Arc;
/// use reward_shaping::{PotentialConfig, PotentialReward, RelationPrior, Reward, Sighting, StepContext};
/// use scene_core::{Action, ObjectType::*, RoomType::Kitchen};
/// let r = PotentialReward::new(PotentialConfig::default(), Arc::new(RelationPrior::empty()))?;
/// let mut m = r.new_memory();
/// let seen = [Sighting { object: 0, object_type: Toaster, visible: false, box_area: 0.01, mean_box_depth: 2.0 }];
/// let t = r.step(&mut m, &StepContext::new(Action::MoveAhead, Toaster, Kitchen, &seen));
/// // Φ = 5 · 0.1 · 0.7 = 0.35, so F = 0.99 · 0.35 − 0.
/// assert!((t.shaping - 0.3465).abs() < 1e-6);
/// # Ok::<(), reward_shaping::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct PotentialReward {
    cfg: PotentialConfig,
    spec: PartialSpec,
}

impl PotentialReward {
    /// The reward of a validated configuration, with Pr from `prior`.
    ///
    /// # Errors
    /// As [`PotentialConfig::validate`].
    pub fn new(cfg: PotentialConfig, prior: Arc<RelationPrior>) -> Result<Self> {
        cfg.validate()?;
        let closeness = match cfg.phi {
            Phi::Depth => Measure::Depth { m: cfg.m, c: cfg.c },
            Phi::Area => Measure::Area,
        };
        let spec = PartialSpec::new(
            cfg.target_reward() * cfg.k,
            closeness,
            Payout::EveryStep,
            cfg.aggregate,
            cfg.sighting,
            None,
            weight_table(&prior, cfg.target, cfg.parents),
        );
        Ok(PotentialReward { cfg, spec })
    }

    /// Its configuration.
    pub fn config(&self) -> &PotentialConfig {
        &self.cfg
    }

    /// `Φ` of the state a step observes; records first-seen areas in `memory`.
    pub fn potential(&self, memory: &mut PotentialMemory, ctx: &StepContext<'_>) -> f32 {
        self.spec.potential(&mut memory.objects, ctx)
    }
}

impl Reward for PotentialReward {
    type Memory = PotentialMemory;

    #[inline]
    fn step(&self, memory: &mut PotentialMemory, ctx: &StepContext<'_>) -> RewardTerms {
        let mut t = self.cfg.base().base(ctx);
        let next = if ctx.terminal && self.cfg.zero_at_terminal {
            0.0
        } else {
            self.potential(memory, ctx)
        };
        t.shaping = self.cfg.gamma * next - memory.previous;
        memory.previous = next;
        t
    }

    fn reset(&self, memory: &mut PotentialMemory) {
        memory.previous = 0.0;
        memory.objects.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partial::test_util::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use scene_core::Action;
    use scene_core::ObjectType::*;

    fn reward(cfg: PotentialConfig) -> PotentialReward {
        PotentialReward::new(cfg, kitchen_prior()).unwrap()
    }

    #[test]
    fn shaping_by_hand() {
        let r = reward(PotentialConfig::default());
        let mut m = r.new_memory();
        // Counter top (0.9) at 1 m and the toaster at 4 m: Φ = max(0.45 · 0.85, 0.5 · 0.4).
        let a = [
            see(0, Toaster, false, 0.01, 4.0),
            see(1, CounterTop, true, 0.3, 1.0),
        ];
        let phi_a = 0.45 * 0.85;
        let t = r.step(&mut m, &toaster_step(&a));
        assert_relative_eq!(t.shaping, 0.99 * phi_a, epsilon = 1e-6);
        assert_relative_eq!(t.step_penalty, -0.01);
        // Toaster at 1 m: Φ = 0.425.
        let b = [see(0, Toaster, true, 0.05, 1.0)];
        let t = r.step(&mut m, &toaster_step(&b));
        assert_relative_eq!(t.shaping, 0.99 * 0.425 - phi_a, epsilon = 1e-6);
        // Successful Done: the final state's potential is 0.
        let mut done = toaster_step(&b).with_success(true).with_terminal(true);
        done.action = Action::Done;
        let t = r.step(&mut m, &done);
        assert_relative_eq!(t.shaping, -0.425, epsilon = 1e-6);
        assert_relative_eq!(t.success, 5.0);
        let sum = reward(PotentialConfig {
            aggregate: Aggregate::Sum,
            ..PotentialConfig::default()
        });
        let mut m = sum.new_memory();
        assert_relative_eq!(
            sum.potential(&mut m, &toaster_step(&a)),
            phi_a + 0.2,
            epsilon = 1e-6
        );
        assert!(
            PotentialReward::new(
                PotentialConfig {
                    gamma: 1.5,
                    ..PotentialConfig::default()
                },
                kitchen_prior()
            )
            .is_err()
        );
    }

    #[test]
    fn area_potential_starts_at_zero_for_each_object() {
        let r = reward(PotentialConfig {
            phi: Phi::Area,
            gamma: 1.0,
            ..PotentialConfig::default()
        });
        let mut m = r.new_memory();
        let a = [see(0, Toaster, true, 0.04, 3.0)];
        assert_relative_eq!(r.step(&mut m, &toaster_step(&a)).shaping, 0.0);
        let b = [see(0, Toaster, true, 0.16, 2.0)];
        assert_relative_eq!(
            r.step(&mut m, &toaster_step(&b)).shaping,
            0.25,
            epsilon = 1e-6
        );
        assert_relative_eq!(m.previous_potential(), 0.25, epsilon = 1e-6);
    }

    proptest! {
        #[test]
        fn potential_telescopes_with_the_returns_gamma(
            episode in arb_episode(),
            area in any::<bool>(),
            sum in any::<bool>(),
            gamma in 0.5f32..=1.0,
            end_with_done in any::<bool>(),
        ) {
            let cfg = PotentialConfig {
                phi: if area { Phi::Area } else { Phi::Depth },
                aggregate: if sum { Aggregate::Sum } else { Aggregate::Max },
                gamma,
                ..PotentialConfig::default()
            };
            let r = reward(cfg);
            // An independent memory to read Φ of each state.
            let mut probe = r.new_memory();
            let mut m = r.new_memory();
            let (mut discounted, mut discount) = (0.0f64, 1.0f64);
            let mut last_phi = 0.0f32;
            for (i, frame) in episode.iter().enumerate() {
                let last = i + 1 == episode.len();
                let mut ctx = toaster_step(frame).with_terminal(last && end_with_done);
                if last && end_with_done {
                    ctx.action = Action::Done;
                }
                let t = r.step(&mut m, &ctx);
                prop_assert!(t.shaping.is_finite());
                let phi = r.potential(&mut probe, &ctx);
                let bound = if sum { 0.5 * frame.len() as f32 } else { 0.5 };
                prop_assert!((0.0..=bound + 1e-6).contains(&phi));
                last_phi = if ctx.terminal { 0.0 } else { phi };
                discounted += discount * f64::from(t.shaping);
                discount *= f64::from(gamma);
            }
            // Σ γ^t F_t = γ^T Φ(s_T) − Φ(s_0), with Φ(s_0) = 0.
            let want = discount * f64::from(last_phi);
            prop_assert!((discounted - want).abs() < 1e-4, "{discounted} vs {want}");
            // A reset restores the first step's shaping.
            let mut fresh = r.new_memory();
            let first = r.step(&mut fresh, &toaster_step(&episode[0])).shaping;
            r.reset(&mut m);
            prop_assert!((r.step(&mut m, &toaster_step(&episode[0])).shaping - first).abs() < 1e-6);
        }
    }
}

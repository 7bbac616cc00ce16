//! `binary` (r_bin): the success reward on a successful Done, the step penalty otherwise.

use serde::{Deserialize, Serialize};

use crate::error::finite;
use crate::{Result, Reward, RewardTerms, StepContext};

/// Configuration of [`Binary`], and the base reward every other variant builds on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BinaryConfig {
    /// Paid on every step that is not a successful Done, failed moves and failed Dones
    /// included (SAVN's `STEP_PENALTY`, −0.01).
    pub step_penalty: f32,
    /// Paid on a successful Done, instead of the step penalty (SAVN's `GOAL_SUCCESS_REWARD`,
    /// 5). It is also `R_t` in the partial rewards `R_t·Pr(t|p)·k'(d)`.
    pub success: f32,
}

impl Default for BinaryConfig {
    fn default() -> Self {
        BinaryConfig {
            step_penalty: -0.01,
            success: 5.0,
        }
    }
}

impl BinaryConfig {
    /// Checks the values.
    ///
    /// # Errors
    /// [`crate::Error::InvalidConfig`] when a value is not finite.
    pub fn validate(&self) -> Result<()> {
        finite("step_penalty", self.step_penalty)?;
        finite("success", self.success)
    }

    /// The base terms of a step: `success` on a successful Done, `step_penalty` otherwise.
    #[inline]
    pub(crate) fn base(&self, ctx: &StepContext<'_>) -> RewardTerms {
        if ctx.succeeded() {
            RewardTerms {
                success: self.success,
                ..RewardTerms::ZERO
            }
        } else {
            RewardTerms {
                step_penalty: self.step_penalty,
                ..RewardTerms::ZERO
            }
        }
    }
}

/// r_bin: `success` (5) on a successful Done, `step_penalty` (−0.01) on every other step.
///
/// ```
/// use reward_shaping::{Binary, BinaryConfig, Reward, StepContext};
/// use scene_core::{Action, ObjectType, RoomType};
/// let r = Binary::new(BinaryConfig::default())?;
/// let mut m = r.new_memory();
/// let done = StepContext::new(Action::Done, ObjectType::Mug, RoomType::Kitchen, &[]);
/// assert!((r.step(&mut m, &done.with_success(true)).total() - 5.0).abs() < 1e-6);
/// assert!((r.step(&mut m, &done).total() + 0.01).abs() < 1e-6);
/// # Ok::<(), reward_shaping::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Binary {
    cfg: BinaryConfig,
}

impl Binary {
    /// The reward of a validated configuration.
    ///
    /// # Errors
    /// As [`BinaryConfig::validate`].
    pub fn new(cfg: BinaryConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Binary { cfg })
    }

    /// Its configuration.
    pub fn config(&self) -> &BinaryConfig {
        &self.cfg
    }
}

impl Reward for Binary {
    type Memory = ();

    #[inline]
    fn step(&self, _memory: &mut (), ctx: &StepContext<'_>) -> RewardTerms {
        self.cfg.base(ctx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use scene_core::strategies::{arb_action, arb_object_type};
    use scene_core::{Action, ObjectType, RoomType};

    #[test]
    fn pays_five_on_success_and_the_penalty_otherwise() {
        let r = Binary::new(BinaryConfig::default()).unwrap();
        let c = |a| StepContext::new(a, ObjectType::Apple, RoomType::Kitchen, &[]);
        let t = r.step(&mut (), &c(Action::Done).with_success(true));
        assert_relative_eq!(t.success, 5.0);
        assert_relative_eq!(t.step_penalty, 0.0);
        assert_relative_eq!(r.step(&mut (), &c(Action::Done)).total(), -0.01);
        assert_relative_eq!(r.step(&mut (), &c(Action::MoveAhead)).total(), -0.01);
        assert!(
            Binary::new(BinaryConfig {
                success: f32::NAN,
                ..BinaryConfig::default()
            })
            .is_err()
        );
    }

    proptest! {
        #[test]
        fn binary_pays_five_only_on_a_successful_done(
            action in arb_action(),
            success in any::<bool>(),
            target in arb_object_type(),
        ) {
            let r = Binary::new(BinaryConfig::default()).unwrap();
            let ctx = StepContext::new(action, target, RoomType::Bedroom, &[])
                .with_success(success && action == Action::Done);
            let t = r.step(&mut (), &ctx).total();
            prop_assert!(t.is_finite());
            if action == Action::Done && success {
                prop_assert!((t - 5.0).abs() < 1e-6);
            } else {
                prop_assert!((t + 0.01).abs() < 1e-6);
            }
        }
    }
}

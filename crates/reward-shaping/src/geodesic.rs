//! `geodesic`: Habitat / AllenAct style shaping by the decrease of the optimal (geodesic)
//! distance to the goal, from privileged simulator knowledge.

use serde::{Deserialize, Serialize};

use crate::error::finite;
use crate::{BinaryConfig, Result, Reward, RewardTerms, StepContext};

/// Configuration of [`GeodesicReward`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeodesicConfig {
    /// Step penalty (−0.01).
    pub step_penalty: f32,
    /// Success reward (5).
    pub success: f32,
    /// Reward per metre of decrease (1, as Habitat's and AllenAct's shaping weight).
    pub scale: f32,
    /// Clip the decrease to `[−moved, moved]`, the distance moved this step, so jumps of the
    /// distance (e.g. to another goal instance) pay nothing beyond actual motion (off).
    pub clip_to_moved: bool,
}

impl Default for GeodesicConfig {
    fn default() -> Self {
        let base = BinaryConfig::default();
        GeodesicConfig {
            step_penalty: base.step_penalty,
            success: base.success,
            scale: 1.0,
            clip_to_moved: false,
        }
    }
}

impl GeodesicConfig {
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
    /// [`crate::Error::InvalidConfig`] for a non-finite value.
    pub fn validate(&self) -> Result<()> {
        self.base().validate()?;
        finite("scale", self.scale)
    }
}

/// What [`GeodesicReward`] remembers: the geodesic distance after the previous step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GeodesicMemory {
    previous: Option<f32>,
}

/// `scale · (d_prev − d)`, with `d` the geodesic distance to the goal after the step, on top
/// of the binary reward.
///
/// The first step of an episode has no previous distance and pays no shaping; a step without
/// [`crate::Privileged`] knowledge or with an infinite distance pays none either and forgets
/// the previous distance.
///
/// ```
/// use reward_shaping::{GeodesicConfig, GeodesicReward, Reward, StepContext};
/// use scene_core::{Action, ObjectType, RoomType};
/// let r = GeodesicReward::new(GeodesicConfig::default())?;
/// let mut m = r.new_memory();
/// let step = StepContext::new(Action::MoveAhead, ObjectType::Mug, RoomType::Kitchen, &[]);
/// r.step(&mut m, &step.with_privileged(3.0, 0.25));
/// let t = r.step(&mut m, &step.with_privileged(2.75, 0.25));
/// assert!((t.shaping - 0.25).abs() < 1e-6);
/// # Ok::<(), reward_shaping::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeodesicReward {
    cfg: GeodesicConfig,
}

impl GeodesicReward {
    /// The reward of a validated configuration.
    ///
    /// # Errors
    /// As [`GeodesicConfig::validate`].
    pub fn new(cfg: GeodesicConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(GeodesicReward { cfg })
    }

    /// Its configuration.
    pub fn config(&self) -> &GeodesicConfig {
        &self.cfg
    }
}

impl Reward for GeodesicReward {
    type Memory = GeodesicMemory;

    #[inline]
    fn step(&self, memory: &mut GeodesicMemory, ctx: &StepContext<'_>) -> RewardTerms {
        let mut t = self.cfg.base().base(ctx);
        match ctx.privileged {
            Some(p) if p.geodesic.is_finite() => {
                if let Some(prev) = memory.previous {
                    let mut decrease = prev - p.geodesic;
                    if self.cfg.clip_to_moved {
                        let moved = if p.moved.is_finite() {
                            p.moved.abs()
                        } else {
                            0.0
                        };
                        decrease = decrease.clamp(-moved, moved);
                    }
                    t.shaping = self.cfg.scale * decrease;
                }
                memory.previous = Some(p.geodesic);
            }
            _ => memory.previous = None,
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use scene_core::{Action, ObjectType, RoomType};

    fn ctx(d: f32, moved: f32) -> StepContext<'static> {
        StepContext::new(Action::MoveAhead, ObjectType::Apple, RoomType::Kitchen, &[])
            .with_privileged(d, moved)
    }

    #[test]
    fn pays_the_decrease_and_clips_to_the_motion() {
        let r = GeodesicReward::new(GeodesicConfig::default()).unwrap();
        let mut m = r.new_memory();
        assert_relative_eq!(r.step(&mut m, &ctx(2.0, 0.25)).shaping, 0.0);
        assert_relative_eq!(r.step(&mut m, &ctx(1.75, 0.25)).shaping, 0.25);
        let t = r.step(&mut m, &ctx(2.25, 0.0));
        assert_relative_eq!(t.shaping, -0.5);
        assert_relative_eq!(t.total(), -0.51);
        let clipped = GeodesicReward::new(GeodesicConfig {
            clip_to_moved: true,
            scale: 2.0,
            ..GeodesicConfig::default()
        })
        .unwrap();
        let mut m = clipped.new_memory();
        clipped.step(&mut m, &ctx(3.0, 0.0));
        assert_relative_eq!(clipped.step(&mut m, &ctx(1.0, 0.25)).shaping, 0.5);
        assert_relative_eq!(clipped.step(&mut m, &ctx(1.5, 0.0)).shaping, 0.0);
        // No knowledge, or an unreachable goal: nothing, and the chain restarts.
        let plain = StepContext::new(Action::LookUp, ObjectType::Apple, RoomType::Kitchen, &[]);
        assert_relative_eq!(clipped.step(&mut m, &plain).shaping, 0.0);
        assert_relative_eq!(clipped.step(&mut m, &ctx(1.0, 0.25)).shaping, 0.0);
        assert_relative_eq!(clipped.step(&mut m, &ctx(f32::INFINITY, 0.25)).shaping, 0.0);
        assert_relative_eq!(clipped.step(&mut m, &ctx(0.75, 0.25)).shaping, 0.0);
    }

    proptest! {
        #[test]
        fn geodesic_shaping_telescopes_and_is_bounded_when_clipped(
            path in proptest::collection::vec((0.0f32..20.0, 0.0f32..0.36), 1..40),
            clip in any::<bool>(),
        ) {
            let r = GeodesicReward::new(GeodesicConfig { clip_to_moved: clip, ..GeodesicConfig::default() }).unwrap();
            let mut m = r.new_memory();
            let mut sum = 0.0f32;
            for (d, moved) in &path {
                let t = r.step(&mut m, &ctx(*d, *moved));
                prop_assert!(t.total().is_finite());
                if clip {
                    prop_assert!(t.shaping.abs() <= moved + 1e-6);
                }
                sum += t.shaping;
            }
            if !clip {
                // The shaping sums to the total decrease from the first distance.
                prop_assert!((sum - (path[0].0 - path[path.len() - 1].0)).abs() < 1e-3);
            }
            r.reset(&mut m);
            prop_assert!(r.step(&mut m, &ctx(path[0].0, 0.25)).shaping.abs() < 1e-7);
        }
    }
}

//! [`PartialReward`]: the paper's partial rewards (r_base, r_depth, r_area) as one reward,
//! generic over its configuration, which chooses the [`Measure`].

use std::fmt::Debug;
use std::sync::Arc;

use super::{
    Aggregate, Measure, ObjectMemory, PartialSpec, Payout, PenaltyMode, SightingRule, combine,
    validate_scale, weight_table,
};
use crate::{BinaryConfig, RelationPrior, Result, Reward, RewardTerms, StepContext};

/// What a partial reward does, read off its configuration: the settings every partial reward
/// has, with the values a configuration fixes (e.g. `parent` always pays once, never the
/// target).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartialSettings {
    /// The base reward (step penalty and success).
    pub base: BinaryConfig,
    /// `R_t` when it differs from `base.success`.
    pub r_t: Option<f32>,
    /// The scale `k`.
    pub k: f32,
    /// What `k'/k` depends on.
    pub measure: Measure,
    /// How the value is paid out over an episode.
    pub payout: Payout,
    /// How several objects in one step combine.
    pub aggregate: Aggregate,
    /// Which sightings count.
    pub sighting: SightingRule,
    /// Pay only objects whose mean box depth is at most this (metres).
    pub max_distance: Option<f32>,
    /// Pay for the target itself.
    pub target: bool,
    /// Pay for the target's parents.
    pub parents: bool,
    /// Whether the partial reward replaces the step penalty.
    pub penalty: PenaltyMode,
}

impl PartialSettings {
    /// `R_t`: [`Self::r_t`] if set, else the success reward.
    #[inline]
    pub fn target_reward(&self) -> f32 {
        self.r_t.unwrap_or(self.base.success)
    }
}

/// The configuration of a [`PartialReward`]: [`crate::ParentConfig`] (r_base),
/// [`crate::DepthConfig`] (r_depth) and [`crate::AreaConfig`] (r_area).
pub trait PartialConfig: Copy + Debug + Send + Sync + 'static {
    /// The settings, measure included.
    fn settings(&self) -> PartialSettings;

    /// The checks of this configuration's own fields (e.g. `m` of `depth`), run after the
    /// shared ones (base reward, `r_t`, `k`).
    ///
    /// # Errors
    /// [`crate::Error::InvalidConfig`] naming the field.
    fn validate_own(&self) -> Result<()>;

    /// Checks every value: the shared ones, then [`PartialConfig::validate_own`].
    ///
    /// # Errors
    /// [`crate::Error::InvalidConfig`] naming the first invalid field.
    fn validate_all(&self) -> Result<()> {
        let s = self.settings();
        validate_scale(s.base, s.r_t, s.k)?;
        self.validate_own()
    }
}

/// One of the paper's partial rewards: `R_t · Pr(t | p) · k · (k'/k)` for the target (Pr = 1)
/// and its parents, with `k'/k` from the configuration's [`Measure`], paid by its [`Payout`]
/// rule, on top of the binary reward.
///
/// Used through its aliases [`crate::ParentReward`], [`crate::DepthReward`] and
/// [`crate::AreaReward`].
#[derive(Debug, Clone)]
pub struct PartialReward<C> {
    cfg: C,
    base: BinaryConfig,
    penalty: PenaltyMode,
    spec: PartialSpec,
}

impl<C: PartialConfig> PartialReward<C> {
    /// The reward of a validated configuration, with Pr from `prior`.
    ///
    /// # Errors
    /// As the configuration's `validate`.
    pub fn new(cfg: C, prior: Arc<RelationPrior>) -> Result<Self> {
        cfg.validate_all()?;
        let s = cfg.settings();
        let spec = PartialSpec::new(
            s.target_reward() * s.k,
            s.measure,
            s.payout,
            s.aggregate,
            s.sighting,
            s.max_distance,
            weight_table(&prior, s.target, s.parents),
        );
        Ok(PartialReward {
            cfg,
            base: s.base,
            penalty: s.penalty,
            spec,
        })
    }

    /// Its configuration.
    pub fn config(&self) -> &C {
        &self.cfg
    }
}

impl<C: PartialConfig> Reward for PartialReward<C> {
    type Memory = ObjectMemory;

    #[inline]
    fn step(&self, memory: &mut ObjectMemory, ctx: &StepContext<'_>) -> RewardTerms {
        let partial = self.spec.step(memory, ctx);
        combine(self.base.base(ctx), partial, self.penalty)
    }

    fn reset(&self, memory: &mut ObjectMemory) {
        memory.clear();
    }
}

//! The machinery shared by the paper's partial rewards (`parent`, `depth`, `area`): which
//! sightings count, how a closeness value is paid out over an episode, and the per-object
//! memory.
//!
//! For each object in frame that is the target (weight 1) or a parent of the target (weight
//! Pr(t | p) from the [`RelationPrior`]), a value `R_t · weight · k'(·)` is computed, and the
//! [`Payout`] rule decides how much of it this step pays. Partial rewards are evaluated on
//! every step but Done: Done does not move the agent, so its frame is the previous step's, and
//! the success reward is what Done is for.
//!
//! The three rewards differ only in their [`Measure`] and in a few settings (see
//! [`PartialConfig`]); [`PartialReward`] is the one reward generic over them.
//!
//! Files: `measure.rs` (the measures, monomorphised, and the payout rules), `memory.rs`
//! ([`ObjectMemory`]), `spec.rs` (the step loop), `reward.rs` ([`PartialReward`]).

use serde::{Deserialize, Serialize};

use crate::error::{finite, non_negative};
use crate::{BinaryConfig, Result, RewardTerms};

mod measure;
mod memory;
mod reward;
mod spec;
#[cfg(test)]
pub(crate) mod test_util;
#[cfg(test)]
mod tests;

use measure::{AreaM, ConstM, DepthM, Quantity};
pub use memory::{DEFAULT_OBJECT_CAPACITY, MAX_OBJECT_INDEX, ObjectMemory};
pub use reward::{PartialConfig, PartialReward, PartialSettings};
pub(crate) use spec::{PartialSpec, weight_table};

/// How a partial reward is paid out over an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Payout {
    /// Pay the full value `k'(d)` each time the object's distance (depth) or box area reaches
    /// a new best for the episode; the first sighting is a new best. The reference code's
    /// rule (docs/PROTOCOL.md §2.3). For the distance-free `parent` reward this is paying once.
    #[default]
    NewBest,
    /// Pay only the improvement of the value over the best value already paid for the object,
    /// so the total per object never exceeds its cap `R_t · Pr · k`.
    Increment,
    /// Pay the value of the first sighting, once per object and episode.
    FirstSight,
    /// Pay the current value on every step the object is in view.
    EveryStep,
}

/// How the payments of several objects in one step combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Aggregate {
    /// Every object pays its own amount.
    #[default]
    Sum,
    /// Only the object with the largest payment pays (and only its memory records the
    /// payment; the others stay eligible), as MJOLNIR pays one parent per step.
    Max,
}

/// Which sightings can earn a partial reward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SightingRule {
    /// Any object in frame, at any distance (it has a bounding box).
    #[default]
    InFrame,
    /// Only objects AI2-THOR calls visible (in frame, unobstructed, within about 1.5 m).
    Visible,
}

/// How a partial reward combines with the step penalty.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PenaltyMode {
    /// The step penalty is always paid, partial rewards come on top.
    #[default]
    Add,
    /// A step that pays a positive partial reward pays no step penalty, as in the reference
    /// code, where the partial reward replaces −0.01.
    Replace,
}

/// The measure of a partial reward: what `k'(·)/k` depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measure {
    /// None, `k'/k = 1`: MJOLNIR's distance-free parent reward (r_base).
    Constant,
    /// `clamp(m·d + c, 0, 1)` with `d` the mean box depth (r_depth).
    Depth {
        /// Slope per metre.
        m: f32,
        /// Intercept.
        c: f32,
    },
    /// `clamp(1 − sqrt(A1 / A2), 0, 1)` with `A1` the first-seen and `A2` the current box area
    /// (r_area).
    Area,
}

impl Measure {
    /// `k'/k` for quantity `q` (the mean box depth for [`Measure::Depth`], the box area for
    /// [`Measure::Area`], ignored for [`Measure::Constant`]) with first-seen area `first_area`.
    #[inline]
    pub fn factor(self, q: f32, first_area: f32) -> f32 {
        match self {
            Measure::Constant => ConstM.factor(q, first_area),
            Measure::Depth { m, c } => DepthM { m, c }.factor(q, first_area),
            Measure::Area => AreaM.factor(q, first_area),
        }
    }
}

/// The checks every partial reward's configuration starts with: its base reward, the
/// optional `R_t` and the scale `k`.
pub(crate) fn validate_scale(base: BinaryConfig, r_t: Option<f32>, k: f32) -> Result<()> {
    base.validate()?;
    if let Some(r_t) = r_t {
        finite("r_t", r_t)?;
    }
    non_negative("k", k)
}

/// Adds partial terms to the base terms under `mode`.
#[inline]
pub(crate) fn combine(
    mut base: RewardTerms,
    (target, parents): (f32, f32),
    mode: PenaltyMode,
) -> RewardTerms {
    base.partial_target = target;
    base.partial_parents = parents;
    if mode == PenaltyMode::Replace && target + parents > 0.0 {
        base.step_penalty = 0.0;
    }
    base
}

//! `reference-code`: the rewards exactly as the reference code pays them (docs/PROTOCOL.md §2.2–2.3),
//! quirks included, for those who must match its numbers.
//!
//! Followed code: RS (`sriranganm/objectgoalnav`) at `adab036` (2022-07-25, the last
//! paper-era commit on master) for the control flow of `judge`, the `sparse` reward (MJOLNIR's
//! `get_partial_reward`) and `dense_bbox`; `dense_depth` as on the `distance_reward` branch
//! (`aba71ec`), since the depth file is never opened at `adab036`. The success bonus is
//! `adab036`'s (5 + the sparse partial reward) unless [`SuccessBonus::Branch`] asks for the
//! paper-era branches' (`7e0a5ef`, `ab2625c`/`5108d86`: 5 + the dense partial reward).
//!
//! What is reproduced, step by step:
//! 1. The gate: the agent's state after the step (`StateKey`) is looked up in a visited list
//!    that belongs to the worker and is never reset (not per episode, not per scene). A new
//!    state is added and the step pays the step penalty; only a non-Done step whose state is
//!    already in the list (a revisit or a failed move) evaluates the partial reward, and the
//!    partial reward then *replaces* the step penalty (even when it is 0). Done steps add their
//!    state too.
//! 2. Parents of the target are the types of the prior's row for `(room, target)`, in row
//!    order, matched as *substrings* of object type names: `Toilet` matches ToiletPaper,
//!    `Sink` matches SinkBasin, `Desk` matches DeskLamp. Among several candidates the largest
//!    value wins, ties going to the first in the reference's dictionary order (by the first
//!    matching parent of the row, then by sighting order).
//! 3. `sparse`: the largest Pr among visible parent instances not yet in the seen list; the
//!    winner joins the seen list. Nothing eligible: the step penalty.
//! 4. `dense-bbox`: the box area `A` of an instance is that of the *first box of its type* in
//!    the frame. The target first (its first box of the target type): if `A` exceeds the
//!    episode's largest, remember `A0` on its first sighting and pay `5·(1 − √(A0/A))`, 0 at
//!    first sight. Otherwise every parent instance not in the seen list whose `A` exceeds its
//!    largest updates `A0` and the largest; the one with the largest Pr pays `10·Pr` if it is
//!    visible (and joins the seen list), else `10·Pr·(1 − √(A0/A))`.
//! 5. `dense-depth`: `d` is the mean depth in the first box of the type (∞ when none). The
//!    target first: on a new minimum pay `5·max(1 − 0.15·(d − 1), 0)` (up to 5.75 for d < 1).
//!    Otherwise among unseen parent instances whose `d` is below their minimum the largest Pr
//!    wins: at `d ≤ 1 m` it pays `10·Pr` and joins the seen list, beyond it pays
//!    `10·Pr·max(1 − 0.15·(d − 1), 0)` and stores its minimum.
//! 6. A successful Done pays `5 +` the partial reward computed with the seen list (and, for
//!    the branch bonus, the largest areas / smallest depths) cleared, or `5 − 0.01 = 4.99` when
//!    nothing is eligible. The branch bonus keeps `A0`, so a box smaller than at its first
//!    sighting makes `1 − √(A0/A)` negative and the bonus less than 5, as in the code. Any Done
//!    then clears the seen list and the per-object tables.
//! 7. Nothing is cleared when an episode starts: [`Reward::reset`] keeps the visited list and,
//!    within a scene, the seen list and tables (the reference keys them by object ID, so they
//!    do not carry over to another scene; [`StepContext::scene`] tells scenes apart).
//!
//! Before 2022-05-27 the dense formulas had an extra factor 0.1 (target `0.5·…`, parents
//! `Pr·…`); [`ReferenceConfig::legacy_tenth`] restores it.

use std::sync::Arc;

use scene_core::{NUM_OBJECT_TYPES, NUM_TARGETS, ObjectType, RoomType, Target};
use serde::{Deserialize, Serialize};

use crate::prior::ROW;
use crate::{BinaryConfig, RelationPrior, Result, Reward, RewardTerms, StepContext};

mod dense;
mod memory;
mod sparse;
#[cfg(test)]
mod tests;

pub use memory::ReferenceMemory;
use memory::TargetSlot;

const N: usize = NUM_OBJECT_TYPES;

/// The states an episode adds to the visited list at most without growing it.
const EPISODE_HEADROOM: usize = 1024;

/// Which of the reference's partial rewards (`--partial_reward`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReferenceVariant {
    /// MJOLNIR's parent reward (RS `sparse`): r_base as trained in the paper.
    #[default]
    Sparse,
    /// RS `dense_bbox`: r_area as trained in the paper.
    DenseBbox,
    /// RS `dense_depth`: r_depth as trained in the paper.
    DenseDepth,
}

/// The success bonus of a successful Done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SuccessBonus {
    /// `adab036` (merged master): 5 + the *sparse* partial reward, for every variant.
    #[default]
    Merged,
    /// The paper-era branches: 5 + the variant's own partial reward (`dense_depth` /
    /// `dense_bbox`).
    Branch,
}

/// When the partial reward is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Gate {
    /// Only on non-Done steps whose state is already in the never-reset visited list (the
    /// code). A step without [`StepContext::state`] counts as a new state.
    #[default]
    VisitedStates,
    /// On every non-Done step (the "intended" reading).
    Open,
}

/// Configuration of [`ReferenceReward`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReferenceConfig {
    /// `STEP_PENALTY` (−0.01).
    pub step_penalty: f32,
    /// `GOAL_SUCCESS_REWARD` (5); also the target factor of the dense rewards.
    pub success: f32,
    /// The partial reward (`sparse`).
    pub variant: ReferenceVariant,
    /// The success bonus (`merged`).
    pub success_bonus: SuccessBonus,
    /// The gate (`visited-states`).
    pub gate: Gate,
    /// The extra factor 0.1 of the dense rewards before 2022-05-27 (false).
    pub legacy_tenth: bool,
}

impl Default for ReferenceConfig {
    fn default() -> Self {
        let base = BinaryConfig::default();
        ReferenceConfig {
            step_penalty: base.step_penalty,
            success: base.success,
            variant: ReferenceVariant::Sparse,
            success_bonus: SuccessBonus::Merged,
            gate: Gate::VisitedStates,
            legacy_tenth: false,
        }
    }
}

impl ReferenceConfig {
    /// Checks the values.
    ///
    /// # Errors
    /// [`crate::Error::InvalidConfig`] for a non-finite value.
    pub fn validate(&self) -> Result<()> {
        BinaryConfig {
            step_penalty: self.step_penalty,
            success: self.success,
        }
        .validate()
    }

    /// The factor of the target's dense reward (`GOAL_SUCCESS_REWARD`, times 0.1 if legacy).
    fn target_factor(&self) -> f32 {
        if self.legacy_tenth {
            0.1 * self.success
        } else {
            self.success
        }
    }

    /// The factor of a parent's dense reward (`Pr / 0.1`, or `Pr` if legacy).
    fn parent_factor(&self) -> f32 {
        if self.legacy_tenth { 1.0 } else { 10.0 }
    }
}

/// What a partial-reward function of the reference returned.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Outcome {
    /// Nothing qualified: `STEP_PENALTY`.
    Nothing,
    /// A value for the target.
    Target(f32),
    /// A value for a parent.
    Parent(f32),
}

/// A parent candidate of one step.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    value: f32,
    /// Dictionary order: (first matching parent of the row, sighting index).
    key: (u8, usize),
    object: u32,
    visible: bool,
    /// `A0/A` (bbox) or the depth `d`.
    measure: f32,
}

impl Candidate {
    /// Whether `self` beats `best` (larger value; on ties the earlier key).
    #[inline]
    fn beats(&self, best: &Option<Candidate>) -> bool {
        match best {
            None => true,
            Some(b) => match self.value.total_cmp(&b.value) {
                std::cmp::Ordering::Greater => true,
                std::cmp::Ordering::Equal => self.key < b.key,
                std::cmp::Ordering::Less => false,
            },
        }
    }
}

/// The reference code's rewards (see the module docs).
///
/// ```
/// use std::sync::Arc;
/// use reward_shaping::{ReferenceConfig, ReferenceReward, RelationPrior, Reward, Sighting, StateKey, StepContext};
/// use scene_core::{Action, ObjectType::*, RoomType::Kitchen};
/// let prior = Arc::new(RelationPrior::from_entries([(Kitchen, Toaster, CounterTop, 0.9)])?);
/// let r = ReferenceReward::new(ReferenceConfig::default(), prior)?;
/// let mut m = r.new_memory();
/// let seen = [Sighting { object: 2, object_type: CounterTop, visible: true, box_area: 0.3, mean_box_depth: 1.0 }];
/// let here = StateKey { x: 0, z: 0, rotation: 0, horizon: 0 };
/// let step = StepContext::new(Action::RotateLeft, Toaster, Kitchen, &seen).with_state(here);
/// // A new state pays the step penalty; the partial reward fires on the revisit only.
/// assert!((r.step(&mut m, &step).total() + 0.01).abs() < 1e-6);
/// assert!((r.step(&mut m, &step).total() - 0.9).abs() < 1e-6);
/// # Ok::<(), reward_shaping::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct ReferenceReward {
    cfg: ReferenceConfig,
    /// For each parent type `p`, the object types whose name contains `p`'s name (bit per
    /// type index).
    contains: Vec<u128>,
    /// For each `(room, target)` with parents, the index of its block of [`ROW`] entries in
    /// `matches`; `u32::MAX` without parents.
    rows: Vec<u32>,
    /// Per row and object type: how the type matches the row's parents.
    matches: Vec<Match>,
}

/// How an object type matches the parents of a row (by substring of type names).
#[derive(Debug, Clone, Copy)]
struct Match {
    /// Index in the row of the first matching parent; `u8::MAX` when none matches.
    first: u8,
    /// Pr of the first matching parent.
    first_pr: f32,
    /// Pr of the last matching parent.
    last_pr: f32,
}

impl Match {
    const NONE: Match = Match {
        first: u8::MAX,
        first_pr: 0.0,
        last_pr: 0.0,
    };
}

const _: () = assert!(N <= 128, "type masks are u128");

impl ReferenceReward {
    /// The reward of a validated configuration, with the parent table `prior`.
    ///
    /// # Errors
    /// As [`ReferenceConfig::validate`].
    pub fn new(cfg: ReferenceConfig, prior: Arc<RelationPrior>) -> Result<Self> {
        cfg.validate()?;
        let contains: Vec<u128> = ObjectType::ALL
            .iter()
            .map(|p| {
                ObjectType::ALL
                    .iter()
                    .filter(|o| o.name().contains(p.name()))
                    .fold(0u128, |m, o| m | (1u128 << o.index()))
            })
            .collect();
        let mut rows = Vec::with_capacity(RoomType::ALL.len() * NUM_TARGETS);
        let mut matches = Vec::new();
        for room in RoomType::ALL {
            for t in Target::all() {
                let parents = prior.parents(room, t);
                if parents.is_empty() {
                    rows.push(u32::MAX);
                    continue;
                }
                let base = matches.len();
                matches.extend([Match::NONE; ROW]);
                for o in ObjectType::ALL {
                    let m = &mut matches[base + o.index()];
                    for (i, (p, pr)) in parents.iter().enumerate() {
                        if contains[p.index()] >> o.index() & 1 == 1 {
                            if m.first == u8::MAX {
                                // A row has at most N < 255 parents.
                                m.first = i as u8;
                                m.first_pr = *pr;
                            }
                            m.last_pr = *pr;
                        }
                    }
                }
                rows.push((base / ROW) as u32);
            }
        }
        Ok(ReferenceReward {
            cfg,
            contains,
            rows,
            matches,
        })
    }

    /// Its configuration.
    pub fn config(&self) -> &ReferenceConfig {
        &self.cfg
    }

    /// Whether type `o`'s name contains parent type `p`'s name.
    pub fn name_matches(&self, p: ObjectType, o: ObjectType) -> bool {
        self.contains[p.index()] >> o.index() & 1 == 1
    }

    /// The match table of the step's `(room, target)`, if the target has parents.
    #[inline]
    fn match_row(&self, ctx: &StepContext<'_>) -> Option<&[Match; ROW]> {
        let r = self.rows[ctx.room as usize * NUM_TARGETS + ctx.target.index()];
        if r == u32::MAX {
            return None;
        }
        let base = r as usize * ROW;
        self.matches[base..base + ROW].try_into().ok()
    }

    fn partial(&self, mem: &mut ReferenceMemory, ctx: &StepContext<'_>, fresh: bool) -> Outcome {
        match self.cfg.variant {
            ReferenceVariant::Sparse => self.sparse(mem, ctx, fresh),
            ReferenceVariant::DenseBbox => self.dense_bbox(mem, ctx, fresh),
            ReferenceVariant::DenseDepth => self.dense_depth(mem, ctx, fresh),
        }
    }
}

impl Reward for ReferenceReward {
    type Memory = ReferenceMemory;

    fn step(&self, mem: &mut ReferenceMemory, ctx: &StepContext<'_>) -> RewardTerms {
        if mem.scene != Some(ctx.scene) {
            mem.clear_objects();
            mem.scene = Some(ctx.scene);
        }
        if mem.target.target != Some(ctx.target) {
            mem.target = TargetSlot {
                target: Some(ctx.target),
                ..TargetSlot::FRESH
            };
        }
        let in_list = match self.cfg.gate {
            Gate::VisitedStates => ctx.state.is_some_and(|k| !mem.visited.insert(k)),
            Gate::Open => true,
        };
        let mut t = RewardTerms {
            step_penalty: self.cfg.step_penalty,
            ..RewardTerms::ZERO
        };
        let apply = |t: &mut RewardTerms, o: Outcome| match o {
            Outcome::Nothing => t.step_penalty += self.cfg.step_penalty,
            Outcome::Target(v) => t.partial_target += v,
            Outcome::Parent(v) => t.partial_parents += v,
        };
        if !ctx.is_done() {
            if in_list {
                t.step_penalty = 0.0;
                let o = self.partial(mem, ctx, false);
                apply(&mut t, o);
            }
        } else {
            if ctx.succeeded() {
                t.step_penalty = 0.0;
                t.success = self.cfg.success;
                let o = match self.cfg.success_bonus {
                    SuccessBonus::Merged => self.sparse(mem, ctx, true),
                    SuccessBonus::Branch => self.partial(mem, ctx, true),
                };
                apply(&mut t, o);
            }
            mem.clear_objects();
        }
        t
    }

    fn reset(&self, mem: &mut ReferenceMemory) {
        mem.visited.reserve(EPISODE_HEADROOM);
    }
}

//! `reference-code`: the rewards exactly as the reference code pays them (protocol §2.2–2.3),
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

use scene_core::{NUM_OBJECT_TYPES, ObjectType, RoomType};
use serde::{Deserialize, Serialize};

use crate::partial::MAX_OBJECT_INDEX;
use crate::prior::ROW;
use crate::{
    BinaryConfig, RelationPrior, Result, Reward, RewardTerms, Sighting, StepContext, VisitedStates,
};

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

/// The reference's depth factor `max(1 − 0.15·(d − 1), 0)`.
#[inline]
fn ref_depth_factor(d: f32) -> f32 {
    (1.0 - 0.15 * (d - 1.0)).max(0.0)
}

/// What the reference remembers of one object ID.
#[derive(Debug, Clone, Copy)]
struct RefSlot {
    epoch: u32,
    /// In `seen_list`.
    seen: bool,
    /// `seen_bb_init_size_dict` (first-seen area), when set.
    a0: Option<f32>,
    /// `seen_bb_size_dict` (largest area; 0 when absent).
    max_area: f32,
    /// Smallest depth (∞ when absent).
    min_depth: f32,
}

impl RefSlot {
    const FRESH: RefSlot = RefSlot {
        epoch: 0,
        seen: false,
        a0: None,
        max_area: 0.0,
        min_depth: f32::INFINITY,
    };
}

/// The target's entry (`target_ids[0]`).
#[derive(Debug, Clone, Copy)]
struct TargetSlot {
    target: Option<ObjectType>,
    a0: Option<f32>,
    max_area: f32,
    min_depth: f32,
}

impl TargetSlot {
    const FRESH: TargetSlot = TargetSlot {
        target: None,
        a0: None,
        max_area: 0.0,
        min_depth: f32::INFINITY,
    };
}

/// What the reference code remembers: the worker's visited list, and the seen list and
/// per-object tables of the current scene.
///
/// Steps do not allocate: the visited list keeps room for an episode after each reset, and the
/// object table has slots for 256 objects (it grows once for larger indices).
#[derive(Debug, Clone)]
pub struct ReferenceMemory {
    visited: VisitedStates,
    epoch: u32,
    objects: Vec<RefSlot>,
    target: TargetSlot,
    scene: Option<u32>,
}

impl Default for ReferenceMemory {
    fn default() -> Self {
        ReferenceMemory {
            visited: VisitedStates::default(),
            epoch: 1,
            objects: vec![RefSlot::FRESH; crate::DEFAULT_OBJECT_CAPACITY],
            target: TargetSlot::FRESH,
            scene: None,
        }
    }
}

impl ReferenceMemory {
    /// The worker's visited list.
    pub fn visited(&self) -> &VisitedStates {
        &self.visited
    }

    /// Whether object `object` is in the seen list.
    pub fn is_seen(&self, object: u32) -> bool {
        self.slot(object).seen
    }

    /// Clears the seen list and the per-object tables (a Done, or another scene).
    fn clear_objects(&mut self) {
        if self.epoch == u32::MAX {
            self.objects.fill(RefSlot::FRESH);
            self.epoch = 1;
        } else {
            self.epoch += 1;
        }
        self.target = TargetSlot {
            target: self.target.target,
            ..TargetSlot::FRESH
        };
    }

    #[inline]
    fn slot(&self, object: u32) -> RefSlot {
        match self.objects.get(object as usize) {
            Some(s) if s.epoch == self.epoch => *s,
            _ => RefSlot::FRESH,
        }
    }

    #[inline]
    fn slot_mut(&mut self, object: u32) -> &mut RefSlot {
        let i = object as usize;
        if i >= self.objects.len() {
            self.objects
                .resize((i + 1).next_power_of_two(), RefSlot::FRESH);
        }
        let epoch = self.epoch;
        let s = &mut self.objects[i];
        if s.epoch != epoch {
            *s = RefSlot {
                epoch,
                ..RefSlot::FRESH
            };
        }
        s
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
        let mut rows = Vec::with_capacity(RoomType::ALL.len() * N);
        let mut matches = Vec::new();
        for room in RoomType::ALL {
            for t in ObjectType::ALL {
                let parents = prior.parents(room, *t);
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
        let r = self.rows[ctx.room as usize * N + ctx.target as usize];
        if r == u32::MAX {
            return None;
        }
        let base = r as usize * ROW;
        self.matches[base..base + ROW].try_into().ok()
    }

    /// `get_partial_reward`: MJOLNIR's sparse parent reward.
    fn sparse(&self, mem: &mut ReferenceMemory, ctx: &StepContext<'_>, fresh: bool) -> Outcome {
        let Some(row) = self.match_row(ctx) else {
            return Outcome::Nothing;
        };
        let mut best: Option<Candidate> = None;
        for (pos, s) in ctx.sightings.iter().enumerate() {
            let m = row[s.object_type as usize & (ROW - 1)];
            if !s.visible || m.first == u8::MAX || s.object >= MAX_OBJECT_INDEX {
                continue;
            }
            if !fresh && mem.slot(s.object).seen {
                continue;
            }
            // The dict keeps the last matching parent's value at the first one's position.
            let c = Candidate {
                value: m.last_pr,
                key: (m.first, pos),
                object: s.object,
                visible: true,
                measure: 0.0,
            };
            if c.beats(&best) {
                best = Some(c);
            }
        }
        match best {
            None => Outcome::Nothing,
            Some(c) => {
                mem.slot_mut(c.object).seen = true;
                Outcome::Parent(c.value)
            }
        }
    }

    /// `get_partial_reward_dense_bbox`.
    fn dense_bbox(&self, mem: &mut ReferenceMemory, ctx: &StepContext<'_>, fresh: bool) -> Outcome {
        let area = |t: ObjectType| {
            first_of_type(ctx.sightings, t)
                .map(|s| s.box_area)
                .filter(|a| a.is_finite() && *a > 0.0)
                .unwrap_or(0.0)
        };
        let a = area(ctx.target);
        let max = if fresh { 0.0 } else { mem.target.max_area };
        if a > max {
            let a0 = *mem.target.a0.get_or_insert(a);
            mem.target.max_area = a;
            return Outcome::Target(self.cfg.target_factor() * (1.0 - (a0 / a).sqrt()));
        }
        let Some(row) = self.match_row(ctx) else {
            return Outcome::Nothing;
        };
        let mut best: Option<Candidate> = None;
        for (pos, s) in ctx.sightings.iter().enumerate() {
            // The loop updates the largest area at the first matching parent, so a second
            // match no longer qualifies: the first parent's value counts.
            let m = row[s.object_type as usize & (ROW - 1)];
            if m.first == u8::MAX || s.object >= MAX_OBJECT_INDEX {
                continue;
            }
            let (first, pr) = (m.first, m.first_pr);
            let slot = mem.slot(s.object);
            if !fresh && slot.seen {
                continue;
            }
            let a = area(s.object_type);
            let max = if fresh { 0.0 } else { slot.max_area };
            if a > max {
                let slot = mem.slot_mut(s.object);
                let a0 = *slot.a0.get_or_insert(a);
                slot.max_area = a;
                // The winner's k = 1 − √(A0/A) is computed after the loop.
                let c = Candidate {
                    value: pr,
                    key: (first, pos),
                    object: s.object,
                    visible: s.visible,
                    measure: a0 / a,
                };
                if c.beats(&best) {
                    best = Some(c);
                }
            }
        }
        match best {
            None => Outcome::Nothing,
            Some(c) => {
                let full = self.cfg.parent_factor() * c.value;
                if c.visible {
                    mem.slot_mut(c.object).seen = true;
                    Outcome::Parent(full)
                } else {
                    Outcome::Parent(full * (1.0 - c.measure.sqrt()))
                }
            }
        }
    }

    /// `get_partial_reward_dense_depth`.
    fn dense_depth(
        &self,
        mem: &mut ReferenceMemory,
        ctx: &StepContext<'_>,
        fresh: bool,
    ) -> Outcome {
        let depth = |t: ObjectType| {
            first_of_type(ctx.sightings, t)
                .filter(|s| s.box_area > 0.0)
                .map(|s| s.mean_box_depth)
                // No usable depth (NaN, or perception's 0 for a box without valid pixels)
                // counts as out of frame rather than as the nearest possible.
                .filter(|d| *d > 0.0)
                .unwrap_or(f32::INFINITY)
        };
        let d = depth(ctx.target);
        let min = if fresh {
            f32::INFINITY
        } else {
            mem.target.min_depth
        };
        if d < min {
            mem.target.min_depth = d;
            return Outcome::Target(self.cfg.target_factor() * ref_depth_factor(d));
        }
        let Some(row) = self.match_row(ctx) else {
            return Outcome::Nothing;
        };
        let mut best: Option<Candidate> = None;
        for (pos, s) in ctx.sightings.iter().enumerate() {
            // No update inside the loop: the last matching parent's value counts.
            let m = row[s.object_type as usize & (ROW - 1)];
            if m.first == u8::MAX || s.object >= MAX_OBJECT_INDEX {
                continue;
            }
            let (first, last) = (m.first, m.last_pr);
            let slot = mem.slot(s.object);
            if !fresh && slot.seen {
                continue;
            }
            let d = depth(s.object_type);
            let min = if fresh { f32::INFINITY } else { slot.min_depth };
            if d < min {
                let c = Candidate {
                    value: last,
                    key: (first, pos),
                    object: s.object,
                    visible: s.visible,
                    measure: d,
                };
                if c.beats(&best) {
                    best = Some(c);
                }
            }
        }
        match best {
            None => Outcome::Nothing,
            Some(c) => {
                let full = self.cfg.parent_factor() * c.value;
                let slot = mem.slot_mut(c.object);
                if c.measure <= 1.0 {
                    slot.seen = true;
                    Outcome::Parent(full)
                } else {
                    slot.min_depth = c.measure;
                    Outcome::Parent(full * ref_depth_factor(c.measure))
                }
            }
        }
    }

    fn partial(&self, mem: &mut ReferenceMemory, ctx: &StepContext<'_>, fresh: bool) -> Outcome {
        match self.cfg.variant {
            ReferenceVariant::Sparse => self.sparse(mem, ctx, fresh),
            ReferenceVariant::DenseBbox => self.dense_bbox(mem, ctx, fresh),
            ReferenceVariant::DenseDepth => self.dense_depth(mem, ctx, fresh),
        }
    }
}

/// The first sighting of type `t` (AI2-THOR's `objects_bb` has one box list per type).
#[inline]
fn first_of_type(sightings: &[Sighting], t: ObjectType) -> Option<&Sighting> {
    sightings.iter().find(|s| s.object_type == t)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::StateKey;
    use crate::partial::test_util::see;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use scene_core::Action::{self, *};
    use scene_core::ObjectType::*;
    use scene_core::RoomType::{self, *};

    /// Toaster: CounterTop 0.9, DiningTable 0.1; ToiletPaper: Toilet 0.35, Cabinet 0.11;
    /// Spatula: Sink 0.03, CounterTop 0.87, SinkBasin 0.5 (made up, to test the dict order).
    fn prior() -> Arc<RelationPrior> {
        Arc::new(
            RelationPrior::from_entries([
                (Kitchen, Toaster, CounterTop, 0.9),
                (Kitchen, Toaster, DiningTable, 0.1),
                (Bathroom, ToiletPaper, Toilet, 0.35),
                (Bathroom, ToiletPaper, Cabinet, 0.11),
                (Kitchen, Spatula, Sink, 0.03),
                (Kitchen, Spatula, CounterTop, 0.87),
                (Kitchen, Spatula, SinkBasin, 0.5),
            ])
            .unwrap(),
        )
    }

    fn reward(cfg: ReferenceConfig) -> ReferenceReward {
        ReferenceReward::new(cfg, prior()).unwrap()
    }

    fn dense(variant: ReferenceVariant) -> ReferenceReward {
        reward(ReferenceConfig {
            variant,
            ..ReferenceConfig::default()
        })
    }

    fn at(x: i32) -> StateKey {
        StateKey {
            x,
            z: 0,
            rotation: 0,
            horizon: 0,
        }
    }

    /// A scripted step: action, state, sightings, target, room.
    struct Script<'a> {
        r: &'a ReferenceReward,
        m: ReferenceMemory,
        target: ObjectType,
        room: RoomType,
        scene: u32,
    }

    impl<'a> Script<'a> {
        fn new(r: &'a ReferenceReward, target: ObjectType, room: RoomType) -> Self {
            Script {
                r,
                m: r.new_memory(),
                target,
                room,
                scene: 1,
            }
        }

        fn step(
            &mut self,
            action: Action,
            x: i32,
            seen: &[Sighting],
            success: bool,
        ) -> RewardTerms {
            let ctx = StepContext::new(action, self.target, self.room, seen)
                .with_state(at(x))
                .with_scene(self.scene)
                .with_success(success);
            self.r.step(&mut self.m, &ctx)
        }

        fn total(&mut self, action: Action, x: i32, seen: &[Sighting]) -> f32 {
            self.step(action, x, seen, false).total()
        }
    }

    #[test]
    fn substring_matching_on_type_names() {
        let r = reward(ReferenceConfig::default());
        assert!(r.name_matches(Toilet, ToiletPaper));
        assert!(r.name_matches(Toilet, ToiletPaperHanger));
        assert!(r.name_matches(Sink, SinkBasin));
        assert!(r.name_matches(Desk, DeskLamp));
        assert!(r.name_matches(Bathtub, BathtubBasin));
        assert!(r.name_matches(Towel, HandTowel) && r.name_matches(Towel, TowelHolder));
        assert!(!r.name_matches(ToiletPaper, Toilet));
        assert!(r.name_matches(Apple, Apple));
    }

    #[test]
    fn sparse_gate_replace_seen_list_and_success() {
        let r = reward(ReferenceConfig::default());
        let mut s = Script::new(&r, Toaster, Kitchen);
        let counter = [
            see(3, CounterTop, true, 0.3, 1.0),
            see(4, DiningTable, true, 0.2, 2.0),
        ];
        // New state: −0.01 whatever is visible.
        assert_relative_eq!(s.total(MoveAhead, 0, &counter), -0.01);
        // Revisit (a failed move): the partial reward replaces the penalty, one parent per step.
        assert_relative_eq!(s.total(MoveAhead, 0, &counter), 0.9);
        assert_relative_eq!(s.total(RotateLeft, 0, &counter), 0.1);
        // Nothing left unseen: the partial reward is the step penalty.
        assert_relative_eq!(s.total(RotateLeft, 0, &counter), -0.01);
        let t = s.step(RotateLeft, 0, &counter, false);
        assert_relative_eq!(t.step_penalty, -0.01);
        assert_relative_eq!(t.partial(), 0.0);
        // A new episode keeps both the visited list and the seen list.
        r.reset(&mut s.m);
        assert_relative_eq!(s.total(RotateLeft, 0, &counter), -0.01);
        assert!(s.m.is_seen(3) && s.m.visited().contains(at(0)));
        // A successful Done: 5 + max Pr over visible parents with the seen list cleared.
        let t = s.step(Done, 1, &counter, true);
        assert_relative_eq!(t.success, 5.0);
        assert_relative_eq!(t.partial_parents, 0.9);
        assert_relative_eq!(t.total(), 5.9);
        // The Done cleared the seen list and added its state to the visited list.
        assert!(!s.m.is_seen(3));
        assert_relative_eq!(s.total(LookDown, 1, &counter), 0.9);
        // Success with no parent in view: 5 − 0.01.
        let t = s.step(Done, 1, &[see(9, Toaster, true, 0.1, 1.0)], true);
        assert_relative_eq!(t.total(), 4.99);
        // An unsuccessful Done pays the penalty and also clears the seen list.
        assert_relative_eq!(s.total(MoveAhead, 1, &counter), 0.9);
        assert_relative_eq!(s.total(Done, 1, &counter), -0.01);
        assert_relative_eq!(s.total(MoveAhead, 1, &counter), 0.9);
    }

    #[test]
    fn no_state_means_a_closed_gate_and_open_gate_means_every_step() {
        let r = reward(ReferenceConfig::default());
        let mut m = r.new_memory();
        let counter = [see(3, CounterTop, true, 0.3, 1.0)];
        let ctx = StepContext::new(MoveAhead, Toaster, Kitchen, &counter);
        assert_relative_eq!(r.step(&mut m, &ctx).total(), -0.01);
        assert_relative_eq!(r.step(&mut m, &ctx).total(), -0.01);
        let open = reward(ReferenceConfig {
            gate: Gate::Open,
            ..ReferenceConfig::default()
        });
        let mut m = open.new_memory();
        assert_relative_eq!(open.step(&mut m, &ctx).total(), 0.9);
        assert_relative_eq!(open.step(&mut m, &ctx).total(), -0.01);
        // Out-of-range object indices are ignored rather than grow the tables.
        let huge = [see(u32::MAX, CounterTop, true, 0.3, 1.0)];
        let ctx = StepContext::new(MoveAhead, Toaster, Kitchen, &huge);
        assert_relative_eq!(open.step(&mut m, &ctx).total(), -0.01);
    }

    #[test]
    fn sparse_ties_and_substring_quirks() {
        // ToiletPaper's parents: Toilet matches ToiletPaper instances themselves.
        let r = reward(ReferenceConfig {
            gate: Gate::Open,
            ..ReferenceConfig::default()
        });
        let mut s = Script::new(&r, ToiletPaper, Bathroom);
        let seen = [
            see(5, ToiletPaper, true, 0.01, 1.0),
            see(6, Cabinet, true, 0.2, 1.0),
        ];
        assert_relative_eq!(s.total(MoveAhead, 0, &seen), 0.35);
        assert!(s.m.is_seen(5));
        assert_relative_eq!(s.total(MoveAhead, 0, &seen), 0.11);
        // Spatula: a SinkBasin matches Sink (0.03, first) and SinkBasin (0.5, last): the sparse
        // reward keeps the last value; ties go to the earlier dictionary entry.
        let mut s = Script::new(&r, Spatula, Kitchen);
        let seen = [
            see(7, SinkBasin, true, 0.1, 1.0),
            see(2, CounterTop, false, 0.3, 1.0),
        ];
        assert_relative_eq!(s.total(MoveAhead, 0, &seen), 0.5);
        let twins = [
            see(8, SinkBasin, true, 0.1, 1.0),
            see(9, SinkBasin, true, 0.1, 1.0),
        ];
        s.total(MoveAhead, 0, &twins);
        assert!(s.m.is_seen(8) && !s.m.is_seen(9));
    }

    #[test]
    fn dense_bbox_by_hand() {
        let r = dense(ReferenceVariant::DenseBbox);
        let mut s = Script::new(&r, Toaster, Kitchen);
        s.total(MoveAhead, 0, &[]);
        // The toaster's first sighting pays 0, replacing the penalty.
        let t = s.step(RotateLeft, 0, &[see(1, Toaster, false, 0.04, 3.0)], false);
        assert_relative_eq!(t.total(), 0.0);
        assert_relative_eq!(t.step_penalty, 0.0);
        // Larger: 5 · (1 − √(0.04/0.16)) = 2.5.
        assert_relative_eq!(
            s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.16, 2.0)]),
            2.5
        );
        // Smaller: the parents. Counter tops 3 (not visible) and 4 (visible) share the first
        // box of their type (0.09): both qualify, both take A0 = 0.09, the first (3) wins with
        // k = 0 since it is not visible.
        let frame = [
            see(1, Toaster, false, 0.1, 2.0),
            see(3, CounterTop, false, 0.09, 3.0),
            see(4, CounterTop, true, 0.25, 1.0),
        ];
        assert_relative_eq!(s.total(RotateLeft, 0, &frame), 0.0);
        // The counter tops grow to 0.36: k = 1 − √(0.25) = 0.5; counter top 3 is not visible,
        // so it pays 10 · 0.9 · 0.5.
        let frame = [
            see(1, Toaster, false, 0.1, 2.0),
            see(3, CounterTop, false, 0.36, 3.0),
            see(4, CounterTop, true, 0.5, 1.0),
        ];
        assert_relative_eq!(s.total(RotateLeft, 0, &frame), 4.5, epsilon = 1e-5);
        // Now only counter top 4 is in frame, visible, larger: 10 · Pr, and it joins the list.
        let frame = [see(4, CounterTop, true, 0.49, 1.0)];
        assert_relative_eq!(s.total(RotateLeft, 0, &frame), 9.0, epsilon = 1e-5);
        assert!(s.m.is_seen(4));
        // Success (merged bonus): 5 + sparse.
        let t = s.step(Done, 0, &frame, true);
        assert_relative_eq!(t.total(), 5.9, epsilon = 1e-5);
        // The Done cleared the tables: the toaster's first sighting again pays 0.
        assert_relative_eq!(
            s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.16, 2.0)]),
            0.0
        );
    }

    #[test]
    fn dense_bbox_branch_bonus_and_legacy_tenth() {
        let r = reward(ReferenceConfig {
            variant: ReferenceVariant::DenseBbox,
            success_bonus: SuccessBonus::Branch,
            legacy_tenth: true,
            ..ReferenceConfig::default()
        });
        let mut s = Script::new(&r, Toaster, Kitchen);
        s.total(MoveAhead, 0, &[]);
        assert_relative_eq!(
            s.total(RotateLeft, 0, &[see(1, Toaster, true, 0.04, 3.0)]),
            0.0
        );
        // Legacy factor: 0.5 · (1 − √(0.04/0.16)).
        assert_relative_eq!(
            s.total(RotateLeft, 0, &[see(1, Toaster, true, 0.16, 2.0)]),
            0.25
        );
        // Branch bonus: the largest area is cleared but A0 kept: 5 + 0.5 · (1 − √(0.04/0.09)).
        let t = s.step(Done, 0, &[see(1, Toaster, true, 0.09, 2.0)], true);
        assert_relative_eq!(t.partial_target, 0.5 / 3.0, epsilon = 1e-6);
        assert_relative_eq!(t.total(), 5.0 + 0.5 / 3.0, epsilon = 1e-6);
        // The quirk of the branch bonus: A0 is kept while the largest area is cleared, so a
        // box smaller than at first sight pays less than 5: 5 + 0.5 · (1 − √(0.04/0.01)).
        s.total(MoveAhead, 0, &[see(1, Toaster, true, 0.04, 3.0)]);
        s.total(MoveAhead, 0, &[see(1, Toaster, true, 0.09, 3.0)]);
        let t = s.step(Done, 0, &[see(1, Toaster, true, 0.01, 3.0)], true);
        assert_relative_eq!(t.total(), 4.5, epsilon = 1e-6);
        // Legacy parents pay Pr (not 10·Pr) when visible.
        s.total(MoveAhead, 1, &[]);
        let t = s.step(MoveAhead, 1, &[see(4, CounterTop, true, 0.2, 1.0)], false);
        assert_relative_eq!(t.total(), 0.9);
    }

    #[test]
    fn dense_depth_by_hand() {
        let r = dense(ReferenceVariant::DenseDepth);
        let mut s = Script::new(&r, Toaster, Kitchen);
        s.total(MoveAhead, 0, &[]);
        // Target at 3 m: 5 · (1 − 0.15 · 2) = 3.5; at 0.5 m: 5 · 1.075 = 5.375 (above 5).
        assert_relative_eq!(
            s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.01, 3.0)]),
            3.5
        );
        assert_relative_eq!(
            s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.01, 4.0)]),
            -0.01
        );
        assert_relative_eq!(
            s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.01, 0.5)]),
            5.375
        );
        // Target out of frame: parents. Counter top at 3 m: 10 · 0.9 · 0.7.
        let far = [see(4, CounterTop, false, 0.2, 3.0)];
        assert_relative_eq!(s.total(RotateLeft, 0, &far), 6.3, epsilon = 1e-5);
        assert_relative_eq!(s.total(RotateLeft, 0, &far), -0.01);
        // Within 1 m (visible or not): the full 10 · Pr, and it joins the seen list.
        let near = [see(4, CounterTop, false, 0.2, 0.8)];
        assert_relative_eq!(s.total(RotateLeft, 0, &near), 9.0, epsilon = 1e-5);
        assert!(s.m.is_seen(4));
        assert_relative_eq!(s.total(RotateLeft, 0, &near), -0.01);
        // Branch bonus with depth: 5 + 5 · f(d_target).
        let branch = reward(ReferenceConfig {
            variant: ReferenceVariant::DenseDepth,
            success_bonus: SuccessBonus::Branch,
            ..ReferenceConfig::default()
        });
        let mut s = Script::new(&branch, Toaster, Kitchen);
        s.total(MoveAhead, 0, &[see(1, Toaster, true, 0.01, 1.0)]);
        let t = s.step(Done, 0, &[see(1, Toaster, true, 0.01, 1.0)], true);
        assert_relative_eq!(t.total(), 10.0);
    }

    #[test]
    fn dense_depth_keeps_the_last_matching_parents_value() {
        let r = reward(ReferenceConfig {
            variant: ReferenceVariant::DenseDepth,
            gate: Gate::Open,
            ..ReferenceConfig::default()
        });
        let mut s = Script::new(&r, Spatula, Kitchen);
        // SinkBasin matches Sink (0.03) then SinkBasin (0.5): the depth loop keeps 0.5.
        assert_relative_eq!(
            s.total(MoveAhead, 0, &[see(7, SinkBasin, true, 0.1, 1.0)]),
            5.0
        );
        let bbox = reward(ReferenceConfig {
            variant: ReferenceVariant::DenseBbox,
            gate: Gate::Open,
            ..ReferenceConfig::default()
        });
        let mut s = Script::new(&bbox, Spatula, Kitchen);
        // The bbox loop keeps the first (0.03) because it updates the largest area in between.
        assert_relative_eq!(
            s.total(MoveAhead, 0, &[see(7, SinkBasin, true, 0.1, 1.0)]),
            0.3,
            epsilon = 1e-6
        );
    }

    #[test]
    fn an_episode_of_new_states_does_not_grow_the_visited_list() {
        // `step` must not allocate: after a reset, an episode of up to EPISODE_HEADROOM new
        // states fits in the visited list as it is, however many episodes came before.
        let r = reward(ReferenceConfig::default());
        let mut m = r.new_memory();
        let frame = [see(3, CounterTop, true, 0.3, 1.0)];
        for episode in 0..6i32 {
            r.reset(&mut m);
            let capacity = m.visited().capacity();
            for i in 0..EPISODE_HEADROOM as i32 {
                let ctx =
                    StepContext::new(MoveAhead, Toaster, Kitchen, &frame).with_state(StateKey {
                        x: i,
                        z: episode,
                        rotation: 0,
                        horizon: 0,
                    });
                r.step(&mut m, &ctx);
            }
            assert_eq!(m.visited().capacity(), capacity, "episode {episode}");
            assert_eq!(m.visited().len(), (episode as usize + 1) * EPISODE_HEADROOM);
        }
    }

    #[test]
    fn dense_depth_ignores_unknown_depths() {
        // A box whose depth is unknown (perception's 0) is not the nearest possible box: it
        // counts as not in frame, so the parents get their turn and the target's minimum stays.
        let r = reward(ReferenceConfig {
            variant: ReferenceVariant::DenseDepth,
            gate: Gate::Open,
            ..ReferenceConfig::default()
        });
        let mut s = Script::new(&r, Toaster, Kitchen);
        let frame = [
            see(1, Toaster, false, 0.01, 0.0),
            see(4, CounterTop, false, 0.2, 3.0),
        ];
        assert_relative_eq!(s.total(MoveAhead, 0, &frame), 6.3, epsilon = 1e-5);
        assert_relative_eq!(
            s.total(MoveAhead, 0, &[see(1, Toaster, false, 0.01, 3.0)]),
            3.5
        );
    }

    #[test]
    fn tables_persist_within_a_scene_but_not_across_scenes() {
        let r = reward(ReferenceConfig {
            gate: Gate::Open,
            ..ReferenceConfig::default()
        });
        let mut s = Script::new(&r, Toaster, Kitchen);
        let counter = [see(3, CounterTop, true, 0.3, 1.0)];
        assert_relative_eq!(s.total(MoveAhead, 0, &counter), 0.9);
        r.reset(&mut s.m);
        assert_relative_eq!(s.total(MoveAhead, 0, &counter), -0.01, epsilon = 1e-6);
        r.reset(&mut s.m);
        s.scene = 2;
        assert_relative_eq!(s.total(MoveAhead, 0, &counter), 0.9);
    }

    fn variant() -> impl Strategy<Value = ReferenceConfig> {
        (0..3usize, any::<bool>(), any::<bool>(), any::<bool>()).prop_map(
            |(v, branch, open, legacy)| ReferenceConfig {
                variant: [
                    ReferenceVariant::Sparse,
                    ReferenceVariant::DenseBbox,
                    ReferenceVariant::DenseDepth,
                ][v],
                success_bonus: if branch {
                    SuccessBonus::Branch
                } else {
                    SuccessBonus::Merged
                },
                gate: if open {
                    Gate::Open
                } else {
                    Gate::VisitedStates
                },
                legacy_tenth: legacy,
                ..ReferenceConfig::default()
            },
        )
    }

    proptest! {
        #[test]
        fn reference_is_finite_bounded_and_gated(
            cfg in variant(),
            steps in proptest::collection::vec((0usize..6, 0i32..4, crate::partial::test_util::arb_frame(), any::<bool>()), 1..40),
        ) {
            let r = reward(cfg);
            let mut m = r.new_memory();
            let mut visited = std::collections::BTreeSet::new();
            for (a, x, frame, success) in &steps {
                let action = Action::ALL[*a];
                let success = *success && action == Done;
                let ctx = StepContext::new(action, Toaster, Kitchen, frame)
                    .with_state(at(*x))
                    .with_success(success);
                let t = r.step(&mut m, &ctx);
                let new_state = visited.insert(*x);
                prop_assert!(t.total().is_finite());
                // Bounded: 5 · 1.15 for the target, 10 · 0.9 for a parent, plus the success.
                prop_assert!(t.partial_target <= 5.75 + 1e-5 && t.partial_parents <= 9.0 + 1e-5);
                // Negative values only come from the branch bonus, where A can be below A0.
                if !(success && cfg.success_bonus == SuccessBonus::Branch) {
                    prop_assert!(t.partial_target >= 0.0 && t.partial_parents >= 0.0);
                }
                prop_assert!(t.partial_target.abs() < 1e-7 || t.partial_parents.abs() < 1e-7);
                if success {
                    prop_assert!((t.success - 5.0).abs() < 1e-6);
                } else {
                    prop_assert!(t.success.abs() < 1e-7);
                    if action == Done || (new_state && cfg.gate == Gate::VisitedStates) {
                        // Closed gate: exactly the step penalty.
                        prop_assert!((t.total() + 0.01).abs() < 1e-6);
                    }
                }
            }
            // Reset forgets nothing of the visited list.
            r.reset(&mut m);
            if cfg.gate == Gate::VisitedStates {
                prop_assert_eq!(m.visited().len(), visited.len());
            }
        }

        /// `sparse` pays each parent instance at most once between two Dones (MJOLNIR's
        /// `seen_list`), whatever the gate and however long the episode, resets included.
        #[test]
        fn sparse_pays_each_parent_instance_at_most_once_between_dones(
            open in any::<bool>(),
            steps in proptest::collection::vec((0usize..5, 0i32..3, crate::partial::test_util::arb_frame(), any::<bool>()), 1..60),
        ) {
            let r = reward(ReferenceConfig {
                gate: if open { Gate::Open } else { Gate::VisitedStates },
                ..ReferenceConfig::default()
            });
            let mut m = r.new_memory();
            let mut payments = 0usize;
            let mut eligible = std::collections::BTreeSet::new();
            for (a, x, frame, reset) in &steps {
                if *reset {
                    r.reset(&mut m);
                }
                for s in frame {
                    if s.visible && matches!(s.object_type, CounterTop | DiningTable) {
                        eligible.insert(s.object);
                    }
                }
                let ctx = StepContext::new(Action::ALL[*a], Toaster, Kitchen, frame).with_state(at(*x));
                let t = r.step(&mut m, &ctx);
                if t.partial_parents > 0.0 {
                    payments += 1;
                    // The instance paid is in the seen list from now on.
                    let paid: Vec<u32> = frame.iter().map(|s| s.object).filter(|o| m.is_seen(*o)).collect();
                    prop_assert!(!paid.is_empty());
                }
                prop_assert!(payments <= eligible.len(), "{} payments for {} instances", payments, eligible.len());
            }
        }
    }
}

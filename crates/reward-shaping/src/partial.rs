//! The machinery shared by the paper's partial rewards (`parent`, `depth`, `area`): which
//! sightings count, how a closeness value is paid out over an episode, and the per-object
//! memory.
//!
//! For each object in frame that is the target (weight 1) or a parent of the target (weight
//! Pr(t | p) from the [`RelationPrior`]), a value `R_t · weight · k'(·)` is computed, and the
//! [`Payout`] rule decides how much of it this step pays. Partial rewards are evaluated on
//! every step but Done: Done does not move the agent, so its frame is the previous step's, and
//! the success reward is what Done is for.

use std::sync::Arc;

use scene_core::{ObjectType, RoomType};
use serde::{Deserialize, Serialize};

use crate::error::{finite, non_negative};
use crate::prior::ROW;
use crate::{BinaryConfig, RelationPrior, Result, RewardTerms, Sighting, StepContext};

/// How a partial reward is paid out over an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Payout {
    /// Pay the full value `k'(d)` each time the object's distance (depth) or box area reaches
    /// a new best for the episode; the first sighting is a new best. The reference code's
    /// rule (protocol §2.3). For the distance-free `parent` reward this is paying once.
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

/// What `k'(·)/k` depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Closeness {
    /// 1: MJOLNIR's distance-free parent reward.
    Constant,
    /// `clamp(m·d + c, 0, 1)` with `d` the mean box depth.
    Depth { m: f32, c: f32 },
    /// `clamp(1 − sqrt(A1 / A2), 0, 1)` with `A1` the first-seen and `A2` the current box area.
    Area,
}

impl Closeness {
    /// `k'/k` for quantity `q` with first-seen area `first_area`.
    #[inline]
    pub(crate) fn factor(self, q: f32, first_area: f32) -> f32 {
        match self {
            Closeness::Constant => ConstM.factor(q, first_area),
            Closeness::Depth { m, c } => DepthM { m, c }.factor(q, first_area),
            Closeness::Area => AreaM.factor(q, first_area),
        }
    }
}

/// A closeness, monomorphised so the per-sighting loop has no dispatch.
trait Measure: Copy {
    /// The best value of a fresh object, worse than any valid quantity.
    const FRESH_BEST: f32;
    /// The measured quantity of `s` (meaningless when not [`Measure::valid`]).
    fn quantity(s: &Sighting) -> f32;
    /// Whether the quantity is usable.
    fn valid(q: f32) -> bool;
    /// `k'/k`.
    fn factor(self, q: f32, first_area: f32) -> f32;
    /// Whether `q` improves on `best`.
    fn better(q: f32, best: f32) -> bool;
    /// The measure of `c` (only called with the matching variant).
    fn of(c: Closeness) -> Self;
}

/// [`Closeness::Constant`]: the quantity is 0, so the first sighting is the only "new best".
#[derive(Debug, Clone, Copy)]
struct ConstM;

impl Measure for ConstM {
    const FRESH_BEST: f32 = f32::INFINITY;
    #[inline(always)]
    fn quantity(_: &Sighting) -> f32 {
        0.0
    }
    #[inline(always)]
    fn valid(_: f32) -> bool {
        true
    }
    #[inline(always)]
    fn factor(self, _: f32, _: f32) -> f32 {
        1.0
    }
    #[inline(always)]
    fn better(q: f32, best: f32) -> bool {
        q < best
    }
    #[inline(always)]
    fn of(_: Closeness) -> Self {
        ConstM
    }
}

/// [`Closeness::Depth`].
#[derive(Debug, Clone, Copy)]
struct DepthM {
    m: f32,
    c: f32,
}

impl Measure for DepthM {
    const FRESH_BEST: f32 = f32::INFINITY;
    #[inline(always)]
    fn quantity(s: &Sighting) -> f32 {
        s.mean_box_depth
    }
    #[inline(always)]
    fn valid(q: f32) -> bool {
        // Two comparisons, both false for NaN. A real surface is never at depth 0: 0 is
        // perception's "no valid depth pixel in the box" (noise), and must not pay the most.
        q > 0.0 && q < f32::INFINITY
    }
    #[inline(always)]
    fn factor(self, q: f32, _: f32) -> f32 {
        (self.m * q + self.c).clamp(0.0, 1.0)
    }
    #[inline(always)]
    fn better(q: f32, best: f32) -> bool {
        q < best
    }
    #[inline(always)]
    fn of(c: Closeness) -> Self {
        match c {
            Closeness::Depth { m, c } => DepthM { m, c },
            // Never selected for another closeness; a constant factor of 1 if it were.
            _ => DepthM { m: 0.0, c: 1.0 },
        }
    }
}

/// [`Closeness::Area`].
#[derive(Debug, Clone, Copy)]
struct AreaM;

impl Measure for AreaM {
    const FRESH_BEST: f32 = 0.0;
    #[inline(always)]
    fn quantity(s: &Sighting) -> f32 {
        s.box_area
    }
    #[inline(always)]
    fn valid(q: f32) -> bool {
        q > 0.0 && q < f32::INFINITY
    }
    #[inline(always)]
    fn factor(self, q: f32, first_area: f32) -> f32 {
        (1.0 - (first_area / q).sqrt()).clamp(0.0, 1.0)
    }
    #[inline(always)]
    fn better(q: f32, best: f32) -> bool {
        q > best
    }
    #[inline(always)]
    fn of(_: Closeness) -> Self {
        AreaM
    }
}

/// The step loop of one configuration, monomorphised.
type StepFn = fn(&PartialSpec, &mut ObjectMemory, &StepContext<'_>) -> (f32, f32);

fn run<M: Measure, const SUM: bool, const P: u8>(
    spec: &PartialSpec,
    mem: &mut ObjectMemory,
    ctx: &StepContext<'_>,
) -> (f32, f32) {
    let m = M::of(spec.closeness);
    if SUM {
        spec.sum::<M, P>(m, mem, ctx)
    } else {
        spec.max::<M, P>(m, mem, ctx)
    }
}

fn select<M: Measure>(aggregate: Aggregate, payout: Payout) -> StepFn {
    match (aggregate, payout) {
        (Aggregate::Sum, Payout::NewBest) => run::<M, true, NEW_BEST>,
        (Aggregate::Sum, Payout::Increment) => run::<M, true, INCREMENT>,
        (Aggregate::Sum, Payout::FirstSight) => run::<M, true, FIRST_SIGHT>,
        (Aggregate::Sum, Payout::EveryStep) => run::<M, true, EVERY_STEP>,
        (Aggregate::Max, Payout::NewBest) => run::<M, false, NEW_BEST>,
        (Aggregate::Max, Payout::Increment) => run::<M, false, INCREMENT>,
        (Aggregate::Max, Payout::FirstSight) => run::<M, false, FIRST_SIGHT>,
        (Aggregate::Max, Payout::EveryStep) => run::<M, false, EVERY_STEP>,
    }
}

const NEW_BEST: u8 = 0;
const INCREMENT: u8 = 1;
const FIRST_SIGHT: u8 = 2;
const EVERY_STEP: u8 = 3;

/// What payout rule `P` pays for `value`, given whether the measurement improved and the
/// largest value paid so far (−1 when nothing was paid yet).
#[inline(always)]
fn pay<const P: u8>(value: f32, improved: bool, paid: f32) -> f32 {
    match P {
        NEW_BEST => {
            if improved {
                value
            } else {
                0.0
            }
        }
        INCREMENT => (value - paid.max(0.0)).max(0.0),
        FIRST_SIGHT => {
            if paid < 0.0 {
                value
            } else {
                0.0
            }
        }
        _ => value,
    }
}

/// Sightings of objects with this index or a larger one are ignored by the per-object rewards
/// (a bound on the memory an out-of-range index could make a table grow to).
pub const MAX_OBJECT_INDEX: u32 = 1 << 16;

/// Default number of object slots of an [`ObjectMemory`] (iTHOR scenes have at most 90
/// objects).
pub const DEFAULT_OBJECT_CAPACITY: usize = 256;

/// What a per-object reward remembers of each object instance within an episode.
///
/// A dense table indexed by the instance index, cleared in O(1) by bumping an epoch. Steps do
/// not allocate while object indices stay below [`ObjectMemory::capacity`]
/// ([`DEFAULT_OBJECT_CAPACITY`] by default); a larger index grows the table once, and the
/// grown table is kept across resets.
#[derive(Debug, Clone)]
pub struct ObjectMemory {
    epoch: u32,
    slots: Vec<Slot>,
}

/// One object's entry; valid iff `epoch` equals the memory's.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    epoch: u32,
    /// Box area at the first sighting that counted.
    first_area: f32,
    /// Best depth (smallest) or area (largest) paid for, or the measure's `FRESH_BEST`.
    best: f32,
    /// Largest value paid (or chosen to be paid) so far; −1 when none.
    paid: f32,
}

impl Default for ObjectMemory {
    fn default() -> Self {
        Self::with_capacity(DEFAULT_OBJECT_CAPACITY)
    }
}

impl ObjectMemory {
    /// An empty memory with slots for objects `0..capacity`.
    pub fn with_capacity(capacity: usize) -> Self {
        ObjectMemory {
            epoch: 1,
            slots: vec![Slot::default(); capacity.max(1)],
        }
    }

    /// The number of object slots (indices at or above it grow the table).
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// Forgets every object, keeping the table.
    pub fn clear(&mut self) {
        if self.epoch == u32::MAX {
            self.slots.fill(Slot::default());
            self.epoch = 1;
        } else {
            self.epoch += 1;
        }
    }

    /// Whether object `object` has been seen (by a sighting that counts) since the last clear.
    pub fn has_seen(&self, object: u32) -> bool {
        self.slots
            .get(object as usize)
            .is_some_and(|s| s.epoch == self.epoch)
    }

    /// Makes room for object index `object`.
    #[cold]
    fn grow(&mut self, object: usize) {
        self.slots
            .resize((object + 1).next_power_of_two(), Slot::default());
    }

    /// The entry of `object` as seen now: its slot, or a fresh one with first area `area`.
    #[inline(always)]
    fn read<M: Measure>(&mut self, object: u32, area: f32) -> (usize, Slot) {
        let o = object as usize;
        if o >= self.slots.len() {
            self.grow(o);
        }
        let old = self.slots[o];
        let slot = if old.epoch == self.epoch {
            old
        } else {
            Slot {
                epoch: self.epoch,
                first_area: area,
                best: M::FRESH_BEST,
                paid: -1.0,
            }
        };
        (o, slot)
    }

    /// The first-seen area of `object`, recording `area` if it is new.
    #[cfg(test)]
    fn first_area(&mut self, object: u32, area: f32) -> f32 {
        let (o, slot) = self.read::<AreaM>(object, area);
        self.slots[o] = slot;
        slot.first_area
    }
}

/// A fully specified partial reward.
#[derive(Debug, Clone)]
pub(crate) struct PartialSpec {
    /// The step loop for `closeness`, `payout` and `aggregate`.
    run: StepFn,
    /// `R_t · k`.
    pub(crate) scale: f32,
    pub(crate) closeness: Closeness,
    pub(crate) aggregate: Aggregate,
    pub(crate) sighting: SightingRule,
    /// Pay only objects whose mean box depth is at most this (metres).
    pub(crate) max_distance: Option<f32>,
    /// `(room, target, type)` → the weight of a sighting of `type`: 1 for the target (if
    /// counted), Pr(target | type) for a parent (if counted), else 0; see [`weight_table`].
    pub(crate) weights: Arc<[f32]>,
}

/// The dense weight table of a [`PartialSpec`]: per `(room, target)` a row of [`ROW`] weights,
/// so the per-sighting test is one load.
pub(crate) fn weight_table(prior: &RelationPrior, target: bool, parents: bool) -> Arc<[f32]> {
    let n = scene_core::NUM_OBJECT_TYPES;
    let mut w = vec![0.0f32; RoomType::ALL.len() * n * ROW];
    for room in RoomType::ALL {
        for t in ObjectType::ALL {
            let base = (room as usize * n + *t as usize) * ROW;
            if parents {
                w[base..base + ROW].copy_from_slice(prior.row(room, *t));
            }
            w[base + *t as usize] = if target { 1.0 } else { 0.0 };
        }
    }
    w.into()
}

/// The per-step constants of a [`PartialSpec`].
#[derive(Clone, Copy)]
struct Frame<'a> {
    row: &'a [f32; ROW],
    target: usize,
    need_visible: bool,
    max_distance: f32,
}

impl Frame<'_> {
    /// The weight of `s` if it counts (1 for the target, Pr for a parent), its quantity, and
    /// whether it is the target.
    #[inline(always)]
    fn weigh<M: Measure>(&self, s: &Sighting) -> Option<(f32, f32, bool)> {
        let t = s.object_type as usize;
        let w = self.row[t & (ROW - 1)];
        // Most objects in frame are neither the target nor a parent: test that first.
        if w <= 0.0 {
            return None;
        }
        let is_target = t == self.target;
        let q = M::quantity(s);
        // Unknown depths (NaN, or perception's 0) fail the distance test when a threshold is
        // set.
        let near = self.max_distance == f32::INFINITY
            || (s.mean_box_depth > 0.0 && s.mean_box_depth <= self.max_distance);
        let counts =
            (s.visible || !self.need_visible) && M::valid(q) && near && s.object < MAX_OBJECT_INDEX;
        counts.then_some((w, q, is_target))
    }
}

/// Calls `f` with each sighting that counts, in order.
#[inline(always)]
fn for_each_counted<M: Measure>(
    frame: &Frame<'_>,
    sightings: &[Sighting],
    mut f: impl FnMut(&Sighting, f32, f32, bool),
) {
    for s in sightings {
        if let Some((w, q, is_target)) = frame.weigh::<M>(s) {
            f(s, w, q, is_target);
        }
    }
}

impl PartialSpec {
    /// A spec; `weights` from [`weight_table`].
    pub(crate) fn new(
        scale: f32,
        closeness: Closeness,
        payout: Payout,
        aggregate: Aggregate,
        sighting: SightingRule,
        max_distance: Option<f32>,
        weights: Arc<[f32]>,
    ) -> Self {
        let run = match closeness {
            Closeness::Constant => select::<ConstM>(aggregate, payout),
            Closeness::Depth { .. } => select::<DepthM>(aggregate, payout),
            Closeness::Area => select::<AreaM>(aggregate, payout),
        };
        PartialSpec {
            run,
            scale,
            closeness,
            aggregate,
            sighting,
            max_distance,
            weights,
        }
    }

    #[inline(always)]
    fn frame<'a>(&'a self, ctx: &StepContext<'_>) -> Frame<'a> {
        let base = (ctx.room as usize * scene_core::NUM_OBJECT_TYPES + ctx.target as usize) * ROW;
        Frame {
            row: self.weights[base..base + ROW]
                .try_into()
                .expect("the weight table holds whole rows"),
            target: ctx.target as usize,
            need_visible: self.sighting == SightingRule::Visible,
            max_distance: self.max_distance.unwrap_or(f32::INFINITY),
        }
    }

    /// The partial terms `(target, parents)` of one step; updates `mem`.
    #[inline]
    pub(crate) fn step(&self, mem: &mut ObjectMemory, ctx: &StepContext<'_>) -> (f32, f32) {
        if ctx.is_done() {
            return (0.0, 0.0);
        }
        (self.run)(self, mem, ctx)
    }

    /// The updated slot and the payment of a counted sighting.
    #[inline(always)]
    fn evaluate<M: Measure, const P: u8>(&self, m: M, slot: Slot, w: f32, q: f32) -> (Slot, f32) {
        let value = self.scale * w * m.factor(q, slot.first_area);
        let improved = M::better(q, slot.best);
        let paid = pay::<P>(value, improved, slot.paid);
        let next = Slot {
            best: if improved { q } else { slot.best },
            // Both are finite: a plain comparison, without `max`'s NaN handling.
            paid: if value > slot.paid { value } else { slot.paid },
            ..slot
        };
        (next, paid)
    }

    /// Every counted object pays its own amount.
    #[inline(always)]
    fn sum<M: Measure, const P: u8>(
        &self,
        m: M,
        mem: &mut ObjectMemory,
        ctx: &StepContext<'_>,
    ) -> (f32, f32) {
        let f = self.frame(ctx);
        let (mut target, mut parents) = (0.0, 0.0);
        for_each_counted::<M>(&f, ctx.sightings, |s, w, q, is_target| {
            let (o, slot) = mem.read::<M>(s.object, s.box_area);
            let (next, paid) = self.evaluate::<M, P>(m, slot, w, q);
            mem.slots[o] = next;
            if is_target {
                target += paid;
            } else {
                parents += paid;
            }
        });
        (target, parents)
    }

    /// Only the largest payment is paid and recorded; the other counted objects only record
    /// their first sighting.
    #[inline(always)]
    fn max<M: Measure, const P: u8>(
        &self,
        m: M,
        mem: &mut ObjectMemory,
        ctx: &StepContext<'_>,
    ) -> (f32, f32) {
        let f = self.frame(ctx);
        let mut best: Option<(usize, Slot, f32, bool)> = None;
        for_each_counted::<M>(&f, ctx.sightings, |s, w, q, is_target| {
            let (o, slot) = mem.read::<M>(s.object, s.box_area);
            let (next, paid) = self.evaluate::<M, P>(m, slot, w, q);
            // The first sighting fixes A1 whether or not the object is paid now.
            mem.slots[o] = slot;
            if best.is_none_or(|b| paid > b.2) {
                best = Some((o, next, paid, is_target));
            }
        });
        match best {
            Some((o, next, paid, is_target)) => {
                mem.slots[o] = next;
                if is_target { (paid, 0.0) } else { (0.0, paid) }
            }
            None => (0.0, 0.0),
        }
    }

    /// `Φ`: the aggregate of `R_t · weight · closeness` over the counted objects in view;
    /// records first-seen areas in `mem`.
    #[inline]
    pub(crate) fn potential(&self, mem: &mut ObjectMemory, ctx: &StepContext<'_>) -> f32 {
        match self.closeness {
            Closeness::Constant => self.potential_with(ConstM, mem, ctx),
            Closeness::Depth { m, c } => self.potential_with(DepthM { m, c }, mem, ctx),
            Closeness::Area => self.potential_with(AreaM, mem, ctx),
        }
    }

    #[inline(always)]
    fn potential_with<M: Measure>(
        &self,
        m: M,
        mem: &mut ObjectMemory,
        ctx: &StepContext<'_>,
    ) -> f32 {
        let f = self.frame(ctx);
        let mut phi = 0.0f32;
        for_each_counted::<M>(&f, ctx.sightings, |s, w, q, _| {
            let (o, slot) = mem.read::<M>(s.object, s.box_area);
            mem.slots[o] = slot;
            let v = self.scale * w * m.factor(q, slot.first_area);
            phi = match self.aggregate {
                Aggregate::Sum => phi + v,
                Aggregate::Max => phi.max(v),
            };
        });
        phi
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

#[cfg(test)]
pub(crate) mod test_util {
    //! Helpers for the tests of the partial rewards.

    use std::sync::Arc;

    use scene_core::Action;
    use scene_core::ObjectType::{self, *};
    use scene_core::RoomType::*;

    use crate::{RelationPrior, Sighting, StepContext};

    /// A kitchen prior: Toaster has CounterTop 0.9, DiningTable 0.1; Mug has CounterTop 0.35,
    /// Sink 0.21.
    pub(crate) fn kitchen_prior() -> Arc<RelationPrior> {
        Arc::new(
            RelationPrior::from_entries([
                (Kitchen, Toaster, CounterTop, 0.9),
                (Kitchen, Toaster, DiningTable, 0.1),
                (Kitchen, Mug, CounterTop, 0.35),
                (Kitchen, Mug, Sink, 0.21),
            ])
            .unwrap(),
        )
    }

    /// A sighting.
    pub(crate) fn see(
        object: u32,
        t: ObjectType,
        visible: bool,
        area: f32,
        depth: f32,
    ) -> Sighting {
        Sighting {
            object,
            object_type: t,
            visible,
            box_area: area,
            mean_box_depth: depth,
        }
    }

    /// A MoveAhead context in a kitchen with target Toaster.
    pub(crate) fn toaster_step(sightings: &[Sighting]) -> StepContext<'_> {
        StepContext::new(Action::MoveAhead, Toaster, Kitchen, sightings)
    }

    /// The types of the generated objects: object `i` has type `TYPES[i % 6]` (the target
    /// Toaster, its parents CounterTop and DiningTable, and unrelated types).
    pub(crate) const TYPES: [ObjectType; 6] =
        [Toaster, CounterTop, DiningTable, Apple, Fridge, CounterTop];

    /// Pr(Toaster | type of object `i`) under [`kitchen_prior`], 1 for the target.
    pub(crate) fn weight_of(object: u32) -> f32 {
        match TYPES[object as usize % TYPES.len()] {
            Toaster => 1.0,
            CounterTop => 0.9,
            DiningTable => 0.1,
            _ => 0.0,
        }
    }

    /// One step's sightings: up to 8 distinct objects of `0..12`, sorted by index.
    pub(crate) fn arb_frame() -> impl Strategy<Value = Vec<Sighting>> {
        proptest::collection::btree_map(
            0u32..12,
            (any::<bool>(), 0.001f32..=1.0, 0.0f32..10.0),
            0..=8,
        )
        .prop_map(|m| {
            m.into_iter()
                .map(|(o, (visible, area, depth))| {
                    see(o, TYPES[o as usize % TYPES.len()], visible, area, depth)
                })
                .collect()
        })
    }

    /// An episode of 1 to 30 frames.
    pub(crate) fn arb_episode() -> impl Strategy<Value = Vec<Vec<Sighting>>> {
        proptest::collection::vec(arb_frame(), 1..30)
    }

    use proptest::prelude::*;
}

#[cfg(test)]
mod tests {
    use super::test_util::*;
    use super::*;
    use approx::assert_relative_eq;
    use scene_core::ObjectType::*;

    fn spec(closeness: Closeness, payout: Payout, aggregate: Aggregate) -> PartialSpec {
        PartialSpec::new(
            0.5,
            closeness,
            payout,
            aggregate,
            SightingRule::InFrame,
            None,
            weight_table(&kitchen_prior(), true, true),
        )
    }

    #[test]
    fn closeness_factors() {
        let d = Closeness::Depth { m: -0.15, c: 1.0 };
        assert_relative_eq!(d.factor(0.0, 0.0), 1.0);
        assert_relative_eq!(d.factor(2.0, 0.0), 0.7);
        assert_relative_eq!(d.factor(10.0, 0.0), 0.0);
        assert_relative_eq!(
            Closeness::Area.factor(0.09, 0.04),
            1.0 / 3.0,
            epsilon = 1e-6
        );
        assert_relative_eq!(Closeness::Area.factor(0.01, 0.04), 0.0);
        assert_relative_eq!(Closeness::Constant.factor(5.0, 1.0), 1.0);
    }

    #[test]
    fn memory_clears_in_place_and_grows() {
        let mut m = ObjectMemory::with_capacity(4);
        assert_relative_eq!(m.first_area(2, 0.3), 0.3);
        assert_relative_eq!(m.first_area(2, 0.9), 0.3, epsilon = 0.0);
        assert!(m.has_seen(2) && !m.has_seen(3));
        m.clear();
        assert!(!m.has_seen(2));
        assert_relative_eq!(m.first_area(2, 0.9), 0.9);
        m.first_area(1000, 0.5);
        assert!(m.capacity() > 1000 && m.has_seen(1000));
        m.epoch = u32::MAX;
        m.first_area(3, 0.5);
        m.clear();
        assert!(!m.has_seen(3) && m.epoch == 1);
    }

    #[test]
    fn max_aggregation_pays_one_object_and_defers_the_rest() {
        let s = spec(Closeness::Constant, Payout::FirstSight, Aggregate::Max);
        let mut m = ObjectMemory::default();
        let seen = [
            see(1, DiningTable, true, 0.2, 1.0),
            see(2, CounterTop, true, 0.2, 1.0),
        ];
        let ctx = toaster_step(&seen);
        let (t, p) = s.step(&mut m, &ctx);
        assert_relative_eq!(t, 0.0);
        assert_relative_eq!(p, 0.45);
        let (_, p) = s.step(&mut m, &ctx);
        assert_relative_eq!(p, 0.05);
        let (_, p) = s.step(&mut m, &ctx);
        assert_relative_eq!(p, 0.0);
    }

    #[test]
    fn unusable_measurements_and_done_pay_nothing() {
        let s = spec(Closeness::Area, Payout::EveryStep, Aggregate::Sum);
        let mut m = ObjectMemory::default();
        let seen = [
            see(1, Toaster, true, 0.0, 1.0),
            see(2, CounterTop, true, f32::NAN, 1.0),
        ];
        let (t, p) = s.step(&mut m, &toaster_step(&seen));
        assert_relative_eq!(t + p.abs(), 0.0);
        assert!(!m.has_seen(1) && !m.has_seen(2));
        let seen = [see(1, Toaster, true, 0.1, 1.0)];
        let mut done = toaster_step(&seen);
        done.action = scene_core::Action::Done;
        let (t, p) = s.step(&mut m, &done);
        assert_relative_eq!(t.abs() + p.abs(), 0.0);
        assert!(!m.has_seen(1));
    }

    #[test]
    fn out_of_range_object_indices_are_ignored() {
        let s = spec(Closeness::Constant, Payout::EveryStep, Aggregate::Sum);
        let mut m = ObjectMemory::default();
        let seen = [
            see(u32::MAX, Toaster, true, 0.1, 1.0),
            see(3, Toaster, true, 0.1, 1.0),
        ];
        let (t, _) = s.step(&mut m, &toaster_step(&seen));
        assert_relative_eq!(t, 0.5);
        assert_eq!(m.capacity(), DEFAULT_OBJECT_CAPACITY);
    }

    #[test]
    fn replace_drops_the_penalty_only_when_something_is_paid() {
        let base = RewardTerms {
            step_penalty: -0.01,
            ..RewardTerms::ZERO
        };
        let t = combine(base, (0.0, 0.2), PenaltyMode::Replace);
        assert_relative_eq!(t.total(), 0.2);
        let t = combine(base, (0.0, 0.0), PenaltyMode::Replace);
        assert_relative_eq!(t.total(), -0.01);
        let t = combine(base, (0.1, 0.2), PenaltyMode::Add);
        assert_relative_eq!(t.total(), 0.29);
    }
}

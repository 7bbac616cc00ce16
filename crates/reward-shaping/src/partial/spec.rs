//! A fully specified partial reward and its step loop.

use std::sync::Arc;

use scene_core::{NUM_TARGETS, RoomType, Target};

use super::measure::{EVERY_STEP, FIRST_SIGHT, INCREMENT, NEW_BEST, pay};
use super::memory::Slot;
use super::{
    Aggregate, AreaM, ConstM, DepthM, MAX_OBJECT_INDEX, Measure, ObjectMemory, Payout, Quantity,
    SightingRule,
};
use crate::prior::ROW;
use crate::{RelationPrior, Sighting, StepContext};

/// A fully specified partial reward.
#[derive(Debug, Clone)]
pub(crate) struct PartialSpec {
    /// The step loop for `closeness`, `payout` and `aggregate`.
    run: StepFn,
    /// `R_t · k`.
    pub(crate) scale: f32,
    pub(crate) closeness: Measure,
    pub(crate) aggregate: Aggregate,
    pub(crate) sighting: SightingRule,
    /// Pay only objects whose mean box depth is at most this (metres).
    pub(crate) max_distance: Option<f32>,
    /// `(room, target, type)` → the weight of a sighting of `type`: 1 for an instance of the
    /// target (any type of a group; if counted), Pr(target | type) for a parent (if counted),
    /// else 0; see [`weight_table`].
    pub(crate) weights: Arc<[f32]>,
}

/// The dense weight table of a [`PartialSpec`]: per `(room, target)` (index
/// `room · NUM_TARGETS + target.index()`) a row of [`ROW`] weights, so the per-sighting test is
/// one load.
pub(crate) fn weight_table(prior: &RelationPrior, target: bool, parents: bool) -> Arc<[f32]> {
    let mut w = vec![0.0f32; RoomType::ALL.len() * NUM_TARGETS * ROW];
    for room in RoomType::ALL {
        for t in Target::all() {
            let base = (room as usize * NUM_TARGETS + t.index()) * ROW;
            if parents {
                w[base..base + ROW].copy_from_slice(prior.row(room, t));
            }
            for member in t.types() {
                w[base + member.index()] = if target { 1.0 } else { 0.0 };
            }
        }
    }
    w.into()
}

/// The types of `target` as a bit mask over [`scene_core::ObjectType::index`].
#[inline(always)]
fn type_mask(target: Target) -> u128 {
    target
        .types()
        .iter()
        .fold(0, |m, t| m | (1u128 << (t.index() & (ROW - 1))))
}

/// The per-step constants of a [`PartialSpec`].
#[derive(Clone, Copy)]
struct Frame<'a> {
    row: &'a [f32; ROW],
    /// The target's types (bit per type index).
    target: u128,
    need_visible: bool,
    max_distance: f32,
}

impl Frame<'_> {
    /// The weight of `s` if it counts (1 for the target, Pr for a parent), its quantity, and
    /// whether it is the target.
    #[inline(always)]
    fn weigh<M: Quantity>(&self, s: &Sighting) -> Option<(f32, f32, bool)> {
        let t = s.object_type as usize;
        let w = self.row[t & (ROW - 1)];
        // Most objects in frame are neither the target nor a parent: test that first.
        if w <= 0.0 {
            return None;
        }
        let is_target = (self.target >> (t & (ROW - 1))) & 1 == 1;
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
fn for_each_counted<M: Quantity>(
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
        closeness: Measure,
        payout: Payout,
        aggregate: Aggregate,
        sighting: SightingRule,
        max_distance: Option<f32>,
        weights: Arc<[f32]>,
    ) -> Self {
        let run = match closeness {
            Measure::Constant => select::<ConstM>(aggregate, payout),
            Measure::Depth { .. } => select::<DepthM>(aggregate, payout),
            Measure::Area => select::<AreaM>(aggregate, payout),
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
        let base = (ctx.room as usize * NUM_TARGETS + ctx.target.index()) * ROW;
        Frame {
            row: self.weights[base..base + ROW]
                .try_into()
                .expect("the weight table holds whole rows"),
            target: type_mask(ctx.target),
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
    fn evaluate<M: Quantity, const P: u8>(&self, m: M, slot: Slot, w: f32, q: f32) -> (Slot, f32) {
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
    fn sum<M: Quantity, const P: u8>(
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
    fn max<M: Quantity, const P: u8>(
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
            Measure::Constant => self.potential_with(ConstM, mem, ctx),
            Measure::Depth { m, c } => self.potential_with(DepthM { m, c }, mem, ctx),
            Measure::Area => self.potential_with(AreaM, mem, ctx),
        }
    }

    #[inline(always)]
    fn potential_with<M: Quantity>(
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

/// The step loop of one configuration, monomorphised.
type StepFn = fn(&PartialSpec, &mut ObjectMemory, &StepContext<'_>) -> (f32, f32);

fn run<M: Quantity, const SUM: bool, const P: u8>(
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

fn select<M: Quantity>(aggregate: Aggregate, payout: Payout) -> StepFn {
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

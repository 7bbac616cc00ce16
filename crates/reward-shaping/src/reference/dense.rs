//! `dense-bbox` and `dense-depth`: the reference code's dense partial rewards.

use scene_core::Target;

use super::{Candidate, Outcome, ReferenceMemory, ReferenceReward};
use crate::partial::MAX_OBJECT_INDEX;
use crate::prior::ROW;
use crate::{Sighting, StepContext};

impl ReferenceReward {
    /// `get_partial_reward_dense_bbox`.
    pub(super) fn dense_bbox(
        &self,
        mem: &mut ReferenceMemory,
        ctx: &StepContext<'_>,
        fresh: bool,
    ) -> Outcome {
        let area = |t: Target| {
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
            let a = area(s.object_type.into());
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
    pub(super) fn dense_depth(
        &self,
        mem: &mut ReferenceMemory,
        ctx: &StepContext<'_>,
        fresh: bool,
    ) -> Outcome {
        let depth = |t: Target| {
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
            let d = depth(s.object_type.into());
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
}

/// The reference's depth factor `max(1 − 0.15·(d − 1), 0)`.
#[inline]
fn ref_depth_factor(d: f32) -> f32 {
    (1.0 - 0.15 * (d - 1.0)).max(0.0)
}

/// The first sighting of an instance of `t` (AI2-THOR's `objects_bb` has one box list per
/// type; a group target's list is that of all its types, in object order).
#[inline]
fn first_of_type(sightings: &[Sighting], t: Target) -> Option<&Sighting> {
    sightings.iter().find(|s| t.contains(s.object_type))
}

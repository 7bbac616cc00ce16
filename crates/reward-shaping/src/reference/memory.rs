//! What the reference code remembers: the visited list, the seen list and the per-object tables.

use scene_core::Target;

use crate::VisitedStates;

/// What the reference remembers of one object ID.
#[derive(Debug, Clone, Copy)]
pub(super) struct RefSlot {
    pub(super) epoch: u32,
    /// In `seen_list`.
    pub(super) seen: bool,
    /// `seen_bb_init_size_dict` (first-seen area), when set.
    pub(super) a0: Option<f32>,
    /// `seen_bb_size_dict` (largest area; 0 when absent).
    pub(super) max_area: f32,
    /// Smallest depth (∞ when absent).
    pub(super) min_depth: f32,
}

impl RefSlot {
    pub(super) const FRESH: RefSlot = RefSlot {
        epoch: 0,
        seen: false,
        a0: None,
        max_area: 0.0,
        min_depth: f32::INFINITY,
    };
}

/// The target's entry (`target_ids[0]`).
#[derive(Debug, Clone, Copy)]
pub(super) struct TargetSlot {
    pub(super) target: Option<Target>,
    pub(super) a0: Option<f32>,
    pub(super) max_area: f32,
    pub(super) min_depth: f32,
}

impl TargetSlot {
    pub(super) const FRESH: TargetSlot = TargetSlot {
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
    pub(super) visited: VisitedStates,
    pub(super) epoch: u32,
    pub(super) objects: Vec<RefSlot>,
    pub(super) target: TargetSlot,
    pub(super) scene: Option<u32>,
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

    /// The worker's visited list, to restore a saved one into (a trainer's checkpoint): the
    /// states inserted are the ones the gate then treats as visited.
    pub fn visited_mut(&mut self) -> &mut VisitedStates {
        &mut self.visited
    }

    /// Whether object `object` is in the seen list.
    pub fn is_seen(&self, object: u32) -> bool {
        self.slot(object).seen
    }

    /// Clears the seen list and the per-object tables (a Done, or another scene).
    pub(super) fn clear_objects(&mut self) {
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
    pub(super) fn slot(&self, object: u32) -> RefSlot {
        match self.objects.get(object as usize) {
            Some(s) if s.epoch == self.epoch => *s,
            _ => RefSlot::FRESH,
        }
    }

    #[inline]
    pub(super) fn slot_mut(&mut self, object: u32) -> &mut RefSlot {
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

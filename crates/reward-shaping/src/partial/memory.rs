//! The per-object memory of the partial rewards.

use super::Quantity;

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
    pub(super) epoch: u32,
    pub(super) slots: Vec<Slot>,
}

/// One object's entry; valid iff `epoch` equals the memory's.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Slot {
    pub(super) epoch: u32,
    /// Box area at the first sighting that counted.
    pub(super) first_area: f32,
    /// Best depth (smallest) or area (largest) paid for, or the measure's `FRESH_BEST`.
    pub(super) best: f32,
    /// Largest value paid (or chosen to be paid) so far; −1 when none.
    pub(super) paid: f32,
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
    pub(super) fn read<M: Quantity>(&mut self, object: u32, area: f32) -> (usize, Slot) {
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
    pub(super) fn first_area(&mut self, object: u32, area: f32) -> f32 {
        let (o, slot) = self.read::<super::AreaM>(object, area);
        self.slots[o] = slot;
        slot.first_area
    }
}

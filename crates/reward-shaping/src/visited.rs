//! A set of visited states for the reference code's never-reset `scene_states` list.

use crate::StateKey;

/// Initial number of slots (a power of two).
const INITIAL_CAPACITY: usize = 4096;

/// The occupied flag of a packed key; an all-zero slot is empty.
const OCCUPIED: u128 = 1 << 127;

/// A set of [`StateKey`]s: open addressing with linear probing over packed 128-bit keys, and
/// the keys in the order they were inserted ([`VisitedStates::keys_from`]), so that a trainer
/// can save the set with its checkpoints by appending what is new since the last save.
///
/// Inserting never allocates while the table is at most three-quarters full and the order
/// has room; [`VisitedStates::reserve`] (called by the reference reward's reset) keeps room
/// for a whole episode in both, so steps stay allocation-free.
#[derive(Debug, Clone)]
pub struct VisitedStates {
    slots: Vec<u128>,
    /// The packed keys in insertion order.
    order: Vec<u128>,
}

impl Default for VisitedStates {
    fn default() -> Self {
        VisitedStates {
            slots: vec![0; INITIAL_CAPACITY],
            order: Vec::with_capacity(INITIAL_CAPACITY / 2),
        }
    }
}

#[inline]
fn pack(k: StateKey) -> u128 {
    OCCUPIED
        | (u128::from(k.x as u32) << 72)
        | (u128::from(k.z as u32) << 40)
        | (u128::from(k.rotation) << 32)
        | u128::from(k.horizon as u32)
}

/// The key of a packed code (the inverse of [`pack`]).
fn unpack(code: u128) -> StateKey {
    StateKey {
        x: (code >> 72) as u32 as i32,
        z: (code >> 40) as u32 as i32,
        rotation: (code >> 32) as u8,
        horizon: code as u32 as i32,
    }
}

#[inline]
fn hash(code: u128, mask: usize) -> usize {
    let lo = code as u64;
    let hi = (code >> 64) as u64;
    let h = (lo ^ hi.rotate_left(29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    // The high bits of the product are the well-mixed ones.
    (h >> 40) as usize & mask
}

impl VisitedStates {
    /// Number of states in the set.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// The keys inserted after the first `start`, in insertion order (all of them for
    /// `start` 0; none when `start` is at least [`VisitedStates::len`]).
    pub fn keys_from(&self, start: usize) -> impl ExactSizeIterator<Item = StateKey> + '_ {
        self.order[start.min(self.order.len())..]
            .iter()
            .map(|c| unpack(*c))
    }

    /// Number of slots.
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// Whether `k` is in the set.
    pub fn contains(&self, k: StateKey) -> bool {
        let code = pack(k);
        let mask = self.slots.len() - 1;
        let mut i = hash(code, mask);
        loop {
            match self.slots[i] {
                0 => return false,
                c if c == code => return true,
                _ => i = (i + 1) & mask,
            }
        }
    }

    /// Inserts `k`; returns whether it was new.
    #[inline]
    pub fn insert(&mut self, k: StateKey) -> bool {
        if (self.order.len() + 1) * 4 > self.slots.len() * 3 {
            self.grow(self.slots.len() * 2);
        }
        let code = pack(k);
        let mask = self.slots.len() - 1;
        let mut i = hash(code, mask);
        loop {
            match self.slots[i] {
                0 => {
                    self.slots[i] = code;
                    self.order.push(code);
                    return true;
                }
                c if c == code => return false,
                _ => i = (i + 1) & mask,
            }
        }
    }

    /// Makes room for `additional` insertions below half load, so they never grow the table
    /// nor the order.
    pub fn reserve(&mut self, additional: usize) {
        let need = (self.order.len() + additional) * 2;
        if need > self.slots.len() {
            self.grow(need.next_power_of_two());
        }
        self.order.reserve(additional);
    }

    /// The room the insertion order has without reallocating.
    pub fn order_capacity(&self) -> usize {
        self.order.capacity()
    }

    fn grow(&mut self, capacity: usize) {
        let old = std::mem::replace(&mut self.slots, vec![0; capacity]);
        let mask = capacity - 1;
        for code in old.into_iter().filter(|c| *c != 0) {
            let mut i = hash(code, mask);
            while self.slots[i] != 0 {
                i = (i + 1) & mask;
            }
            self.slots[i] = code;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    fn key(x: i32, z: i32, rotation: u8, horizon: i32) -> StateKey {
        StateKey {
            x,
            z,
            rotation,
            horizon,
        }
    }

    #[test]
    fn inserts_once_and_grows() {
        let mut v = VisitedStates::default();
        assert!(v.insert(key(-4, 7, 3, 30)));
        assert!(!v.insert(key(-4, 7, 3, 30)));
        assert!(v.contains(key(-4, 7, 3, 30)));
        assert!(!v.contains(key(-4, 7, 3, 0)));
        assert!(!v.contains(key(-4, 7, 2, 30)));
        assert!(!v.contains(key(7, -4, 3, 30)));
        for i in 0..10_000 {
            v.insert(key(i % 100 - 50, i / 100, (i % 8) as u8, 0));
        }
        assert_eq!(v.len(), 10_001);
        assert!(v.capacity() >= 10_001 * 4 / 3);
        assert!(v.contains(key(-4, 7, 3, 30)));
        v.reserve(100_000);
        assert!(v.capacity() >= 2 * 110_001 && v.contains(key(49, 99, 7, 0)));
        assert!(v.order_capacity() >= 110_001);
        assert!(!v.is_empty());
        assert_eq!(v.keys_from(0).next(), Some(key(-4, 7, 3, 30)));
        assert_eq!(v.keys_from(10_001).len(), 0);
        assert_eq!(v.keys_from(usize::MAX).len(), 0);
    }

    proptest! {
        #[test]
        fn behaves_like_a_set(keys in proptest::collection::vec((-300i32..300, -300i32..300, 0u8..8, prop::sample::select(vec![-30, 0, 30, 60])), 0..3000)) {
            let mut v = VisitedStates::default();
            let mut model = BTreeSet::new();
            for (x, z, r, h) in keys {
                let k = key(x, z, r, h);
                prop_assert_eq!(v.insert(k), model.insert(k));
            }
            prop_assert_eq!(v.len(), model.len());
            for k in &model {
                prop_assert!(v.contains(*k));
            }
        }

        #[test]
        fn keys_come_back_in_insertion_order(keys in proptest::collection::vec((any::<i32>(), any::<i32>(), 0u8..8, any::<i32>()), 0..600), cut in 0usize..700) {
            let mut v = VisitedStates::default();
            let mut first = Vec::new();
            for (x, z, r, h) in keys {
                let k = key(x, z, r, h);
                if v.insert(k) {
                    first.push(k);
                }
            }
            prop_assert_eq!(v.keys_from(0).collect::<Vec<_>>(), first.clone());
            let tail: Vec<StateKey> = v.keys_from(cut).collect();
            prop_assert_eq!(&tail[..], &first[cut.min(first.len())..]);
            // Re-inserting the keys in order rebuilds the same set and order.
            let mut again = VisitedStates::default();
            for k in v.keys_from(0) {
                prop_assert!(again.insert(k));
            }
            prop_assert_eq!(again.keys_from(0).collect::<Vec<_>>(), first);
        }
    }
}

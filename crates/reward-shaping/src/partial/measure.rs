//! The measures, monomorphised so the per-sighting loop has no dispatch, and the payout rules.

use super::Measure;
use crate::Sighting;

/// A [`Measure`], monomorphised so the per-sighting loop has no dispatch.
pub(super) trait Quantity: Copy {
    /// The best value of a fresh object, worse than any valid quantity.
    const FRESH_BEST: f32;
    /// The measured quantity of `s` (meaningless when not [`Quantity::valid`]).
    fn quantity(s: &Sighting) -> f32;
    /// Whether the quantity is usable.
    fn valid(q: f32) -> bool;
    /// `k'/k`.
    fn factor(self, q: f32, first_area: f32) -> f32;
    /// Whether `q` improves on `best`.
    fn better(q: f32, best: f32) -> bool;
    /// The measure of `c` (only called with the matching variant).
    fn of(c: Measure) -> Self;
}

/// [`Measure::Constant`]: the quantity is 0, so the first sighting is the only "new best".
#[derive(Debug, Clone, Copy)]
pub(super) struct ConstM;

impl Quantity for ConstM {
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
    fn of(_: Measure) -> Self {
        ConstM
    }
}

/// [`Measure::Depth`].
#[derive(Debug, Clone, Copy)]
pub(super) struct DepthM {
    pub(super) m: f32,
    pub(super) c: f32,
}

impl Quantity for DepthM {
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
    fn of(c: Measure) -> Self {
        match c {
            Measure::Depth { m, c } => DepthM { m, c },
            // Never selected for another closeness; a constant factor of 1 if it were.
            _ => DepthM { m: 0.0, c: 1.0 },
        }
    }
}

/// [`Measure::Area`].
#[derive(Debug, Clone, Copy)]
pub(super) struct AreaM;

impl Quantity for AreaM {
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
    fn of(_: Measure) -> Self {
        AreaM
    }
}

pub(super) const NEW_BEST: u8 = 0;
pub(super) const INCREMENT: u8 = 1;
pub(super) const FIRST_SIGHT: u8 = 2;
pub(super) const EVERY_STEP: u8 = 3;

/// What payout rule `P` pays for `value`, given whether the measurement improved and the
/// largest value paid so far (−1 when nothing was paid yet).
#[inline(always)]
pub(super) fn pay<const P: u8>(value: f32, improved: bool, paid: f32) -> f32 {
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

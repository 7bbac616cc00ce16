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
pub(crate) fn see(object: u32, t: ObjectType, visible: bool, area: f32, depth: f32) -> Sighting {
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

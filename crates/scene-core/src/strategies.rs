//! proptest strategies for other crates' property tests (feature `test-support`).

use proptest::prelude::*;

use crate::{Action, AgentState, Grid, GridPoint, NUM_ACTIONS, ObjectType, Rotation};

/// Any object type.
pub fn arb_object_type() -> impl Strategy<Value = ObjectType> {
    (0..ObjectType::ALL.len()).prop_map(|i| ObjectType::ALL[i])
}

/// Any action.
pub fn arb_action() -> impl Strategy<Value = Action> {
    (0..NUM_ACTIONS).prop_map(|i| Action::ALL[i])
}

/// A random grid of 1 to `max_points` cells inside a `side` × `side` square.
///
/// # Panics
/// When a drawn grid is invalid: `side` above 4096 (more than [`crate::MAX_GRID_CELLS`]).
pub fn arb_grid(side: i32, max_points: usize) -> impl Strategy<Value = Grid> {
    proptest::collection::btree_set((0..side, 0..side), 1..=max_points).prop_map(|cells| {
        Grid::new(
            0.25,
            cells.into_iter().map(|(x, z)| GridPoint { x, z }).collect(),
        )
        .expect("distinct cells form a grid")
    })
}

/// A state on a reachable cell of `grid` with horizon 0 or 30.
pub fn arb_state(grid: &Grid) -> impl Strategy<Value = AgentState> + use<> {
    let points = grid.points().to_vec();
    (0..points.len(), 0u32..8, prop::sample::select(vec![0, 30])).prop_map(move |(i, r, h)| {
        AgentState {
            x: points[i].x,
            z: points[i].z,
            rotation: Rotation::from_steps(r),
            horizon: h,
        }
    })
}

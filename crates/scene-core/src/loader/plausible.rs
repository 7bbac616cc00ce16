//! Plausibility checks of a scene's sizes, run when it is assembled
//! ([`Scene::from_parts`](crate::Scene::from_parts)): a value that parses but cannot be a
//! room (a floor 10⁶ m wide, an object 10⁴ m long, grid points far outside the floor) is an
//! error naming the file, object and field, before anything sized by it is allocated or drawn.
//!
//! The bounds are generous against the 120 iTHOR scenes (floors 2.6–10.9 m a side, objects at
//! most 10.9 m long, every object's box within 0.43 m of the floor's, every grid point on the
//! floor; pinned by `real_scenes_lie_well_inside_the_bounds` in `tests/integration/scenes.rs`),
//! so a user's own larger room still loads. docs/RELIABILITY.md lists them.

use std::path::Path;

use super::json::invalid;
use crate::{Grid, Result, SceneObject};

/// The largest floor side, metres.
pub const MAX_FLOOR_SIDE: f32 = 50.0;
/// The smallest floor side, metres (one grid step).
pub const MIN_FLOOR_SIDE: f32 = 0.25;
/// The largest distance of the floor's centre from the origin, metres.
pub const MAX_FLOOR_OFFSET: f32 = 1000.0;
/// The largest extent of any object along any axis, metres.
pub const MAX_OBJECT_SIZE: f32 = 50.0;
/// How far an object's box may reach beyond the floor's on x and z, metres.
pub const OBJECT_MARGIN: f32 = 10.0;

/// Checks the floor, every object and every grid point of a scene being assembled.
///
/// # Errors
/// [`crate::Error::InvalidField`] naming `path`, the object and the field out of bounds.
pub(super) fn check(objects: &[SceneObject], floor: usize, grid: &Grid, path: &Path) -> Result<()> {
    let f = &objects[floor];
    let fb = f.aabb;
    for (axis, side) in [("x", fb.size.x), ("z", fb.size.z)] {
        if !(MIN_FLOOR_SIDE..=MAX_FLOOR_SIDE).contains(&side) {
            return Err(invalid(
                path,
                &f.id,
                &format!("axisAlignedBoundingBox.size.{axis}"),
                &format!(
                    "a floor {side} m wide: must lie in {MIN_FLOOR_SIDE}..={MAX_FLOOR_SIDE} m"
                ),
            ));
        }
    }
    for (axis, c) in [("x", fb.center.x), ("z", fb.center.z)] {
        if c.abs() > MAX_FLOOR_OFFSET {
            return Err(invalid(
                path,
                &f.id,
                &format!("axisAlignedBoundingBox.center.{axis}"),
                &format!("a floor centred {c} m from the origin: at most {MAX_FLOOR_OFFSET} m"),
            ));
        }
    }
    for o in objects {
        for (axis, size) in [
            ("x", o.aabb.size.x),
            ("y", o.aabb.size.y),
            ("z", o.aabb.size.z),
        ] {
            if size > MAX_OBJECT_SIZE {
                return Err(invalid(
                    path,
                    &o.id,
                    &format!("axisAlignedBoundingBox.size.{axis}"),
                    &format!("an object {size} m long: at most {MAX_OBJECT_SIZE} m"),
                ));
            }
        }
        let (lo, hi) = (o.aabb.min(), o.aabb.max());
        if !(fb.contains_xz(lo.x, lo.z, OBJECT_MARGIN) && fb.contains_xz(hi.x, hi.z, OBJECT_MARGIN))
        {
            return Err(invalid(
                path,
                &o.id,
                "axisAlignedBoundingBox",
                &format!(
                    "the box reaches more than {OBJECT_MARGIN} m beyond the floor's \
                     (x {:.2}..{:.2}, z {:.2}..{:.2})",
                    fb.min().x,
                    fb.max().x,
                    fb.min().z,
                    fb.max().z
                ),
            ));
        }
    }
    let tolerance = grid.step() / 2.0;
    for &p in grid.points() {
        let (x, z) = grid.world(p);
        if !fb.contains_xz(x, z, tolerance) {
            return Err(invalid(
                path,
                "(layout)",
                "reachable point",
                &format!("({x:.2}, {z:.2}) lies off the floor ({})", f.id),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{GridPoint, RoomType, Scene};

    /// A dump of a floor `w` × `d` m centred at (`cx`, 0) and one apple of `size` m at `at`.
    fn dump(w: f32, d: f32, cx: f32, size: f32, at: (f32, f32)) -> String {
        let o = |id: &str, ty: &str, c: (f32, f32), s: (f32, f32, f32)| {
            format!(
                r#"{{"objectId": "{id}", "objectType": "{ty}",
                "position": {{"x": {}, "y": 0, "z": {}}}, "rotation": {{"x": 0, "y": 0, "z": 0}},
                "axisAlignedBoundingBox": {{"center": {{"x": {}, "y": 0, "z": {}}},
                "size": {{"x": {}, "y": {}, "z": {}}}}}, "objectOrientedBoundingBox": null,
                "parentReceptacles": null, "receptacle": false, "pickupable": false}}"#,
                c.0, c.1, c.0, c.1, s.0, s.1, s.2
            )
        };
        format!(
            "[{}, {}]",
            o("Floor|1", "Floor", (cx, 0.0), (w, 0.1, d)),
            o("Apple|1", "Apple", at, (size, size, size))
        )
    }

    fn assemble(text: &str, points: Vec<GridPoint>) -> Result<Scene> {
        let path = Path::new("FloorPlan7.json");
        let objects = crate::parse_objects(text, path, None)?;
        Scene::from_parts(
            "x".into(),
            None,
            RoomType::Kitchen,
            objects,
            points,
            0.25,
            path,
        )
    }

    fn on_floor() -> Vec<GridPoint> {
        vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 4, z: 4 }]
    }

    fn reason(r: Result<Scene>) -> String {
        match r {
            Err(e @ crate::Error::InvalidField { .. }) => e.to_string(),
            other => panic!("expected an invalid field, got {other:?}"),
        }
    }

    #[test]
    fn a_plausible_room_loads_and_each_implausible_size_is_named() {
        assemble(&dump(4.0, 4.0, 0.0, 0.2, (1.0, 1.0)), on_floor()).unwrap();
        let cases = [
            (
                dump(1e6, 4.0, 0.0, 0.2, (1.0, 1.0)),
                "Floor|1",
                "size.x",
                "1000000 m wide",
            ),
            (
                dump(4.0, 0.0, 0.0, 0.2, (1.0, 1.0)),
                "Floor|1",
                "size.z",
                "0 m wide",
            ),
            (
                dump(4.0, 4.0, 0.0, 1e4, (1.0, 1.0)),
                "Apple|1",
                "size.x",
                "10000 m long",
            ),
            (
                dump(4.0, 4.0, 0.0, 0.2, (40.0, 1.0)),
                "Apple|1",
                "BoundingBox",
                "beyond",
            ),
        ];
        for (text, object, field, why) in cases {
            let e = reason(assemble(&text, on_floor()));
            for needle in ["FloorPlan7.json", object, field, why] {
                assert!(e.contains(needle), "{needle:?} missing from {e}");
            }
        }
        // The floor 2,000 m away: both the offset and the grid's points off it are caught;
        // the offset first.
        let e = reason(assemble(
            &dump(4.0, 4.0, 2000.0, 0.2, (2000.0, 0.0)),
            on_floor(),
        ));
        assert!(
            e.contains("center.x") && e.contains("2000 m from the origin"),
            "{e}"
        );
        let off = vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 40, z: 0 }];
        let e = reason(assemble(&dump(4.0, 4.0, 0.0, 0.2, (1.0, 1.0)), off));
        assert!(e.contains("(10.00, 0.00) lies off the floor"), "{e}");
    }
}

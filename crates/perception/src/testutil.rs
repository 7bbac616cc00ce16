//! Tiny hand-made scenes for unit tests.

use nalgebra::{Point3, Vector3};
use scene_core::{
    Aabb, Grid, GridPoint, Obb, ObbSource, ObjectType, OrientedBox, RoomType, Scene, SceneObject,
};

/// A box: centre, size, yaw in degrees.
pub(crate) type BoxSpec = ((f32, f32, f32), (f32, f32, f32), f32);

/// A typed box: type, centre, size, yaw in degrees.
pub(crate) type TypedBox = (ObjectType, (f32, f32, f32), (f32, f32, f32), f32);

/// A 10 m × 10 m room (x and z in −5..5) with its floor (object 0) and one `Box` object per
/// `(centre, size, yaw_deg)`; grid points around the origin.
pub(crate) fn box_scene(boxes: &[BoxSpec]) -> Scene {
    typed_scene(
        &boxes
            .iter()
            .map(|b| (ObjectType::Box, b.0, b.1, b.2))
            .collect::<Vec<_>>(),
    )
}

/// As [`box_scene`] with a type per box.
pub(crate) fn typed_scene(boxes: &[TypedBox]) -> Scene {
    let mut objects = vec![object(
        "Floor|+00.00|+00.00|+00.00",
        ObjectType::Floor,
        Aabb::new(Point3::new(0.0, -0.05, 0.0), Vector3::new(10.0, 0.1, 10.0)),
        None,
    )];
    for (i, (t, c, s, yaw)) in boxes.iter().enumerate() {
        let center = Point3::new(c.0, c.1, c.2);
        let size = Vector3::new(s.0, s.1, s.2);
        let obb = Obb::from_yaw(center, size, *yaw);
        let obb = (yaw.abs() > 0.0).then_some(OrientedBox {
            obb,
            source: ObbSource::Solved,
        });
        let aabb = obb.map_or(Aabb::new(center, size), |o| o.obb.aabb());
        objects.push(object(&format!("{}|{i}", t.name()), *t, aabb, obb));
    }
    let points = (-2..=2)
        .flat_map(|x| (-2..=2).map(move |z| GridPoint { x, z }))
        .collect();
    Scene {
        name: "Test".into(),
        id: None,
        room_type: RoomType::Kitchen,
        objects,
        floor: 0,
        grid: Grid::new(0.25, points).expect("a grid"),
    }
}

fn object(id: &str, t: ObjectType, aabb: Aabb, obb: Option<OrientedBox>) -> SceneObject {
    SceneObject {
        id: id.into(),
        object_type: t,
        asset_id: None,
        position: aabb.center,
        rotation: Vector3::zeros(),
        aabb,
        obb,
        parents: Vec::new(),
        receptacle: false,
        pickupable: false,
        sim_visible: None,
        sim_distance: None,
    }
}

//! Tests of the loader: both metadata forms, typed errors naming file, object and field,
//! layouts and the export round trip.

use std::path::Path;

use approx::assert_relative_eq;
use nalgebra::{Point3, Vector3};

use super::objects::solve_yawed_size;
use super::*;
use crate::{Aabb, Obb, ObbSource, OrientedBox, npy};

fn obj(id: &str, ty: &str, parents: &str) -> String {
    format!(
        r#"{{"objectId": "{id}", "objectType": "{ty}", "position": {{"x": 1.0, "y": 0.5, "z": -1.0}},
        "rotation": {{"x": 0, "y": 0, "z": 0}},
        "axisAlignedBoundingBox": {{"center": {{"x": 1.0, "y": 0.5, "z": -1.0}}, "size": {{"x": 0.2, "y": 0.4, "z": 0.2}}}},
        "objectOrientedBoundingBox": null, "parentReceptacles": {parents},
        "receptacle": false, "pickupable": true, "visible": true, "distance": 1.5}}"#
    )
}

fn p() -> &'static Path {
    Path::new("objects.json")
}

#[test]
fn list_and_map_forms_load_alike() {
    let a = obj("Apple|1", "Apple", r#"["CounterTop|1"]"#);
    let c = obj("CounterTop|1", "CounterTop", "null");
    let list = format!("[{a}, {c}]");
    let map = format!(r#"{{"Apple|1": {a}, "CounterTop|1": {c}}}"#);
    let l = parse_objects(&list, p(), None).unwrap();
    let m = parse_objects(&map, p(), None).unwrap();
    assert_eq!(l, m);
    assert_eq!(l[0].object_type, ObjectType::Apple);
    assert_eq!(l[0].parents, vec![1]);
    assert_eq!(l[0].sim_visible, Some(true));
    assert_relative_eq!(l[0].sim_distance.unwrap(), 1.5);
    assert_relative_eq!(l[0].aabb.size.y, 0.4);
}

#[test]
fn map_keys_stand_in_for_a_missing_object_id() {
    let a = obj("X", "Apple", "null").replace(r#""objectId": "X", "#, "");
    let m = parse_objects(&format!(r#"{{"Apple|7": {a}}}"#), p(), None).unwrap();
    assert_eq!(m[0].id, "Apple|7");
    let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
    assert!(
        matches!(err, Error::MissingField { ref field, ref object, .. } if field == "objectId" && object == "#0"),
        "{err}"
    );
}

#[test]
fn truncated_json_is_a_json_error() {
    let a = obj("Apple|1", "Apple", "null");
    let text = format!("[{a}]");
    let err = parse_objects(&text[..text.len() / 2], p(), None).unwrap_err();
    assert!(matches!(err, Error::Json { .. }), "{err}");
    assert!(err.to_string().contains("objects.json"));
}

#[test]
fn missing_fields_are_named() {
    let a = obj("Apple|1", "Apple", "null").replace(
        r#""size": {"x": 0.2, "y": 0.4, "z": 0.2}"#,
        r#""size": {"x": 0.2, "z": 0.2}"#,
    );
    let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
    match err {
        Error::MissingField { object, field, .. } => {
            assert_eq!(object, "Apple|1");
            assert_eq!(field, "axisAlignedBoundingBox.size.y");
        }
        e => panic!("unexpected {e}"),
    }
    let a = obj("Apple|1", "Apple", "null").replace(r#""pickupable": true,"#, "");
    let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
    assert!(matches!(err, Error::MissingField { ref field, .. } if field == "pickupable"));
}

#[test]
fn nan_coordinates_are_non_finite_errors() {
    let a = obj("Apple|1", "Apple", "null")
        .replace(r#""position": {"x": 1.0"#, r#""position": {"x": NaN"#);
    let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
    assert!(
        matches!(err, Error::NonFinite { ref field, ref object, .. } if field == "position.x" && object == "Apple|1"),
        "{err}"
    );
    // "NaN" inside a string is left alone.
    let a = obj("NaN|Infinity", "Apple", "null");
    assert_eq!(
        parse_objects(&format!("[{a}]"), p(), None).unwrap()[0].id,
        "NaN|Infinity"
    );
    let a =
        obj("Apple|1", "Apple", "null").replace(r#""distance": 1.5"#, r#""distance": -Infinity"#);
    assert!(matches!(
        parse_objects(&format!("[{a}]"), p(), None),
        Err(Error::NonFinite { .. })
    ));
}

/// Found by fuzzing (`fuzz/`, target `scene_json`): a multi-byte character outside any
/// string in a dump that also holds `NaN` panicked on a char boundary instead of being a
/// JSON error.
#[test]
fn non_ascii_outside_strings_is_a_json_error_not_a_panic() {
    for text in [
        "[{\"x\": \u{2ff}NaN}]",
        "[\u{2ff}, NaN]",
        "[NaN\u{2ff}]",
        "\u{2ff}Infinity",
    ] {
        let err = parse_objects(text, p(), None).unwrap_err();
        assert!(matches!(err, Error::Json { .. }), "{text}: {err}");
    }
}

#[test]
fn unknown_types_and_parents_are_typed_errors() {
    let a = obj("Robot|1", "Robot", "null");
    let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
    assert!(matches!(err, Error::UnknownObjectType { ref name, .. } if name == "Robot"));
    let a = obj("Apple|1", "Apple", r#"["Nowhere|1"]"#);
    let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
    assert!(
        matches!(err, Error::InvalidField { ref field, .. } if field == "parentReceptacles"),
        "{err}"
    );
    let err = parse_objects("42", p(), None).unwrap_err();
    assert!(matches!(err, Error::InvalidField { .. }));
    let a = obj("Apple|1", "Apple", "null");
    let err = parse_objects(&format!("[{a}, {a}]"), p(), None).unwrap_err();
    assert!(matches!(err, Error::InvalidField { ref field, .. } if field == "objectId"));
}

#[test]
fn wrong_json_types_are_invalid_fields() {
    let a =
        obj("Apple|1", "Apple", "null").replace(r#""receptacle": false"#, r#""receptacle": "no""#);
    let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
    assert!(matches!(err, Error::InvalidField { ref field, .. } if field == "receptacle"));
}

#[test]
fn yawed_furniture_gets_a_solved_box() {
    // A 2 x 1 footprint turned by 30°: AABB = (2c + s, 2s + c).
    let (s, c) = 30f32.to_radians().sin_cos();
    let aabb = Aabb::new(
        Point3::origin(),
        Vector3::new(2.0 * c + s, 1.0, 2.0 * s + c),
    );
    let size = solve_yawed_size(&aabb, 30.0).unwrap();
    assert_relative_eq!(size.x, 2.0, epsilon = 1e-4);
    assert_relative_eq!(size.z, 1.0, epsilon = 1e-4);
    assert!(solve_yawed_size(&aabb, 45.0).is_none());
}

#[test]
fn layout_points_snap_and_reject() {
    let a = npy::Array2 {
        rows: 2,
        cols: 2,
        data: vec![1.5, -2.0, 0.25, 0.0],
    };
    let pts = layout_points(&a, p(), 0.25).unwrap();
    assert_eq!(
        pts,
        vec![GridPoint { x: 6, z: -8 }, GridPoint { x: 1, z: 0 }]
    );
    let off = npy::Array2 {
        rows: 1,
        cols: 2,
        data: vec![0.1, 0.0],
    };
    assert!(matches!(
        layout_points(&off, p(), 0.25),
        Err(Error::BadPoint { index: 0, .. })
    ));
    let nan = npy::Array2 {
        rows: 1,
        cols: 2,
        data: vec![f64::NAN, 0.0],
    };
    assert!(matches!(
        layout_points(&nan, p(), 0.25),
        Err(Error::BadPoint { .. })
    ));
    let wide = npy::Array2 {
        rows: 1,
        cols: 3,
        data: vec![0.0; 3],
    };
    assert!(matches!(
        layout_points(&wide, p(), 0.25),
        Err(Error::NpyShape { .. })
    ));
}

#[test]
fn repeated_and_far_flung_layout_points_name_the_file_and_point() {
    let twice = npy::Array2 {
        rows: 3,
        cols: 2,
        data: vec![0.0, 0.0, 0.25, 0.0, 0.0, 0.0],
    };
    let err = layout_points(&twice, Path::new("x-layout.npy"), 0.25).unwrap_err();
    assert!(
        matches!(err, Error::BadPoint { index: 2, ref reason, .. } if reason.contains("repeats point 0")),
        "{err}"
    );
    assert!(err.to_string().contains("x-layout.npy"));
    let far = npy::Array2 {
        rows: 3,
        cols: 2,
        data: vec![0.0, 0.0, 0.25, 0.0, 200_000.0, -200_000.0],
    };
    let err = layout_points(&far, Path::new("x-layout.npy"), 0.25).unwrap_err();
    assert!(
        matches!(err, Error::BadPoint { index: 2, ref reason, .. } if reason.contains("cells")),
        "{err}"
    );
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, ..Default::default() })]
    /// Grid points written as an ALFRED-style `(K, 2)` float64 layout in metres load back
    /// as the same points in the same order, through the file.
    #[test]
    fn layouts_round_trip_through_npy_files(
        cells in proptest::collection::btree_set((-40i32..40, -40i32..40), 1..60),
        shuffle in proptest::collection::vec(proptest::prelude::any::<usize>(), 60),
    ) {
        let mut pts: Vec<GridPoint> = cells.into_iter().map(|(x, z)| GridPoint { x, z }).collect();
        for (i, s) in shuffle.iter().enumerate().take(pts.len()) {
            let j = s % pts.len();
            pts.swap(i, j);
        }
        let data: Vec<f64> = pts.iter().flat_map(|p| [f64::from(p.x) * 0.25, f64::from(p.z) * 0.25]).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("Mine-layout.npy");
        std::fs::write(&path, npy::encode_2d(pts.len(), 2, &data)).unwrap();
        let back = load_layout(&path, 0.25).unwrap();
        proptest::prop_assert_eq!(&back, &pts);
        let g = Grid::new(0.25, back).unwrap();
        for (i, p) in pts.iter().enumerate() {
            proptest::prop_assert_eq!(g.index_of(p.x, p.z), Some(i));
        }
    }
}

fn arb_object(i: usize) -> impl proptest::strategy::Strategy<Value = SceneObject> {
    use proptest::prelude::*;
    let coord = -5.0f32..5.0;
    (
        0..ObjectType::ALL.len(),
        (coord.clone(), 0.0f32..2.5, coord.clone()),
        (0.01f32..2.0, 0.01f32..2.0, 0.01f32..2.0),
        0.0f32..360.0,
        any::<(bool, bool, Option<bool>)>(),
        prop::option::of(0.0f32..10.0),
    )
        .prop_map(
            move |(t, (x, y, z), (sx, sy, sz), yaw, (rec, pick, vis), dist)| {
                let object_type = ObjectType::ALL[t];
                SceneObject {
                    id: format!("{}|{i}", object_type.name()),
                    object_type,
                    asset_id: None,
                    position: Point3::new(x, y, z),
                    rotation: Vector3::new(0.0, yaw, 0.0),
                    aabb: Aabb::new(Point3::new(x, y, z), Vector3::new(sx, sy, sz)),
                    obb: pick.then(|| OrientedBox {
                        obb: Obb::from_yaw(Point3::new(x, y, z), Vector3::new(sx, sy, sz), yaw),
                        source: ObbSource::Simulator,
                    }),
                    parents: Vec::new(),
                    receptacle: rec,
                    pickupable: pick,
                    sim_visible: vis,
                    sim_distance: dist,
                }
            },
        )
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, ..Default::default() })]
    #[test]
    fn export_then_load_round_trips(
        objs in (arb_object(0), arb_object(1), arb_object(2)),
        parent in proptest::option::of(0usize..3),
    ) {
        let mut objects = vec![objs.0, objs.1, objs.2];
        if let Some(p) = parent {
            objects[(p + 1) % 3].parents = vec![p];
        }
        let text = serde_json::to_string(&objects_to_json(&objects)).unwrap();
        let back = parse_objects(&text, p(), None).unwrap();
        proptest::prop_assert_eq!(back.len(), 3);
        for (a, b) in objects.iter().zip(&back) {
            proptest::prop_assert_eq!(&a.id, &b.id);
            proptest::prop_assert_eq!(a.object_type, b.object_type);
            proptest::prop_assert_eq!(&a.parents, &b.parents);
            proptest::prop_assert_eq!((a.receptacle, a.pickupable, a.sim_visible), (b.receptacle, b.pickupable, b.sim_visible));
            proptest::prop_assert!((a.aabb.center - b.aabb.center).norm() < 1e-5);
            proptest::prop_assert!((a.aabb.size - b.aabb.size).norm() < 1e-5);
            match (&a.obb, &b.obb) {
                (Some(x), Some(y)) => {
                    proptest::prop_assert!((x.obb.center - y.obb.center).norm() < 1e-4);
                    for c in x.obb.corners() {
                        proptest::prop_assert!(y.obb.contains(&c, 1e-3));
                    }
                }
                // Derived boxes of turned furniture are rebuilt on load.
                (None, None | Some(OrientedBox { source: ObbSource::Solved | ObbSource::AssetDatabase, .. })) => {}
                (x, y) => proptest::prop_assert!(false, "obb mismatch {:?} vs {:?}", x, y),
            }
        }
    }
}

#[test]
fn a_folder_without_data_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let err = DataDir::new(dir.path()).unwrap_err();
    assert!(matches!(err, Error::NoData { .. }));
    assert!(
        err.to_string().contains(&dir.path().display().to_string()),
        "{err}"
    );
    assert!(err.to_string().contains("ithor/objects"), "{err}");
}

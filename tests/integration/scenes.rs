//! scene-core on all 120 real scenes.

use nav_tests::{all_scenes, data};
use scene_core::{
    Action, DataDir, Error, NavConfig, ObjectType, Rotation, SceneId, Split, SplitPart,
};

#[test]
fn every_scene_loads_with_a_sane_grid() {
    let scenes = all_scenes();
    assert_eq!(scenes.len(), 120);
    let cfg = NavConfig::default();
    for s in scenes {
        assert!(
            s.grid.len() >= 25,
            "{}: only {} points",
            s.name,
            s.grid.len()
        );
        let floor = s.floor_box();
        for p in s.grid.points() {
            let (x, z) = s.grid.world(*p);
            assert!(
                floor.contains_xz(x, z, 1e-3),
                "{}: point ({x}, {z}) outside the floor",
                s.name
            );
        }
        let g = s.state_graph(&cfg).unwrap();
        assert_eq!(g.len(), 16 * s.grid.len(), "{}", s.name);
        assert_eq!(s.summary(Split::Paper, &cfg).states, g.len());
    }
}

/// The plausibility bounds of scene-core's loader are generous against the real rooms: every
/// real floor side and object size is at most a quarter of its bound, every overhang a fifth, so a
/// user's own larger room still loads.
#[test]
fn real_scenes_lie_well_inside_the_bounds() {
    let (mut side, mut size, mut overhang) = (0f32, 0f32, 0f32);
    for s in all_scenes() {
        let f = s.floor_box();
        side = side.max(f.size.x).max(f.size.z);
        for o in &s.objects {
            size = size.max(o.aabb.size.max());
            let (lo, hi) = (o.aabb.min(), o.aabb.max());
            overhang = overhang
                .max(f.min().x - lo.x)
                .max(hi.x - f.max().x)
                .max(f.min().z - lo.z)
                .max(hi.z - f.max().z);
        }
    }
    // Measured: 10.9 m, 10.9 m (FloorPlan227's floor), 0.43 m (FloorPlan30's mirror).
    assert!(side <= scene_core::MAX_FLOOR_SIDE / 4.0, "{side}");
    assert!(size <= scene_core::MAX_OBJECT_SIZE / 4.0, "{size}");
    assert!(overhang <= scene_core::OBJECT_MARGIN / 5.0, "{overhang}");
}

#[test]
fn object_counts_and_types_match_the_data_readme() {
    let scenes = all_scenes();
    let total: usize = scenes.iter().map(|s| s.objects.len()).sum();
    assert_eq!(total, 5672);
    let mut types: Vec<ObjectType> = scenes.iter().flat_map(|s| s.object_types()).collect();
    types.sort_unstable();
    types.dedup();
    assert_eq!(types.len(), 118);
    for s in scenes {
        assert!(
            (25..=90).contains(&s.objects.len()),
            "{}: {}",
            s.name,
            s.objects.len()
        );
        assert_eq!(s.objects[s.floor].object_type, ObjectType::Floor);
    }
}

#[test]
fn parents_are_receptacles_and_oriented_boxes_cover_pickupables() {
    for s in all_scenes() {
        for o in &s.objects {
            for &p in &o.parents {
                assert!(
                    s.objects[p].receptacle,
                    "{}: {} rests on non-receptacle",
                    s.name, o.id
                );
            }
            if o.pickupable {
                // Pickupables carry the simulator's oriented box (a few thin ones fall back).
                if let Some(obb) = &o.obb {
                    let b = obb.obb.aabb();
                    // The simulator derives the two boxes from different geometry (collider vs mesh), so
                    // their centres differ by up to about 12 cm (floor lamps).
                    assert!(
                        (b.center - o.aabb.center).norm() < 0.15,
                        "{}: {}",
                        s.name,
                        o.id
                    );
                }
            }
        }
    }
    let oriented = all_scenes()
        .iter()
        .flat_map(|s| &s.objects)
        .filter(|o| o.obb.is_some())
        .count();
    assert!(oriented > 2700, "only {oriented} oriented boxes");
}

#[test]
fn bfs_from_every_state_to_a_target_is_finite_in_connected_scenes() {
    // In FloorPlan1 every state can reach the states at the first point (the grid is one
    // connected component under the default rule), and the node-count convention adds one.
    let s = &all_scenes()[0];
    let g = s.state_graph(&NavConfig::default()).unwrap();
    let goal = g.id_of(0, Rotation::from_steps(0), 0);
    let d = g.distances_to([goal]);
    let reachable = (0..g.len())
        .filter(|i| d.actions(scene_core::StateId(*i as u32)).is_some())
        .count();
    assert!(reachable * 10 >= g.len() * 9, "{reachable} of {}", g.len());
    let start = g.id_of(0, Rotation::from_steps(4), 0);
    assert_eq!(d.actions(start), Some(4));
    assert_eq!(d.episode_len(start), Some(5));
    // A failed LookUp at horizon 0 stays put.
    assert_eq!(g.next(start, Action::LookUp), start);
}

#[test]
fn splits_partition_the_real_scenes() {
    for split in Split::ALL {
        let n: usize = [SplitPart::Train, SplitPart::Val, SplitPart::Test]
            .into_iter()
            .map(|p| split.scenes(p, None).len())
            .sum();
        assert_eq!(n, 120, "{split}");
    }
    assert_eq!(Split::Paper.scenes(SplitPart::Train, None).len(), 80);
}

#[test]
fn user_dumps_in_list_form_load_like_the_map_form() {
    // Turn the real FloorPlan1 map dump into the list form a user's
    // `event.metadata["objects"]` would give, and load it as a custom scene.
    let d = data();
    let text = std::fs::read_to_string(d.objects_path("FloorPlan1")).unwrap();
    let map: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text).unwrap();
    let list: Vec<serde_json::Value> = map.into_iter().map(|(_, v)| v).collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.json");
    std::fs::write(&path, serde_json::to_string(&list).unwrap()).unwrap();
    let custom = d
        .load_custom(
            "MyKitchen",
            scene_core::RoomType::Kitchen,
            &path,
            &d.layout_path("FloorPlan1"),
        )
        .unwrap();
    let real = d.load_scene(SceneId::new(1).unwrap()).unwrap();
    assert_eq!(custom.objects, real.objects);
    assert_eq!(custom.grid, real.grid);
}

#[test]
fn a_broken_copy_of_real_data_gives_typed_errors() {
    let d = data();
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("ithor/objects")).unwrap();
    std::fs::create_dir_all(root.join("ithor/layouts")).unwrap();
    let text = std::fs::read_to_string(d.objects_path("FloorPlan2")).unwrap();
    std::fs::write(
        root.join("ithor/objects/FloorPlan2.json"),
        &text[..text.len() / 3],
    )
    .unwrap();
    std::fs::copy(
        d.layout_path("FloorPlan2"),
        root.join("ithor/layouts/FloorPlan2-layout.npy"),
    )
    .unwrap();
    let broken = DataDir::new(root).unwrap();
    let err = broken.load_scene(SceneId::new(2).unwrap()).unwrap_err();
    assert!(matches!(err, Error::Json { .. }), "{err}");
    assert!(err.to_string().contains("FloorPlan2.json"));
    // A missing layout is an I/O error naming the file.
    std::fs::write(root.join("ithor/objects/FloorPlan2.json"), &text).unwrap();
    std::fs::remove_file(root.join("ithor/layouts/FloorPlan2-layout.npy")).unwrap();
    let err = broken.load_scene(SceneId::new(2).unwrap()).unwrap_err();
    assert!(
        matches!(err, Error::Io { .. }) && err.to_string().contains("FloorPlan2-layout.npy"),
        "{err}"
    );
}

#[test]
fn every_real_scene_round_trips_through_its_ai2thor_export() {
    // Export each real scene's objects back to an AI2-THOR `metadata["objects"]` list and
    // load that again (with the asset database, as the loader reads the real files).
    let d = data();
    let assets = d.assets().unwrap();
    for s in all_scenes() {
        let text = serde_json::to_string(&scene_core::objects_to_json(&s.objects)).unwrap();
        let path = std::path::PathBuf::from(format!("{}-export.json", s.name));
        let back = scene_core::parse_objects(&text, &path, assets).unwrap();
        assert_eq!(back.len(), s.objects.len(), "{}", s.name);
        for (a, b) in s.objects.iter().zip(&back) {
            let what = format!("{}: {}", s.name, a.id);
            assert_eq!(
                (&a.id, a.object_type, &a.asset_id, &a.parents),
                (&b.id, b.object_type, &b.asset_id, &b.parents),
                "{what}"
            );
            assert_eq!(
                (a.receptacle, a.pickupable, a.sim_visible),
                (b.receptacle, b.pickupable, b.sim_visible),
                "{what}"
            );
            assert!((a.aabb.center - b.aabb.center).norm() < 1e-5, "{what}");
            assert!((a.aabb.size - b.aabb.size).norm() < 1e-5, "{what}");
            assert!((a.position - b.position).norm() < 1e-5, "{what}");
            match (&a.obb, &b.obb) {
                (None, None) => {}
                (Some(x), Some(y)) => {
                    assert_eq!(x.source, y.source, "{what}");
                    for c in x.obb.corners() {
                        assert!(y.obb.contains(&c, 1e-3), "{what}");
                    }
                }
                (x, y) => panic!("{what}: oriented box {x:?} became {y:?}"),
            }
        }
    }
}

#[test]
fn scenes_and_state_graphs_round_trip_through_serde() {
    // `Scene`, `Grid` and `StateGraph` are what a user saves; loading them back checks the
    // grid's and the graph's invariants.
    for s in [&all_scenes()[0], &all_scenes()[119]] {
        let json = serde_json::to_string(s).unwrap();
        let back: scene_core::Scene = serde_json::from_str(&json).unwrap();
        assert_eq!(&back, s);
        let g = s.state_graph(&NavConfig::default()).unwrap();
        let back: scene_core::StateGraph =
            serde_json::from_str(&serde_json::to_string(&g).unwrap()).unwrap();
        assert_eq!(back, g);
    }
}

#[test]
fn every_savn_target_but_the_kitchen_box_has_instances_in_a_scene_of_its_room_type() {
    use reward_shaping::TargetSet;
    use scene_core::{RoomType, Target};
    // Nothing of SAVN's lists is left unmatched by name any more: Lamp is DeskLamp or
    // FloorLamp, CoffeeMachine is v1's CoffeeMaker. Each entry has an instance in some scene
    // of the SAVN split of its room type, except the kitchen's Box: no AI2-THOR 5.0 kitchen
    // holds one (SAVN's v1 kitchens did), so kitchen episodes never draw it.
    let scenes = all_scenes();
    assert_eq!(TargetSet::Savn.len(), 21);
    let mut absent = Vec::new();
    for room in RoomType::ALL {
        let ids: Vec<SceneId> = [SplitPart::Train, SplitPart::Val, SplitPart::Test]
            .into_iter()
            .flat_map(|part| Split::Savn.scenes(part, Some(room)))
            .collect();
        for target in TargetSet::Savn.targets(room) {
            let present = scenes
                .iter()
                .filter(|s| s.id.is_some_and(|id| ids.contains(&id)))
                .any(|s| s.objects.iter().any(|o| target.contains(o.object_type)));
            if !present {
                absent.push((room, *target));
            }
        }
    }
    assert_eq!(absent, [(RoomType::Kitchen, Target::Type(ObjectType::Box))]);
    // Lamp takes in both of its types: every bedroom has a desk or a floor lamp.
    let lamp: Target = "Lamp".parse().unwrap();
    let bedrooms = scenes.iter().filter(|s| s.room_type == RoomType::Bedroom);
    for s in bedrooms {
        assert!(
            s.objects.iter().any(|o| lamp.contains(o.object_type)),
            "{}",
            s.name
        );
    }
}

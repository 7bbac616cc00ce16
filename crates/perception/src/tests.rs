//! Property, scene-level and golden tests of the whole pipeline.

use approx::assert_relative_eq;
use nalgebra::{Point3, Vector3};
use proptest::prelude::*;
use scene_core::{DataDir, ObjectType, Pose, Scene, SceneId, StateId};

use crate::noise::NoiseConfig;
use crate::testutil::{box_scene, typed_scene};
use crate::vocab::Vocabulary;
use crate::*;

fn pose(x: f32, z: f32, yaw: f32, horizon: f32) -> Pose {
    Pose {
        position: Point3::new(x, 0.9, z),
        yaw_deg: yaw,
        horizon_deg: horizon,
        eye_offset: 0.6,
    }
}

fn observe(scene: &Scene, cfg: &PerceptionConfig, p: &Pose) -> (ObservationBuf, Frame) {
    let vocab = Vocabulary::from_names(["Box", "Apple", "Fridge"]).unwrap();
    let s = Sensor::new(scene, &vocab, cfg).unwrap();
    let mut scratch = Scratch::default();
    let mut o = ObservationBuf::default();
    s.observe(p, 0, &mut scratch, &mut o);
    (o, scratch.frame)
}

fn small(res: u32) -> PerceptionConfig {
    PerceptionConfig::with_resolution(res)
}

prop_compose! {
    fn arb_box()(x in -3.0f32..3.0, y in 0.2f32..2.2, z in -3.0f32..3.0,
                 sx in 0.05f32..1.5, sy in 0.05f32..1.5, sz in 0.05f32..1.5,
                 yaw in prop_oneof![Just(0.0f32), -80.0f32..80.0])
                -> ((f32, f32, f32), (f32, f32, f32), f32) {
        ((x, y, z), (sx, sy, sz), yaw)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// A ray aimed at a point inside a box hits the box's surface, in front of that point,
    /// and the point just before the hit is outside the box.
    #[test]
    fn a_ray_hits_a_box_on_its_surface(b in arb_box(), ox in -4.0f32..4.0, oz in -4.0f32..4.0,
                                       f in (-0.4f32..0.4, -0.4f32..0.4, -0.4f32..0.4)) {
        let scene = box_scene(&[b]);
        let world = World::new(&scene, 2.5).unwrap();
        let obb = scene.objects[1].best_box();
        let origin = Point3::new(ox, 1.5, oz);
        prop_assume!(!obb.contains(&origin, 0.01));
        let target = obb.center + obb.rotation * obb.half_extents.component_mul(
            &(Vector3::new(f.0, f.1, f.2) * 2.0));
        // A box may reach below the floor; aim at a part above it.
        prop_assume!(target.y > 0.01);
        let dir = target - origin;
        let hit = world.cast(&origin, &dir);
        prop_assert_eq!(hit.instance, 1);
        prop_assert!(hit.t > 0.0 && hit.t <= 1.0 + 1e-4);
        let p = origin + dir * hit.t;
        prop_assert!(obb.contains(&p, 1e-3));
        let before = origin + dir * (hit.t - 2e-3 / dir.norm());
        prop_assert!(!obb.contains(&before, 0.0));
    }

    /// Every pixel of an object lies inside its box, the box is tight, and the pixel count and
    /// the mean depth over its pixels match the frame.
    #[test]
    fn boxes_contain_all_of_an_objects_pixels(boxes in prop::collection::vec(arb_box(), 1..6),
                                              yaw in 0.0f32..360.0, h in -30.0f32..60.0) {
        let scene = box_scene(&boxes);
        let (o, f) = observe(&scene, &small(48), &pose(0.0, 0.0, yaw, h));
        for d in &o.detections {
            let (mut n, mut sum) = (0u32, 0.0f32);
            let [x1, y1, x2, y2] = d.bbox;
            let (mut tx, mut ty) = (false, false);
            for y in 0..48u32 {
                for x in 0..48u32 {
                    let id = f.instance_at(x, y);
                    let mine = id == d.object || (id == FLOOR && usize::from(d.object) == scene.floor);
                    if mine {
                        prop_assert!(x >= u32::from(x1) && x < u32::from(x2) && y >= u32::from(y1) && y < u32::from(y2));
                        n += 1;
                        sum += f.depth_at(x, y);
                        tx |= x == u32::from(x1);
                        ty |= y == u32::from(y1);
                    }
                }
            }
            prop_assert!(tx && ty, "the box is tight");
            prop_assert_eq!(n, d.pixels);
            prop_assert!((sum / n as f32 - d.object_depth).abs() < 1e-3);
            prop_assert!(d.box_area() >= d.pixels);
        }
    }

    /// Raising the visibility distance never hides an object.
    #[test]
    fn visibility_is_monotone_in_the_distance(boxes in prop::collection::vec(arb_box(), 1..6),
                                              yaw in 0.0f32..360.0, d1 in 0.0f32..3.0, extra in 0.0f32..2.0) {
        let scene = box_scene(&boxes);
        let p = pose(0.0, 0.0, yaw, 30.0);
        for rule in [VisibilityRule::ObjectExtent, VisibilityRule::SeenPoint] {
            let near = PerceptionConfig { visibility_distance: d1, visibility_rule: rule, ..small(32) };
            let far = PerceptionConfig { visibility_distance: d1 + extra, visibility_rule: rule, ..small(32) };
            let (a, _) = observe(&scene, &near, &p);
            let (b, _) = observe(&scene, &far, &p);
            for v in &a.visible {
                prop_assert!(b.visible.contains(v));
            }
        }
    }

    /// The fractions of each feature cell sum to one, and the context lies in [0, 1].
    #[test]
    fn feature_cells_partition_the_pixels(boxes in prop::collection::vec(arb_box(), 1..6),
                                          yaw in 0.0f32..360.0, res in 7u32..40) {
        let scene = box_scene(&boxes);
        let (o, _) = observe(&scene, &small(res), &pose(0.0, 0.0, yaw, 0.0));
        let nodes = o.context.len() / CONTEXT_COLS;
        for cell in 0..CELLS {
            let s: u32 = (0..=nodes).map(|c| u32::from(o.semantic[c * CELLS + cell])).sum();
            // Each of the N + 1 channels rounds by at most half a unit.
            prop_assert!((s as i32 - 255).unsigned_abs() <= (nodes as u32).div_ceil(2) + 1, "{}", s);
            prop_assert!(o.cell_depth[cell] > 0.0);
        }
        prop_assert!(o.context.iter().all(|v| (0.0..=1.0).contains(v)));
    }
}

#[test]
fn a_wall_facing_the_camera_has_constant_depth() {
    // The test room spans x, z in -5..5 (plus the grid's margin, inside it).
    let scene = box_scene(&[]);
    let world = World::new(&scene, 2.5).unwrap();
    let (lo, hi) = world.room();
    for (yaw, wall, along_z) in [
        (0.0, hi.z, true),
        (90.0, hi.x, false),
        (180.0, lo.z, true),
        (270.0, lo.x, false),
    ] {
        for (ex, ez) in [(0.0, 0.0), (1.3, -0.7)] {
            let cam = Camera::look(Point3::new(ex, 1.2, ez), yaw, 0.0, 90.0, 32, 32);
            let mut f = Frame::new(1, 1);
            world.render(&cam, &mut f);
            let eye_along = if along_z { ez } else { ex };
            let expected = (wall - eye_along).abs();
            let mut walls = 0;
            for y in 0..32 {
                for x in 0..32 {
                    if f.instance_at(x, y) == WALL && (f.depth_at(x, y) - expected).abs() < 1e-3 {
                        walls += 1;
                    }
                }
            }
            // The central pixels see only the facing wall (at 90° the side walls fill the
            // frame's edges).
            for x in 12..20 {
                assert_eq!(f.instance_at(x, 16), WALL);
                assert_relative_eq!(f.depth_at(x, 16), expected, epsilon = 1e-4);
            }
            assert!(walls >= 32 * 4, "{walls}");
        }
    }
}

#[test]
fn an_object_behind_another_is_not_visible() {
    let apple = (ObjectType::Apple, (0.0, 1.45, 1.2), (0.1, 0.1, 0.1), 0.0);
    let wall = (ObjectType::Fridge, (0.0, 1.0, 0.8), (1.0, 2.0, 0.2), 0.0);
    let p = pose(0.0, 0.0, 0.0, 0.0);
    for rule in [VisibilityRule::ObjectExtent, VisibilityRule::SeenPoint] {
        let cfg = PerceptionConfig {
            visibility_rule: rule,
            ..small(64)
        };
        let (alone, _) = observe(&typed_scene(&[apple]), &cfg, &p);
        assert!(alone.visible.contains(&1), "the apple alone is visible");
        let (hidden, _) = observe(&typed_scene(&[apple, wall]), &cfg, &p);
        assert!(!hidden.visible.contains(&1), "the fridge hides the apple");
        assert!(hidden.detections.iter().all(|d| d.object != 1));
        assert!(hidden.visible.contains(&2));
        // Too far: the same apple 1.7 m away is in frame but not visible.
        let far = (ObjectType::Apple, (0.0, 1.45, 1.7), (0.1, 0.1, 0.1), 0.0);
        let (o, _) = observe(&typed_scene(&[far]), &cfg, &p);
        assert!(o.view().detection(1).is_some_and(|d| !d.visible));
    }
}

#[test]
fn objects_in_open_receptacles_show_through_their_box() {
    let mut scene = typed_scene(&[
        (ObjectType::Sink, (0.0, 0.9, 1.0), (0.6, 0.4, 0.6), 0.0),
        (ObjectType::Apple, (0.0, 0.95, 1.0), (0.1, 0.1, 0.1), 0.0),
    ]);
    scene.objects[1].receptacle = true;
    let p = pose(0.0, 0.0, 0.0, 45.0);
    let (o, _) = observe(&scene, &small(64), &p);
    assert!(o.visible.contains(&2), "the apple in the sink is seen");
    scene.objects[1].object_type = ObjectType::Fridge;
    let (o, _) = observe(&scene, &small(64), &p);
    assert!(!o.visible.contains(&2), "a closed fridge hides it");
}

#[test]
fn detector_noise_is_seeded_and_leaves_visibility_alone() {
    let scene = box_scene(&[
        ((0.0, 1.0, 1.0), (0.4, 0.4, 0.4), 0.0),
        ((0.8, 1.0, 1.2), (0.3, 0.3, 0.3), 0.0),
        ((-0.8, 1.2, 1.0), (0.3, 0.6, 0.3), 0.0),
    ]);
    let p = pose(0.0, 0.0, 0.0, 20.0);
    let clean_cfg = small(64);
    let noisy_cfg = PerceptionConfig {
        noise: NoiseConfig {
            seed: 5,
            depth_sigma: 0.05,
            depth_missing: 0.1,
            miss_rate: 0.5,
            box_jitter: 0.1,
            false_positive_rate: 1.0,
        },
        ..small(64)
    };
    let (clean, _) = observe(&scene, &clean_cfg, &p);
    let (a, _) = observe(&scene, &noisy_cfg, &p);
    let (b, _) = observe(&scene, &noisy_cfg, &p);
    assert_eq!(a, b, "the same seed gives the same noise");
    assert_eq!(a.visible, clean.visible, "visibility is ground truth");
    assert_ne!(a.detections, clean.detections);
    let mut other = noisy_cfg.clone();
    other.noise.seed = 6;
    let (c, _) = observe(&scene, &other, &p);
    assert_ne!(c.cell_depth, a.cell_depth);
}

/// Builds a prepared scene from the tiny test room at 16 px.
fn tiny_prepared() -> (Scene, Vocabulary, PerceptionConfig, PreparedScene) {
    let scene = box_scene(&[
        ((0.0, 1.0, 1.5), (0.5, 0.5, 0.5), 0.0),
        ((1.5, 0.5, -1.0), (0.4, 1.0, 0.4), 20.0),
    ]);
    let vocab = Vocabulary::from_names(["Box", "Apple"]).unwrap();
    let cfg = small(16);
    let p = PreparedScene::build(&scene, &vocab, &cfg).unwrap();
    (scene, vocab, cfg, p)
}

#[test]
fn prepared_scenes_round_trip_and_match_direct_observation() {
    let (scene, vocab, cfg, p) = tiny_prepared();
    assert_eq!(p.len(), scene.grid.len() * 16);
    let back = PreparedScene::from_bytes(&p.to_bytes()).unwrap();
    assert_eq!(back, p);
    let sensor = Sensor::new(&scene, &vocab, &cfg).unwrap();
    let mut s = Scratch::default();
    let mut o = ObservationBuf::default();
    for id in [0u32, 7, 100, p.len() as u32 - 1] {
        let pose = cfg.nav.pose(&p.graph().state(StateId(id)));
        sensor.observe(&pose, u64::from(id), &mut s, &mut o);
        let v = p.observation(StateId(id));
        assert_eq!(v.detections, &o.detections[..]);
        assert_eq!(v.visible, &o.visible[..]);
        assert_eq!(v.semantic, &o.semantic[..]);
        assert_eq!(v.context, &o.context[..]);
    }
    // Goal states are exactly the states where some Box is visible.
    let goals = p.goal_states(ObjectType::Box);
    assert!(!goals.is_empty());
    for s in 0..p.len() as u32 {
        let id = StateId(s);
        assert_eq!(
            goals.binary_search(&id).is_ok(),
            p.type_visible(id, ObjectType::Box)
        );
    }
    assert_eq!(p.visible_objects().filter(|i| *i != scene.floor).count(), 2);
    let d = p.graph().distances_to(goals.iter().copied());
    assert_eq!(d.actions(goals[0]), Some(0));
}

#[test]
fn corrupted_truncated_and_stale_files_are_rejected_and_rebuilt() {
    let (scene, vocab, cfg, p) = tiny_prepared();
    let bytes = p.to_bytes();
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 0x40;
    assert!(
        PreparedScene::from_bytes(&flipped)
            .unwrap_err()
            .contains("checksum")
    );
    assert!(PreparedScene::from_bytes(&bytes[..bytes.len() - 3]).is_err());
    assert!(PreparedScene::from_bytes(&bytes[..10]).is_err());
    let mut version = bytes.clone();
    version[8] = 99;
    assert!(
        PreparedScene::from_bytes(&version)
            .unwrap_err()
            .contains("version")
    );
    let mut magic = bytes.clone();
    magic[0] = b'X';
    assert!(PreparedScene::from_bytes(&magic).is_err());

    let dir = tempfile::tempdir().unwrap();
    let (a, how) = PreparedScene::load_or_build(dir.path(), &scene, &vocab, &cfg, None).unwrap();
    assert_eq!(how, Provenance::BuiltMissing);
    let (b, how) = PreparedScene::load_or_build(dir.path(), &scene, &vocab, &cfg, None).unwrap();
    assert_eq!(how, Provenance::Loaded);
    assert_eq!(a, b);
    let path = dir.path().join(PreparedScene::file_name(&scene.name, &cfg));
    let mut on_disk = std::fs::read(&path).unwrap();
    let mid = on_disk.len() / 2;
    on_disk[mid] ^= 1;
    std::fs::write(&path, &on_disk).unwrap();
    let (c, how) = PreparedScene::load_or_build(dir.path(), &scene, &vocab, &cfg, None).unwrap();
    assert!(
        matches!(how, Provenance::Rebuilt(ref why) if why.contains("checksum")),
        "{how:?}"
    );
    assert_eq!(c, a);
    // Stale: the scene data changed (an object moved), or the vocabulary did.
    let mut moved = scene.clone();
    moved.objects[1].aabb.center.x += 0.01;
    let e = PreparedScene::read_checked(&path, &moved, &vocab, &cfg).unwrap_err();
    assert!(e.to_string().contains("scene data"), "{e}");
    let other_vocab = Vocabulary::from_names(["Box"]).unwrap();
    assert!(PreparedScene::read_checked(&path, &scene, &other_vocab, &cfg).is_err());
    let (_, how) = PreparedScene::load_or_build(dir.path(), &moved, &vocab, &cfg, None).unwrap();
    assert!(matches!(how, Provenance::Rebuilt(_)));
}

fn data() -> DataDir {
    DataDir::discover(None).unwrap()
}

fn real(name: &str) -> Scene {
    data().load_scene(name.parse::<SceneId>().unwrap()).unwrap()
}

/// Golden frames: the depth (bit patterns) and instance images of FloorPlan1 at the agent
/// pose (x −1.0, z 1.0, rotation 270°, horizon 30°), 128 px, default settings.
///
/// It protects the camera model, the room shell, box geometry (including oriented boxes from
/// the asset database), the open-receptacle rule and pixel sampling: any change to what a
/// frame shows changes the digest. If a change is intended, check the picture with
/// `objnav render FloorPlan1 --pose=-1,1,270,30 --resolution 128`, then re-mint by running
/// `cargo test -p perception --release golden -- --nocapture` and copying the printed digest.
const GOLDEN_FLOORPLAN1: u64 = 0x3aac_7c33_470f_8322;

#[test]
fn golden_frame_digest() {
    let scene = real("FloorPlan1");
    let vocab = Vocabulary::load(&data()).unwrap();
    let cfg = PerceptionConfig::with_resolution(128);
    let s = Sensor::new(&scene, &vocab, &cfg).unwrap();
    let mut f = Frame::default();
    s.render(
        &Pose {
            position: Point3::new(-1.0, cfg.nav.agent_y, 1.0),
            yaw_deg: 270.0,
            horizon_deg: 30.0,
            eye_offset: cfg.nav.eye_offset,
        },
        &mut f,
    );
    let digest = f.digest();
    eprintln!("golden digest: {digest:#018x}");
    assert_eq!(
        digest, GOLDEN_FLOORPLAN1,
        "see GOLDEN_FLOORPLAN1's doc to re-mint"
    );
}

#[test]
fn a_real_scene_prepares_with_reachable_goals() {
    let scene = real("FloorPlan1");
    let vocab = Vocabulary::load(&data()).unwrap();
    let cfg = PerceptionConfig::with_resolution(32);
    let p = PreparedScene::build(&scene, &vocab, &cfg).unwrap();
    let toaster = p.goal_states(ObjectType::Toaster);
    assert!(!toaster.is_empty());
    let d = p.graph().distances_to(toaster.iter().copied());
    let reachable = (0..p.len() as u32)
        .filter(|s| d.actions(StateId(*s)).is_some())
        .count();
    assert!(reachable > p.len() / 2, "{reachable} of {}", p.len());
    // Every visible object of a state is within the visibility distance.
    for s in 0..p.len() as u32 {
        let o = p.observation(StateId(s));
        for v in o.visible {
            let d = o.detection(*v).unwrap();
            assert!(d.visible && d.horizontal_distance <= cfg.visibility_distance);
        }
    }
}

/// Agreement with AI2-THOR's own `visible` flags at each scene's default start pose over all
/// 120 scenes (position from the `distance` fields; horizon 0; the heading among 0°, 90°,
/// 180°, 270° that agrees best), at 300 px and default settings. The floor is what
/// `docs/PERCEPTION.md` reports; the test fails if either falls below it.
#[test]
fn visibility_agrees_with_ai2thor_on_all_120_scenes() {
    use rayon::prelude::*;
    let data = data();
    let cfg = PerceptionConfig::default();
    let ids: Vec<SceneId> = SceneId::all().collect();
    let results: Vec<_> = ids
        .par_iter()
        .map(|id| {
            let scene = data.load_scene(*id).unwrap();
            let r = calibrate::calibrate_scene(&scene, &cfg, &[0.0, 90.0, 180.0, 270.0], &[0.0])
                .unwrap()
                .expect("every scene records distances");
            assert!(r.residual < 1e-3, "{}: residual {}", r.scene, r.residual);
            r.agreement
        })
        .collect();
    let mut total = calibrate::Agreement::default();
    for a in &results {
        total.add(a);
    }
    eprintln!(
        "{total:?} precision {:.4} recall {:.4}",
        total.precision(),
        total.recall()
    );
    assert_eq!(
        total.total(),
        5672,
        "every object of every scene is counted"
    );
    assert!(
        total.precision() >= 0.853,
        "precision {:.4}",
        total.precision()
    );
    assert!(total.recall() >= 0.946, "recall {:.4}", total.recall());
}

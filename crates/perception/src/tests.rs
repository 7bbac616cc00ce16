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
        let boxes = BoxScene::new(&scene, 2.5).unwrap();
        let obb = scene.objects[1].best_box();
        let origin = Point3::new(ox, 1.5, oz);
        prop_assume!(!obb.contains(&origin, 0.01));
        let target = obb.center + obb.rotation * obb.half_extents.component_mul(
            &(Vector3::new(f.0, f.1, f.2) * 2.0));
        // A box may reach below the floor; aim at a part above it.
        prop_assume!(target.y > 0.01);
        let dir = target - origin;
        let hit = boxes.cast(&origin, &dir);
        prop_assert_eq!(hit.instance, 1);
        prop_assert!(hit.t > 0.0 && hit.t <= 1.0 + 1e-4);
        let p = origin + dir * hit.t;
        prop_assert!(obb.contains(&p, 1e-3));
        let before = origin + dir * (hit.t - 2e-3 / dir.norm());
        prop_assert!(!obb.contains(&before, 0.0));
    }

    /// Every pixel of an object lies inside its box, the box is tight on all four sides, and
    /// the pixel count, the mean depth over its pixels, the mean depth over the whole box
    /// region and the camera distance match the frame and the geometry.
    #[test]
    fn boxes_contain_all_of_an_objects_pixels(boxes in prop::collection::vec(arb_box(), 1..6),
                                              yaw in 0.0f32..360.0, h in -30.0f32..60.0) {
        let scene = box_scene(&boxes);
        let p = pose(0.0, 0.0, yaw, h);
        let (o, f) = observe(&scene, &small(48), &p);
        // Every object pixel in the frame belongs to a detection.
        let mut in_frame = std::collections::BTreeSet::new();
        for y in 0..48u32 {
            for x in 0..48u32 {
                let id = f.instance_at(x, y);
                if is_object(id) {
                    in_frame.insert(id);
                } else if id == FLOOR {
                    in_frame.insert(scene.floor as u16);
                }
            }
        }
        let detected: std::collections::BTreeSet<u16> = o.detections.iter().map(|d| d.object).collect();
        prop_assert_eq!(detected, in_frame);
        for d in &o.detections {
            let (mut n, mut sum) = (0u32, 0.0f32);
            let [x1, y1, x2, y2] = d.bbox;
            let (mut tx, mut ty, mut tx2, mut ty2) = (false, false, false, false);
            let (mut box_sum, mut box_n) = (0.0f64, 0u32);
            for y in 0..48u32 {
                for x in 0..48u32 {
                    let inside = x >= u32::from(x1) && x < u32::from(x2) && y >= u32::from(y1) && y < u32::from(y2);
                    if inside {
                        box_sum += f64::from(f.depth_at(x, y));
                        box_n += 1;
                    }
                    let id = f.instance_at(x, y);
                    let mine = id == d.object || (id == FLOOR && usize::from(d.object) == scene.floor);
                    if mine {
                        prop_assert!(inside);
                        n += 1;
                        sum += f.depth_at(x, y);
                        tx |= x == u32::from(x1);
                        ty |= y == u32::from(y1);
                        tx2 |= x + 1 == u32::from(x2);
                        ty2 |= y + 1 == u32::from(y2);
                    }
                }
            }
            prop_assert!(tx && ty && tx2 && ty2, "the box is tight");
            prop_assert_eq!(n, d.pixels);
            prop_assert_eq!(box_n, d.box_area());
            prop_assert!((sum / n as f32 - d.object_depth).abs() < 1e-3);
            prop_assert!(((box_sum / f64::from(box_n)) as f32 - d.box_depth).abs() < 1e-3);
            prop_assert!(d.box_area() >= d.pixels);
            let centre = scene.objects[usize::from(d.object)].best_box().center;
            prop_assert!(((centre - p.eye()).norm() - d.distance).abs() < 1e-4);
        }
    }

    /// A ray along the normal of any face of a (turned) box, started `gap` metres outside it,
    /// hits that face at exactly `t = gap`; the opposite ray misses the box.
    #[test]
    fn a_ray_along_a_face_normal_hits_at_the_analytic_distance(
        b in arb_box(), axis in 0usize..3, sign in prop_oneof![Just(-1.0f32), Just(1.0f32)],
        u in -0.9f32..0.9, v in -0.9f32..0.9, gap in 0.05f32..2.0,
    ) {
        let scene = box_scene(&[b]);
        let boxes = BoxScene::new(&scene, 2.5).unwrap();
        let obb = scene.objects[1].best_box();
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        let mut local = Vector3::zeros();
        local[axis] = sign * (obb.half_extents[axis] + gap);
        local[a1] = u * obb.half_extents[a1];
        local[a2] = v * obb.half_extents[a2];
        let origin = obb.center + obb.rotation * local;
        let mut normal = Vector3::zeros();
        normal[axis] = sign;
        let dir = -(obb.rotation * normal);
        let hit_point = origin + dir * gap;
        // Keep the ray inside the room, above the floor and below the ceiling.
        prop_assume!(origin.y > 0.02 && origin.y < 2.4 && hit_point.y > 0.02);
        prop_assume!(origin.x.abs() < 4.8 && origin.z.abs() < 4.8);
        let hit = boxes.cast(&origin, &dir);
        prop_assert_eq!(hit.instance, 1);
        prop_assert!((hit.t - gap).abs() < 1e-4, "t {} vs gap {}", hit.t, gap);
        prop_assert!(boxes.cast(&origin, &(-dir)).instance != 1);
    }

    /// A flat surface square to the camera's forward axis, at any heading and pitch, shows the
    /// same depth in every pixel: depth is measured along the forward axis, not along the ray.
    #[test]
    fn a_surface_facing_the_camera_has_constant_depth(
        ex in -2.0f32..2.0, ey in 0.8f32..1.8, ez in -2.0f32..2.0,
        yaw in 0.0f32..360.0, h in -30.0f32..45.0, dist in 0.5f32..2.5,
    ) {
        let eye = Point3::new(ex, ey, ez);
        let cam = Camera::look(eye, yaw, h, 90.0, 32, 32);
        // The centre of the surface is above the floor (else the floor hides it).
        prop_assume!((eye + cam.forward * dist).y > 0.1);
        let rotation = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(
            &[cam.right, cam.up, cam.forward],
        ));
        let obb = scene_core::Obb {
            center: eye + cam.forward * (dist + 0.05),
            rotation,
            half_extents: Vector3::new(1.0, 1.0, 0.05),
        };
        let mut scene = typed_scene(&[(ObjectType::Box, (0.0, 1.0, 0.0), (1.0, 1.0, 1.0), 0.0)]);
        scene.objects[1].obb = Some(scene_core::OrientedBox { obb, source: scene_core::ObbSource::Solved });
        scene.objects[1].aabb = obb.aabb();
        let boxes = BoxScene::new(&scene, 2.5).unwrap();
        let mut f = Frame::default();
        boxes.render(&cam, &mut f);
        prop_assert_eq!(f.instance_at(16, 16), 1, "the surface fills the centre");
        let mut seen = 0;
        for y in 0..32 {
            for x in 0..32 {
                if f.instance_at(x, y) == 1 {
                    seen += 1;
                    prop_assert!((f.depth_at(x, y) - dist).abs() < 1e-4 * dist.max(1.0),
                        "pixel {},{}: {} vs {}", x, y, f.depth_at(x, y), dist);
                }
            }
        }
        prop_assert!(seen >= 4);
    }

    /// A small object straight ahead is visible alone and invisible (and undetected) behind a
    /// larger box placed halfway, at any heading and under both visibility rules.
    #[test]
    fn an_object_behind_another_is_never_visible(
        yaw in 0.0f32..360.0, dist in 0.8f32..1.4, size in 0.08f32..0.2,
    ) {
        let (sy, cy) = yaw.to_radians().sin_cos();
        let eye_y = 1.5;
        let apple = (ObjectType::Apple, (sy * dist, eye_y, cy * dist), (size, size, size), 0.0);
        let half = dist / 2.0;
        let wall = (ObjectType::Fridge, (sy * half, eye_y, cy * half), (1.0, 1.0, 0.1), if yaw == 0.0 { 360.0 } else { yaw });
        let p = pose(0.0, 0.0, yaw, 0.0);
        for rule in [VisibilityRule::ObjectExtent, VisibilityRule::SeenPoint] {
            let cfg = PerceptionConfig { visibility_rule: rule, ..small(64) };
            let (alone, _) = observe(&typed_scene(&[apple]), &cfg, &p);
            prop_assert!(alone.visible.contains(&1), "the object alone is visible");
            let (hidden, _) = observe(&typed_scene(&[apple, wall]), &cfg, &p);
            prop_assert!(!hidden.visible.contains(&1));
            prop_assert!(hidden.detections.iter().all(|d| d.object != 1));
            prop_assert!(hidden.visible.contains(&2));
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
        let (o, f) = observe(&scene, &small(res), &pose(0.0, 0.0, yaw, 0.0));
        let nodes = o.context.len() / CONTEXT_COLS;
        for cell in 0..CELLS {
            let s: u32 = (0..=nodes).map(|c| u32::from(o.semantic[c * CELLS + cell])).sum();
            // Each of the N + 1 channels rounds by at most half a unit.
            prop_assert!((s as i32 - 255).unsigned_abs() <= (nodes as u32).div_ceil(2) + 1, "{}", s);
            prop_assert!(o.cell_depth[cell] > 0.0);
        }
        prop_assert!(o.context.iter().all(|v| (0.0..=1.0).contains(v)));
        // The map as documented: cell (r, c) covers rows r·H/7 .. (r+1)·H/7 (and columns
        // alike); node 0 ("Box") is the fraction of its pixels showing a Box, the last
        // fraction channel everything else, the depth channel the cell's mean depth.
        let n = res as usize;
        for r in 0..GRID {
            for c in 0..GRID {
                let (mut boxes_px, mut total, mut depth) = (0u32, 0u32, 0.0f64);
                for y in r * n / GRID..(r + 1) * n / GRID {
                    for x in c * n / GRID..(c + 1) * n / GRID {
                        total += 1;
                        boxes_px += u32::from(is_object(f.instance_at(x as u32, y as u32))
                            && usize::from(f.instance_at(x as u32, y as u32)) != scene.floor);
                        depth += f64::from(f.depth_at(x as u32, y as u32));
                    }
                }
                let want = (boxes_px as f32 / total as f32 * 255.0).round() as u8;
                prop_assert_eq!(o.semantic[r * GRID + c], want, "cell {},{}", r, c);
                let other = ((total - boxes_px) as f32 / total as f32 * 255.0).round() as u8;
                prop_assert_eq!(o.semantic[(nodes * GRID + r) * GRID + c], other);
                prop_assert!(((depth / f64::from(total)) as f32 - o.view().cell_depth[r * GRID + c]).abs() < 1e-3);
            }
        }
        // MJOLNIR's context of node 0 from the Box detections (docs/PROTOCOL.md §4.4).
        let dets: Vec<&Detection> = o.detections.iter().filter(|d| d.object_type == ObjectType::Box).collect();
        let ctx = &o.context[..CONTEXT_COLS];
        if dets.is_empty() {
            prop_assert!(ctx.iter().all(|v| *v == 0.0));
        } else {
            let w = res as f32;
            let k = dets.len() as f32;
            let mx: f32 = dets.iter().map(|d| f32::from(d.bbox[0]) + f32::from(d.bbox[2])).sum::<f32>() / (2.0 * k) / w;
            let my: f32 = dets.iter().map(|d| f32::from(d.bbox[1]) + f32::from(d.bbox[3])).sum::<f32>() / (2.0 * k) / w;
            let ux = dets.iter().map(|d| d.bbox[2]).max().unwrap() - dets.iter().map(|d| d.bbox[0]).min().unwrap();
            let uy = dets.iter().map(|d| d.bbox[3]).max().unwrap() - dets.iter().map(|d| d.bbox[1]).min().unwrap();
            let area = f32::from(ux) * f32::from(uy) / (w * w);
            for (got, want) in ctx.iter().zip([1.0, mx, my, area]) {
                prop_assert!((got - want).abs() < 1e-5, "{:?} vs {:?}", ctx, [1.0, mx, my, area]);
            }
        }
    }
}

#[test]
fn a_wall_facing_the_camera_has_constant_depth() {
    // The test room spans x, z in -5..5 (plus the grid's margin, inside it).
    let scene = box_scene(&[]);
    let boxes = BoxScene::new(&scene, 2.5).unwrap();
    let (lo, hi) = boxes.room();
    for (yaw, wall, along_z) in [
        (0.0, hi.z, true),
        (90.0, hi.x, false),
        (180.0, lo.z, true),
        (270.0, lo.x, false),
    ] {
        for (ex, ez) in [(0.0, 0.0), (1.3, -0.7)] {
            let cam = Camera::look(Point3::new(ex, 1.2, ez), yaw, 0.0, 90.0, 32, 32);
            let mut f = Frame::new(1, 1);
            boxes.render(&cam, &mut f);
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

fn data() -> DataDir {
    DataDir::new(ithor_data::shipped().expect("the shipped data")).expect("a data folder")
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

//! The renderer against brute force and against the per-ray loop it replaced.

use approx::assert_relative_eq;
use proptest::prelude::*;
use scene_core::ObjectType;

use super::*;
use crate::testutil::{TypedBox, box_scene, typed_scene};

#[test]
fn a_ray_hits_a_box_where_geometry_says() {
    // A 1 m cube centred 3 m ahead of the origin along +z.
    let scene = box_scene(&[((0.0, 1.5, 3.0), (1.0, 1.0, 1.0), 0.0)]);
    let w = BoxScene::new(&scene, 2.5).unwrap();
    let hit = w.cast(&Point3::new(0.0, 1.5, 0.0), &Vector3::z());
    assert_relative_eq!(hit.t, 2.5, epsilon = 1e-5);
    assert_eq!(hit.instance, 1);
    let miss = w.cast(&Point3::new(0.0, 1.5, 0.0), &Vector3::new(0.0, 0.0, -1.0));
    assert_eq!(miss.instance, WALL);
}

#[test]
fn rendered_frames_agree_with_brute_force() {
    let scene = box_scene(&[
        ((0.0, 1.0, 3.0), (1.0, 2.0, 1.0), 0.0),
        ((0.6, 0.5, 2.0), (0.4, 0.4, 0.4), 30.0),
        ((-1.0, 1.8, 2.5), (0.5, 0.2, 0.8), 0.0),
    ]);
    let w = BoxScene::new(&scene, 2.5).unwrap();
    let cam = Camera::look(Point3::new(0.0, 1.5, 0.0), 10.0, 20.0, 90.0, 40, 40);
    let mut f = Frame::new(1, 1);
    w.render(&cam, &mut f);
    for y in 0..40 {
        for x in 0..40 {
            let h = w.cast(&cam.eye, &cam.pixel_dir(x, y));
            assert_eq!(f.instance_at(x, y), h.instance, "pixel {x},{y}");
            assert_relative_eq!(f.depth_at(x, y), h.t, epsilon = 1e-4);
        }
    }
}

/// The renderer before tiles were traced together (kept as the reference): per frame, cull
/// the boxes against the frustum and sort them by depth bound; per 8×8 tile, keep those
/// whose bounding sphere meets the tile's sub-frustum; per pixel, cast against the shell, test
/// the tile's boxes in order until one's bound passes the best hit, then descend into open
/// receptacles.
fn reference_render(s: &BoxScene, cam: &Camera) -> (Vec<f32>, Vec<u16>) {
    struct Cand {
        prim: u32,
        zmin: f32,
        origin: Vector3<f32>,
        rel: Vector3<f32>,
        radius: f32,
    }
    let t = cam.tan_half;
    let planes = [
        (cam.right - cam.forward * t).normalize(),
        (-cam.right - cam.forward * t).normalize(),
        (cam.up - cam.forward * t).normalize(),
        (-cam.up - cam.forward * t).normalize(),
    ];
    let mut cands = Vec::new();
    for (pi, p) in s.prims.iter().enumerate() {
        let rel = p.center - cam.eye.coords;
        let zc = rel.dot(&cam.forward);
        let extent: f32 = (0..3)
            .map(|a| p.half[a] * p.axes[a].dot(&cam.forward).abs())
            .sum();
        if zc + extent <= 0.0 || planes.iter().any(|n| rel.dot(n) > p.radius) {
            continue;
        }
        let origin = local_origin(p, &cam.eye);
        if (0..3).all(|a| origin[a].abs() <= p.half[a]) {
            continue;
        }
        cands.push(Cand {
            prim: pi as u32,
            zmin: zc - extent,
            origin,
            rel,
            radius: p.radius,
        });
    }
    cands.sort_by(|a, b| a.zmin.total_cmp(&b.zmin));
    let (w, h) = (cam.width, cam.height);
    let mut depth = vec![0.0; (w * h) as usize];
    let mut instance = vec![MISS; (w * h) as usize];
    for ty in (0..h).step_by(8) {
        for tx in (0..w).step_by(8) {
            let (x1, y1) = ((tx + 8).min(w), (ty + 8).min(h));
            let u0 = ((2.0 * tx as f32) / w as f32 - 1.0) * t;
            let u1 = ((2.0 * x1 as f32) / w as f32 - 1.0) * t;
            let v0 = (1.0 - (2.0 * y1 as f32) / h as f32) * t;
            let v1 = (1.0 - (2.0 * ty as f32) / h as f32) * t;
            let planes = [
                (cam.right - cam.forward * u1).normalize(),
                (cam.forward * u0 - cam.right).normalize(),
                (cam.up - cam.forward * v1).normalize(),
                (cam.forward * v0 - cam.up).normalize(),
            ];
            let list: Vec<&Cand> = cands
                .iter()
                .filter(|c| planes.iter().all(|n| c.rel.dot(n) <= c.radius))
                .collect();
            for y in ty..y1 {
                for x in tx..x1 {
                    let d = cam.dir_uv(cam.u_of(x as f32), cam.v_of(y as f32));
                    let inv = d.map(|c| 1.0 / c);
                    let (mut t, mut inst) = s.shell(&cam.eye, &d);
                    let mut best = None;
                    for c in &list {
                        if c.zmin >= t {
                            break;
                        }
                        if let Some((t0, _)) = slab(&s.prims[c.prim as usize], &c.origin, &d, &inv)
                            && t0 < t
                        {
                            t = t0;
                            best = Some(c.prim as usize);
                        }
                    }
                    if let Some(b) = best {
                        (t, inst) = s.descend(b, &cam.eye, &d, &inv, t);
                    }
                    depth[(y * w + x) as usize] = t;
                    instance[(y * w + x) as usize] = inst;
                }
            }
        }
    }
    (depth, instance)
}

/// A box on a 5 cm grid (so that faces touch, line up with the camera and tie), turned or not.
fn grid_box() -> impl Strategy<Value = ((f32, f32, f32), (f32, f32, f32), f32)> {
    (
        (-30i32..30, 1i32..44, -30i32..30),
        (1i32..30, 1i32..30, 1i32..30),
        prop_oneof![3 => Just(0.0f32), 1 => Just(45.0f32), 1 => -80.0f32..80.0],
    )
        .prop_map(|((x, y, z), (sx, sy, sz), yaw)| {
            let g = |v: i32| v as f32 * 0.05;
            ((g(x), g(y), g(z)), (g(sx), g(sy), g(sz)), yaw)
        })
}

/// A scene of grid boxes, the first `open` of them open receptacles (counters), each with
/// up to three smaller boxes inside it.
fn receptacle_scene() -> impl Strategy<Value = Scene> {
    (
        prop::collection::vec(grid_box(), 1..10),
        0usize..4,
        prop::collection::vec(((0.1f32..0.9, 0.1f32..0.9, 0.1f32..0.9), 0.1f32..0.5), 0..8),
    )
        .prop_map(|(boxes, open, inner)| {
            let open = open.min(boxes.len());
            let mut spec: Vec<TypedBox> = boxes
                .iter()
                .enumerate()
                .map(|(i, b)| {
                    let t = if i < open {
                        ObjectType::CounterTop
                    } else {
                        ObjectType::Apple
                    };
                    (t, b.0, b.1, b.2)
                })
                .collect();
            for (k, (f, s)) in inner.iter().enumerate().filter(|_| open > 0) {
                let (_, c, size, _) = spec[k % open];
                let at = |c: f32, size: f32, f: f32| c + (f - 0.5) * size * 0.8;
                spec.push((
                    ObjectType::Apple,
                    (
                        at(c.0, size.0, f.0),
                        at(c.1, size.1, f.1),
                        at(c.2, size.2, f.2),
                    ),
                    (size.0 * s, size.1 * s, size.2 * s),
                    0.0,
                ));
            }
            let mut scene = typed_scene(&spec);
            for o in scene.objects.iter_mut().skip(1).take(open) {
                o.receptacle = true;
            }
            scene
        })
}

/// A camera on the agents' grid or anywhere, at the agents' headings and horizons or any,
/// sometimes outside the room (rays that leave the shell miss).
fn any_camera() -> impl Strategy<Value = Camera> {
    (
        prop_oneof![(-16i32..16).prop_map(|v| v as f32 * 0.25), -4.5f32..4.5],
        prop_oneof![3 => Just(1.575f32), 1 => 0.05f32..2.45, 1 => 2.6f32..4.0],
        prop_oneof![(-16i32..16).prop_map(|v| v as f32 * 0.25), -4.5f32..4.5],
        prop_oneof![(0i32..8).prop_map(|k| k as f32 * 45.0), 0.0f32..360.0],
        prop_oneof![Just(0.0f32), Just(30.0), Just(-30.0), -60.0f32..60.0],
        7u32..70,
    )
        .prop_map(|(x, y, z, yaw, horizon, res)| {
            Camera::look(Point3::new(x, y, z), yaw, horizon, 90.0, res, res)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Tracing tiles together changed no bit of any frame: every depth (as its bit pattern)
    /// and every instance id is the per-ray loop's, ties, rays along faces, misses and
    /// contained boxes included.
    #[test]
    fn tiles_render_exactly_what_the_per_ray_loop_did(scene in receptacle_scene(),
                                                      cam in any_camera()) {
        let s = BoxScene::new(&scene, 2.5).unwrap();
        let mut f = Frame::default();
        s.render(&cam, &mut f);
        let (depth, instance) = reference_render(&s, &cam);
        let bits = |d: &[f32]| d.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(f.instance(), &instance[..]);
        prop_assert_eq!(bits(f.depth()), bits(&depth));
    }

    /// Every pixel shows what a brute-force cast along its ray hits (all boxes, no culling).
    #[test]
    fn tiles_render_what_brute_force_hits(scene in receptacle_scene(), cam in any_camera()) {
        let s = BoxScene::new(&scene, 2.5).unwrap();
        let mut f = Frame::default();
        s.render(&cam, &mut f);
        for y in 0..cam.height {
            for x in 0..cam.width {
                let h = s.cast(&cam.eye, &cam.pixel_dir(x, y));
                let t = f.depth_at(x, y);
                // Two boxes entered at one depth (touching faces) may resolve either way.
                prop_assert!(f.instance_at(x, y) == h.instance || (t - h.t).abs() <= 1e-5 * t.max(1.0),
                    "pixel {},{}: {} at {} against {} at {}", x, y, f.instance_at(x, y), t, h.instance, h.t);
                prop_assert!((t - h.t).abs() <= 1e-4 * h.t.max(1.0), "pixel {},{}: {} against {}", x, y, t, h.t);
            }
        }
    }
}

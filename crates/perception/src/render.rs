//! Ray casting depth and instance frames against a scene's boxes and its room shell.
//!
//! # What is rendered
//!
//! - Every object except the `Floor` as its tightest box ([`SceneObject::best_box`]: oriented
//!   where AI2-THOR or the asset database gives a rotation, else axis-aligned).
//! - **Open receptacles.** A box hides what lies inside it, which is right for closed fridges,
//!   cabinets, drawers, microwaves, safes and boxes, but wrong for shelves, sinks, bowls,
//!   sofas and the like whose contents AI2-THOR shows. So for a receptacle of any other type,
//!   a ray that enters its box and then, before leaving it, enters the box of an object
//!   contained in it (listed among the object's parents, or with its box centre inside the
//!   receptacle's box, and smaller) reports that object instead (nested up to 4 levels).
//! - A box that contains the camera is ignored (the agent never stands inside furniture; the
//!   ALFRED grid touches a few over-covering axis-aligned boxes).
//! - **The room shell** is one axis-aligned box: its x/z footprint is the `Floor` object's box
//!   grown to cover every reachable grid point and every object box; its bottom is the top of
//!   the floor box; its top (the ceiling) is the highest object top, and at least
//!   `min_ceiling` (2.5 m) above the floor. Rays that hit no object end on this shell and are
//!   labelled [`FLOOR`], [`WALL`] or [`CEILING`]. iTHOR stores no walls, so L-shaped rooms
//!   and doorways are not modelled: beyond the rectangle's true walls the shell shows a wall
//!   farther away.
//!
//! # Acceleration
//!
//! What a pixel shows is defined by a per-ray loop: per frame the boxes are culled against the
//! view frustum and sorted by the smallest depth any of their points can have; the frame is
//! cut into 8×8-pixel tiles, each keeping the boxes whose bounding sphere meets its
//! sub-frustum; a ray starts at its exit from the room shell and tests its tile's boxes in
//! depth order until one's depth bound is at or beyond its best hit, then descends into open
//! receptacles. [`BoxScene::render`] computes exactly that, bit for bit, but fast
//! (`trace.rs`, `tile.rs`): the eye's position in every box is computed once per frame; tile
//! lists come from per-column and per-row plane masks, narrowed to the tiles a box's image can
//! touch; and a tile's 64 rays are traced together in branch-free loops over arrays, which the
//! compiler vectorises. [`BoxScene::cast`], brute force over every box, is the reference the
//! tests compare against, with the per-ray loop itself (`render/tests.rs`).

use nalgebra::{Point3, Vector3};
use scene_core::{ObjectType, Scene, SceneObject};

use self::trace::TraceScratch;
use crate::camera::Camera;
use crate::{Error, Result};

mod tile;
mod trace;

/// Instance id of a floor pixel.
pub const FLOOR: u16 = u16::MAX - 3;
/// Instance id of a wall pixel.
pub const WALL: u16 = u16::MAX - 2;
/// Instance id of a ceiling pixel.
pub const CEILING: u16 = u16::MAX - 1;
/// Instance id of a pixel whose ray leaves the room shell (the camera outside the shell).
pub const MISS: u16 = u16::MAX;
/// Instance ids at or above this one are background (floor, wall, ceiling, miss).
pub const FIRST_BACKGROUND: u16 = FLOOR;

/// Whether an instance id names an object (not floor, wall, ceiling or a miss).
#[inline]
pub const fn is_object(id: u16) -> bool {
    id < FIRST_BACKGROUND
}

/// Receptacle types that hide what they contain (AI2-THOR's openables, closed at reset).
const CLOSED_TYPES: &[ObjectType] = &[
    ObjectType::Fridge,
    ObjectType::Cabinet,
    ObjectType::Drawer,
    ObjectType::Microwave,
    ObjectType::Safe,
    ObjectType::Box,
    ObjectType::Laptop,
];

/// A box prepared for ray tests.
#[derive(Debug, Clone, Copy)]
struct Prim {
    center: Vector3<f32>,
    /// Rows are the box's local axes in world coordinates (world → local).
    axes: [Vector3<f32>; 3],
    half: Vector3<f32>,
    axis_aligned: bool,
    radius: f32,
    object: u16,
    /// Range of this box's contained boxes in `BoxScene::children`.
    children: (u32, u32),
}

/// A scene's boxes (oriented where known, with the open receptacles' contents) and its room
/// shell, prepared for ray casting; cheap to share between threads.
#[derive(Debug, Clone)]
pub struct BoxScene {
    prims: Vec<Prim>,
    /// Prim indices of contained objects, grouped per open receptacle.
    children: Vec<u32>,
    /// Object index → prim index (`u32::MAX` for the floor).
    prim_of: Vec<u32>,
    room_min: Vector3<f32>,
    room_max: Vector3<f32>,
    floor_object: usize,
    object_count: usize,
}

/// A depth and instance frame, with reusable scratch space for rendering into it.
#[derive(Debug, Clone, Default)]
pub struct Frame {
    width: u32,
    height: u32,
    depth: Vec<f32>,
    instance: Vec<u16>,
    trace: TraceScratch,
}

impl Frame {
    /// An empty frame of `width × height` pixels.
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Frame {
            width,
            height,
            depth: vec![0.0; n],
            instance: vec![MISS; n],
            trace: TraceScratch::default(),
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Depth per pixel (row-major, row 0 at the top), metres along the camera's forward axis.
    pub fn depth(&self) -> &[f32] {
        &self.depth
    }

    /// Mutable depth (for noise models).
    pub fn depth_mut(&mut self) -> &mut [f32] {
        &mut self.depth
    }

    /// Instance id per pixel: an object index, or [`FLOOR`], [`WALL`], [`CEILING`], [`MISS`].
    pub fn instance(&self) -> &[u16] {
        &self.instance
    }

    /// Mutable instance ids (hand-made frames in tests).
    #[cfg(test)]
    pub(crate) fn instance_mut(&mut self) -> &mut [u16] {
        &mut self.instance
    }

    /// Depth at `(x, y)`.
    ///
    /// # Panics
    /// When `(x, y)` is outside the frame.
    pub fn depth_at(&self, x: u32, y: u32) -> f32 {
        self.depth[(y * self.width + x) as usize]
    }

    /// Instance at `(x, y)`.
    ///
    /// # Panics
    /// When `(x, y)` is outside the frame.
    pub fn instance_at(&self, x: u32, y: u32) -> u16 {
        self.instance[(y * self.width + x) as usize]
    }

    /// A stable digest of the depth (bit patterns) and instance images (golden tests).
    pub fn digest(&self) -> u64 {
        let mut h = crate::hash::Fnv::new();
        h.write(&self.width.to_le_bytes());
        h.write(&self.height.to_le_bytes());
        for d in &self.depth {
            h.write_f32(*d);
        }
        for i in &self.instance {
            h.write(&i.to_le_bytes());
        }
        h.finish()
    }

    fn resize(&mut self, width: u32, height: u32) {
        let n = width as usize * height as usize;
        self.width = width;
        self.height = height;
        self.depth.resize(n, 0.0);
        self.instance.resize(n, MISS);
    }
}

/// The result of one ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit; with a direction whose forward component is 1 this is depth.
    pub t: f32,
    /// Instance id (object index or a background id).
    pub instance: u16,
}

impl BoxScene {
    /// Prepares `scene` for ray casting; `min_ceiling` is the smallest ceiling height above
    /// the floor.
    ///
    /// # Errors
    /// [`Error::Scene`] when the scene has more objects than 16-bit instance ids allow.
    pub fn new(scene: &Scene, min_ceiling: f32) -> Result<Self> {
        if scene.objects.len() >= usize::from(FIRST_BACKGROUND) {
            return Err(Error::Scene {
                scene: scene.name.clone(),
                reason: format!("{} objects exceed 16-bit instance ids", scene.objects.len()),
            });
        }
        let floor = scene.floor_box();
        let floor_top = floor.max().y;
        let (mut lo, mut hi) = (floor.min(), floor.max());
        let step = scene.grid.step();
        for p in scene.grid.points() {
            let (x, z) = (p.x as f32 * step, p.z as f32 * step);
            lo.x = lo.x.min(x - 0.3);
            lo.z = lo.z.min(z - 0.3);
            hi.x = hi.x.max(x + 0.3);
            hi.z = hi.z.max(z + 0.3);
        }
        let mut top = floor_top + min_ceiling;
        let mut prims = Vec::with_capacity(scene.objects.len());
        let mut prim_of = vec![u32::MAX; scene.objects.len()];
        for (i, o) in scene.objects.iter().enumerate() {
            if i == scene.floor {
                continue;
            }
            let b = o.best_box();
            let bb = b.aabb();
            lo.x = lo.x.min(bb.min().x);
            lo.z = lo.z.min(bb.min().z);
            hi.x = hi.x.max(bb.max().x);
            hi.z = hi.z.max(bb.max().z);
            top = top.max(bb.max().y + 0.01);
            let m = b.rotation.matrix();
            let axes = [
                m.column(0).into_owned(),
                m.column(1).into_owned(),
                m.column(2).into_owned(),
            ];
            let axis_aligned = (m - nalgebra::Matrix3::identity()).abs().max() < 1e-6;
            prim_of[i] = prims.len() as u32;
            prims.push(Prim {
                center: b.center.coords,
                axes,
                half: b.half_extents,
                axis_aligned,
                radius: b.half_extents.norm(),
                object: i as u16,
                children: (0, 0),
            });
        }
        let mut children = Vec::new();
        for pi in 0..prims.len() {
            let a = &scene.objects[usize::from(prims[pi].object)];
            if !a.receptacle || CLOSED_TYPES.contains(&a.object_type) {
                continue;
            }
            let start = children.len() as u32;
            let ai = usize::from(prims[pi].object);
            let abox = a.best_box();
            let avol = volume(a);
            for (qi, q) in prims.iter().enumerate() {
                if qi == pi {
                    continue;
                }
                let b = &scene.objects[usize::from(q.object)];
                let inside = b.parents.contains(&ai) || abox.contains(&b.best_box().center, 0.01);
                if inside && volume(b) < avol {
                    children.push(qi as u32);
                }
            }
            prims[pi].children = (start, children.len() as u32);
        }
        Ok(BoxScene {
            prims,
            children,
            prim_of,
            room_min: Vector3::new(lo.x, floor_top, lo.z),
            room_max: Vector3::new(hi.x, top, hi.z),
            floor_object: scene.floor,
            object_count: scene.objects.len(),
        })
    }

    /// The room shell as `(min, max)` corners.
    pub fn room(&self) -> (Point3<f32>, Point3<f32>) {
        (Point3::from(self.room_min), Point3::from(self.room_max))
    }

    /// Index of the floor object in the scene.
    pub fn floor_object(&self) -> usize {
        self.floor_object
    }

    /// Number of objects of the scene (the floor included).
    pub fn object_count(&self) -> usize {
        self.object_count
    }

    /// Whether object `object` has a box in the world (every object but the floor).
    pub fn renders(&self, object: usize) -> bool {
        self.prim_of.get(object).is_some_and(|p| *p != u32::MAX)
    }

    /// Casts one ray from `origin` along `dir` (any length) against everything, by brute force.
    /// `t` of the result is in units of `dir`.
    pub fn cast(&self, origin: &Point3<f32>, dir: &Vector3<f32>) -> Hit {
        let (mut t, mut inst) = self.shell(origin, dir);
        let inv = dir.map(|c| 1.0 / c);
        let mut best = None;
        for (pi, p) in self.prims.iter().enumerate() {
            let o = local_origin(p, origin);
            if let Some((t0, _)) = slab(p, &o, dir, &inv)
                && t0 < t
            {
                t = t0;
                best = Some(pi);
            }
        }
        if let Some(pi) = best {
            let (t1, i1) = self.descend(pi, origin, dir, &inv, t);
            t = t1;
            inst = i1;
        }
        Hit { t, instance: inst }
    }

    /// The ray's exit from the room shell.
    #[inline]
    fn shell(&self, o: &Point3<f32>, d: &Vector3<f32>) -> (f32, u16) {
        let mut t = f32::INFINITY;
        let mut id = MISS;
        for a in 0..3 {
            let da = d[a];
            if da > 0.0 {
                let ta = (self.room_max[a] - o[a]) / da;
                if ta < t {
                    t = ta;
                    id = if a == 1 { CEILING } else { WALL };
                }
            } else if da < 0.0 {
                let ta = (self.room_min[a] - o[a]) / da;
                if ta < t {
                    t = ta;
                    id = if a == 1 { FLOOR } else { WALL };
                }
            }
        }
        if !(t > 0.0 && t.is_finite()) {
            return (0.0, MISS);
        }
        (t, id)
    }

    /// From a hit of prim `pi` at `t`, prefers the nearest contained box hit before the ray
    /// leaves the receptacle's box.
    fn descend(
        &self,
        mut pi: usize,
        origin: &Point3<f32>,
        dir: &Vector3<f32>,
        inv: &Vector3<f32>,
        mut t: f32,
    ) -> (f32, u16) {
        for _ in 0..4 {
            let p = &self.prims[pi];
            let (s, e) = p.children;
            if s == e {
                break;
            }
            let o = local_origin(p, origin);
            let Some((_, exit)) = slab(p, &o, dir, inv) else {
                break;
            };
            let mut found = None;
            let mut tc = exit;
            for &ci in &self.children[s as usize..e as usize] {
                let c = &self.prims[ci as usize];
                let oc = local_origin(c, origin);
                if let Some((t0, _)) = slab(c, &oc, dir, inv)
                    && t0 < tc
                {
                    tc = t0;
                    found = Some(ci as usize);
                }
            }
            match found {
                Some(ci) => {
                    pi = ci;
                    t = tc;
                }
                None => break,
            }
        }
        (t, self.prims[pi].object)
    }

    /// Renders the view of `camera` into `frame` (resized to the camera's frame).
    pub fn render(&self, camera: &Camera, frame: &mut Frame) {
        frame.resize(camera.width, camera.height);
        let Frame {
            depth,
            instance,
            trace,
            ..
        } = frame;
        self.trace(camera, trace, depth, instance);
    }
}

fn volume(o: &SceneObject) -> f32 {
    let h = o.best_box().half_extents;
    h.x * h.y * h.z
}

#[inline]
fn local_origin(p: &Prim, origin: &Point3<f32>) -> Vector3<f32> {
    let r = origin.coords - p.center;
    if p.axis_aligned {
        r
    } else {
        Vector3::new(p.axes[0].dot(&r), p.axes[1].dot(&r), p.axes[2].dot(&r))
    }
}

/// Entry and exit of a ray with a box, `None` when it misses or the entry is not ahead.
#[inline]
fn slab(
    p: &Prim,
    o: &Vector3<f32>,
    d: &Vector3<f32>,
    inv_world: &Vector3<f32>,
) -> Option<(f32, f32)> {
    let inv = if p.axis_aligned {
        *inv_world
    } else {
        Vector3::new(p.axes[0].dot(d), p.axes[1].dot(d), p.axes[2].dot(d)).map(|c| 1.0 / c)
    };
    let mut t0 = f32::NEG_INFINITY;
    let mut t1 = f32::INFINITY;
    for a in 0..3 {
        let ta = (-p.half[a] - o[a]) * inv[a];
        let tb = (p.half[a] - o[a]) * inv[a];
        let (lo, hi) = if ta < tb { (ta, tb) } else { (tb, ta) };
        // NaN (a ray in the slab's plane) leaves the bounds unchanged.
        if lo > t0 {
            t0 = lo;
        }
        if hi < t1 {
            t1 = hi;
        }
    }
    (t0 <= t1 && t0 > 0.0).then_some((t0, t1))
}

#[cfg(test)]
mod tests;

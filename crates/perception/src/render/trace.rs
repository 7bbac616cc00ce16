//! The accelerated renderer behind [`BoxScene::render`]: per-frame culling, per-tile candidate
//! lists, and the 64 rays of an 8×8-pixel tile traced together ([`super::tile`]).
//!
//! Every number it produces is computed by the same floating-point operations, in the same
//! order, as the per-ray loop it replaced (and as [`BoxScene::cast`] for the same box), and
//! every decision compares the same numbers, so frames are bit-identical to it:
//!
//! - The eye's position in every box's frame, and the slab bounds `−half − origin` and
//!   `half − origin`, are computed once per frame instead of once per ray.
//! - A tile keeps the candidates that pass all four plane tests of its sub-frustum. The left
//!   and right planes depend only on the tile's column and the top and bottom planes only on
//!   its row, so each is tested once per column and once per row (bit masks over the
//!   candidates), and a tile's list is the AND of its column's and its row's masks, in the
//!   candidates' depth order.
//! - A ray stops testing at the first candidate whose depth bound is at or beyond its best
//!   hit. As the bounds ascend and the best hit only shrinks, that is the same as testing a
//!   candidate only while its bound is below the ray's best hit, which the tile does ray by
//!   ray; it stops when no ray can still improve.
//! - The room shell's walls of one axis are divided alone when bounds show that every ray of
//!   the tile meets them first.
//! - The descent into an open receptacle tests only the contained boxes that are candidates
//!   of the tile (or within 1 cm of the eye): a pixel's ray runs half a pixel inside its
//!   tile's planes, so it passes a box outside them by far more than rounding.

use nalgebra::Vector3;

use super::BoxScene;
use super::tile::{Against, N, SIDE, Tile};
use crate::camera::Camera;

/// Tile side in pixels, as the culling planes see it.
const TILE: u32 = SIDE as u32;

/// A box's slab bounds in its own frame relative to the eye: `lo = −half − origin`,
/// `hi = half − origin`, per local axis.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Local {
    pub(super) lo: [f32; 3],
    pub(super) hi: [f32; 3],
}

/// A box of one frame, ready for slab tests.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct SlabBox {
    pub(super) local: Local,
    /// The box's local axes (world → local rows); unused when `oriented` is false.
    pub(super) axes: [[f32; 3]; 3],
    pub(super) oriented: bool,
}

/// A candidate box of one frame.
#[derive(Debug, Clone, Copy)]
pub(super) struct Cand {
    pub(super) prim: u32,
    /// The object's index, tagged by [`tagged_object`].
    pub(super) object: u32,
    /// The smallest depth any point of the box can have.
    pub(super) zmin: f32,
    pub(super) slab: SlabBox,
    /// Bounding-sphere centre relative to the eye.
    rel: Vector3<f32>,
    radius: f32,
    /// The tile columns and rows (inclusive ranges) its image can touch.
    tiles: [(u32, u32); 2],
}

/// Per-frame scratch space of the renderer (kept in a [`super::Frame`]).
#[derive(Debug, Clone, Default)]
pub(super) struct TraceScratch {
    cands: Vec<Cand>,
    /// Per prim (all of them, for the descent into receptacles).
    boxes: Vec<SlabBox>,
    /// Per tile column, then per tile row: `words` 64-bit masks over the candidates.
    cols: Vec<u64>,
    rows: Vec<u64>,
    list: Vec<u32>,
    /// Bit masks over the prims: those a tile's rays can hit (its candidates, and the boxes
    /// too near the eye for culling to be safe), and the latter alone.
    reach: Vec<u64>,
    near: Vec<u64>,
    us: Vec<f32>,
    vs: Vec<f32>,
    tile: Box<Tile>,
}

impl BoxScene {
    /// Renders the view of `cam` into `depth` and `instance` (`width × height`, row-major).
    pub(super) fn trace(
        &self,
        cam: &Camera,
        s: &mut TraceScratch,
        depth: &mut [f32],
        instance: &mut [u16],
    ) {
        let (w, h) = (cam.width as usize, cam.height as usize);
        self.collect(cam, s);
        let words = s.cands.len().div_ceil(64);
        tile_masks(cam, &s.cands, words, (&mut s.cols, &mut s.rows));
        s.us.clear();
        s.us.extend((0..w).map(|x| cam.u_of(x as f32)));
        s.vs.clear();
        s.vs.extend((0..h).map(|y| cam.v_of(y as f32)));
        let TraceScratch {
            cands,
            boxes,
            cols,
            rows,
            list,
            reach,
            near,
            us,
            vs,
            tile,
        } = s;
        for ty in 0..h.div_ceil(SIDE) {
            let row = &rows[ty * words..(ty + 1) * words];
            let (y0, ny) = (ty * SIDE, SIDE.min(h - ty * SIDE));
            for tx in 0..w.div_ceil(SIDE) {
                let col = &cols[tx * words..(tx + 1) * words];
                list.clear();
                reach.copy_from_slice(near);
                for (k, (c, r)) in col.iter().zip(row).enumerate() {
                    let mut m = c & r;
                    while m != 0 {
                        let ci = (k * 64) as u32 + m.trailing_zeros();
                        list.push(ci);
                        let p = cands[ci as usize].prim as usize;
                        reach[p / 64] |= 1 << (p % 64);
                        m &= m - 1;
                    }
                }
                let (x0, nx) = (tx * SIDE, SIDE.min(w - tx * SIDE));
                // A short tile repeats its last column and row in the spare lanes.
                let mut u8 = [0.0f32; SIDE];
                for (i, u) in u8.iter_mut().enumerate() {
                    *u = us[x0 + i.min(nx - 1)];
                }
                for j in 0..SIDE {
                    let lanes = j * SIDE..(j + 1) * SIDE;
                    tile.u[lanes.clone()].copy_from_slice(&u8);
                    tile.v[lanes].fill(vs[y0 + j.min(ny - 1)]);
                }
                let with = Against {
                    cands,
                    boxes,
                    list,
                    reach,
                };
                self.trace_tile(cam, &with, tile);
                for j in 0..ny {
                    let at = (y0 + j) * w + x0;
                    let lane = j * SIDE;
                    if nx == SIDE {
                        depth[at..at + SIDE].copy_from_slice(&tile.t[lane..lane + SIDE]);
                        instance[at..at + SIDE].copy_from_slice(&tile.id[lane..lane + SIDE]);
                    } else {
                        depth[at..at + nx].copy_from_slice(&tile.t[lane..lane + nx]);
                        instance[at..at + nx].copy_from_slice(&tile.id[lane..lane + nx]);
                    }
                }
            }
        }
        debug_assert_eq!(N, SIDE * SIDE);
    }

    /// Culls and sorts the boxes for one camera, and computes every box's slab bounds.
    fn collect(&self, cam: &Camera, s: &mut TraceScratch) {
        s.cands.clear();
        s.boxes.clear();
        s.near.clear();
        s.near.resize(self.prims.len().div_ceil(64), 0);
        s.reach.clear();
        s.reach.resize(s.near.len(), 0);
        let t = cam.tan_half;
        let planes = [
            (cam.right - cam.forward * t).normalize(),
            (-cam.right - cam.forward * t).normalize(),
            (cam.up - cam.forward * t).normalize(),
            (-cam.up - cam.forward * t).normalize(),
        ];
        let eye = cam.eye.coords;
        for (pi, p) in self.prims.iter().enumerate() {
            let origin = super::local_origin(p, &cam.eye);
            let slab = SlabBox {
                local: Local {
                    lo: [0, 1, 2].map(|a| -p.half[a] - origin[a]),
                    hi: [0, 1, 2].map(|a| p.half[a] - origin[a]),
                },
                axes: p.axes.map(|a| [a.x, a.y, a.z]),
                oriented: !p.axis_aligned,
            };
            s.boxes.push(slab);
            if near_eye(&origin, &p.half) {
                s.near[pi / 64] |= 1 << (pi % 64);
            }
            let rel = p.center - eye;
            let zc = rel.dot(&cam.forward);
            let extent: f32 = (0..3)
                .map(|a| p.half[a] * p.axes[a].dot(&cam.forward).abs())
                .sum();
            if zc + extent <= 0.0 {
                continue;
            }
            if planes.iter().any(|n| rel.dot(n) > p.radius) {
                continue;
            }
            // Skip boxes containing the eye.
            if origin.x.abs() <= p.half.x
                && origin.y.abs() <= p.half.y
                && origin.z.abs() <= p.half.z
            {
                continue;
            }
            s.cands.push(Cand {
                prim: pi as u32,
                object: tagged_object(p),
                zmin: zc - extent,
                slab,
                rel,
                radius: p.radius,
                tiles: image_tiles(cam, p),
            });
        }
        s.cands.sort_by(|a, b| a.zmin.total_cmp(&b.zmin));
    }
}

/// Flags of [`Cand::object`] and of a tile's objects: a box was hit; it contains others.
pub(super) const HIT: u32 = 1 << 30;
pub(super) const PARENT: u32 = 1 << 31;
/// The object index under the flags.
pub(super) const OBJECT: u32 = HIT - 1;

/// Prim `p`'s object index, flagged [`HIT`], and [`PARENT`] when it has contained boxes.
pub(super) fn tagged_object(p: &super::Prim) -> u32 {
    let parent = if p.children.0 == p.children.1 {
        0
    } else {
        PARENT
    };
    u32::from(p.object) | HIT | parent
}

/// Whether a box (eye at `origin` in its frame, half extents `half`) comes within 1 cm of
/// the eye. Culling against a tile's sub-frustum cannot change what a ray hits: a pixel's ray
/// runs half a pixel inside its tile's planes, so it passes a box outside them by far more
/// than rounding, except right at the eye. Contained boxes of receptacles that come that
/// near are therefore always tested.
fn near_eye(origin: &Vector3<f32>, half: &Vector3<f32>) -> bool {
    let gap = origin.abs() - half;
    gap.map(|g| g.max(0.0)).norm() < 0.01
}

/// The tile columns and rows, as inclusive ranges, that the image of box `p` can touch: its
/// corners' projections, widened by a pixel, for a box at least 1 cm in front of the eye;
/// every tile otherwise. A box is convex, so its image is the hull of its corners' images, and
/// a pixel's ray that misses it by a pixel (far more than rounding) cannot hit it.
fn image_tiles(cam: &Camera, p: &super::Prim) -> [(u32, u32); 2] {
    let all = [
        (0, cam.width.div_ceil(TILE) - 1),
        (0, cam.height.div_ceil(TILE) - 1),
    ];
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for k in 0..8 {
        let sign = |a: usize| if k >> a & 1 == 0 { -1.0 } else { 1.0 };
        let corner = p.center
            + (0..3)
                .map(|a| p.axes[a] * (sign(a) * p.half[a]))
                .sum::<Vector3<f32>>();
        let rel = corner - cam.eye.coords;
        let z = rel.dot(&cam.forward);
        // (Also for a NaN depth.)
        if z.is_nan() || z <= 0.01 {
            return all;
        }
        let img = [rel.dot(&cam.right) / z, -rel.dot(&cam.up) / z];
        for a in 0..2 {
            lo[a] = lo[a].min(img[a]);
            hi[a] = hi[a].max(img[a]);
        }
    }
    let mut out = all;
    for (a, n) in [cam.width, cam.height].into_iter().enumerate() {
        // Image-plane coordinate to pixel coordinate (pixel i's centre is at i + ½).
        let px = |c: f32| (c / cam.tan_half + 1.0) * 0.5 * n as f32;
        let first = (px(lo[a]) - 1.5).floor();
        let last = (px(hi[a]) + 0.5).ceil();
        let tile = |x: f32| (x.clamp(0.0, (n - 1) as f32) as u32) / TILE;
        out[a] = if last < 0.0 || first > (n - 1) as f32 {
            (1, 0)
        } else {
            (tile(first), tile(last))
        };
    }
    out
}

/// The column and row masks: bit `k` of column `tx`'s masks is set when candidate `k` passes
/// the left and right planes of the tiles in that column and its image can touch that
/// column; likewise for rows and the top and bottom planes (the same plane tests, on the same
/// numbers, as a per-tile test).
fn tile_masks(
    cam: &Camera,
    cands: &[Cand],
    words: usize,
    (cols, rows): (&mut Vec<u64>, &mut Vec<u64>),
) {
    let (w, h) = (cam.width, cam.height);
    let mark = |masks: &mut Vec<u64>,
                axis: usize,
                n: u32,
                planes: &dyn Fn(u32, u32) -> [Vector3<f32>; 2]| {
        masks.clear();
        masks.resize(n.div_ceil(TILE) as usize * words, 0);
        for (k, chunk) in masks.chunks_mut(words.max(1)).enumerate() {
            let a = k as u32 * TILE;
            let p = planes(a, (a + TILE).min(n));
            for (ci, c) in cands.iter().enumerate() {
                let (first, last) = c.tiles[axis];
                if (first..=last).contains(&(k as u32))
                    && p.iter().all(|pl| c.rel.dot(pl) <= c.radius)
                {
                    chunk[ci / 64] |= 1 << (ci % 64);
                }
            }
        }
    };
    let u_edge = |x: u32| ((2.0 * x as f32) / w as f32 - 1.0) * cam.tan_half;
    let v_edge = |y: u32| (1.0 - (2.0 * y as f32) / h as f32) * cam.tan_half;
    mark(cols, 0, w, &|x0, x1| {
        [
            (cam.right - cam.forward * u_edge(x1)).normalize(),
            (cam.forward * u_edge(x0) - cam.right).normalize(),
        ]
    });
    mark(rows, 1, h, &|y0, y1| {
        [
            (cam.up - cam.forward * v_edge(y0)).normalize(),
            (cam.forward * v_edge(y1) - cam.up).normalize(),
        ]
    });
}

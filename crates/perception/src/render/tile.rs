//! The 64 rays of one 8×8-pixel tile, traced together against the room shell and the tile's
//! candidate boxes (see [`super::trace`] for why the result is the per-ray one, bit for bit).
//!
//! Each step (directions, the shell, a slab test and the update of the best hits, the
//! descent into receptacles, the surfaces' ids) is a loop over the 64 rays in
//! structure-of-arrays form, which the compiler vectorises; choices are bit masks, not
//! branches.
#![expect(
    clippy::needless_range_loop,
    reason = "lane loops index several parallel arrays by one lane number, the form that \
              vectorises"
)]

use super::trace::{Cand, HIT, OBJECT, PARENT, SlabBox, tagged_object};
use super::{BoxScene, CEILING, FLOOR, MISS, WALL};
use crate::camera::Camera;

/// Tile side in pixels.
pub(super) const SIDE: usize = 8;
/// Rays per tile.
pub(super) const N: usize = SIDE * SIDE;

type Lanes = [f32; N];
type Masks = [u32; N];

/// The rays of one tile (lane `j·8 + i` is pixel `(i, j)` of the tile) and their state.
#[derive(Debug, Clone)]
pub(super) struct Tile {
    /// Image-plane coordinates of the rays (set by the caller).
    pub(super) u: Lanes,
    pub(super) v: Lanes,
    /// Directions and (once needed) their reciprocals, per world axis.
    d: [Lanes; 3],
    inv: [Lanes; 3],
    inv_ready: bool,
    /// The best hit so far (the result: depth) and the object hit, tagged as by
    /// [`tagged_object`] (0: the shell).
    pub(super) t: Lanes,
    object: Masks,
    /// The shell: the surface id when one axis's walls are met first by every ray, else
    /// where the rays meet the x and y walls (infinite for never).
    shell_id: Option<u16>,
    wall_x: Lanes,
    wall_y: Lanes,
    /// The result: instance ids.
    pub(super) id: [u16; N],
    /// Scratch: a slab test's entries and exits, an oriented box's reciprocal directions.
    t0: Lanes,
    t1: Lanes,
    oinv: [Lanes; 3],
}

impl Default for Tile {
    fn default() -> Self {
        Tile {
            u: [0.0; N],
            v: [0.0; N],
            d: [[0.0; N]; 3],
            inv: [[0.0; N]; 3],
            inv_ready: false,
            t: [0.0; N],
            object: [0; N],
            shell_id: None,
            wall_x: [0.0; N],
            wall_y: [0.0; N],
            id: [MISS; N],
            t0: [0.0; N],
            t1: [0.0; N],
            oinv: [[0.0; N]; 3],
        }
    }
}

/// What a tile is traced against: the frame's candidates and every prim's slab data, the
/// tile's candidate list, and the prims its rays can reach (bit mask).
pub(super) struct Against<'a> {
    pub(super) cands: &'a [Cand],
    pub(super) boxes: &'a [SlabBox],
    pub(super) list: &'a [u32],
    pub(super) reach: &'a [u64],
}

impl BoxScene {
    /// Traces the rays of `tile` (from its `u`, `v`) into its `t` and `id`.
    pub(super) fn trace_tile(&self, cam: &Camera, with: &Against<'_>, tile: &mut Tile) {
        let (f, r, up) = (cam.forward, cam.right, cam.up);
        for a in 0..3 {
            let (fa, ra, ua) = (f[a], r[a], up[a]);
            let d = &mut tile.d[a];
            for l in 0..N {
                d[l] = (fa + ra * tile.u[l]) + ua * tile.v[l];
            }
        }
        tile.inv_ready = false;
        self.shell_tile(cam, tile);
        tile.object = [0; N];
        let mut tested = false;
        for &ci in with.list {
            let c = &with.cands[ci as usize];
            let mut open = 0u32;
            for t in &tile.t {
                open |= mask(c.zmin < *t);
            }
            if open == 0 {
                break;
            }
            candidate_step(c, tile);
            tested = true;
        }
        if tested && tile.object.iter().any(|o| o & PARENT != 0) {
            self.descend_tile(with, tile);
        }
        self.ids_tile(tile);
    }

    /// The rays' exits from the room shell into `t`, as [`BoxScene::shell`] computes them ray
    /// by ray. When one axis's walls are met first by every ray whatever the rounding (its
    /// largest distance is below the others' smallest), only that axis is divided.
    fn shell_tile(&self, cam: &Camera, tile: &mut Tile) {
        let o = cam.eye;
        let to_max = [0, 1, 2].map(|a| self.room_max[a] - o[a]);
        let to_min = [0, 1, 2].map(|a| self.room_min[a] - o[a]);
        if let Some((a, num, id)) = dominant_axis(&tile.d, &to_max, &to_min) {
            let d = &tile.d[a];
            for l in 0..N {
                tile.t[l] = num / d[l];
            }
            tile.shell_id = Some(id);
            return;
        }
        tile.shell_id = None;
        let mut wall_z = [0.0f32; N];
        for (a, ta) in [&mut tile.wall_x, &mut tile.wall_y, &mut wall_z]
            .into_iter()
            .enumerate()
        {
            let d = &tile.d[a];
            for l in 0..N {
                let pos = mask(d[l] > 0.0);
                let q = select(pos, to_max[a], to_min[a]) / d[l];
                // A ray parallel to the walls of an axis never meets them.
                ta[l] = select(pos | mask(d[l] < 0.0), q, f32::INFINITY);
            }
        }
        for l in 0..N {
            let (x, y, z) = (tile.wall_x[l], tile.wall_y[l], wall_z[l]);
            let m = if y < x { y } else { x };
            let m = if z < m { z } else { m };
            tile.t[l] = select(mask(m > 0.0) & mask(m <= f32::MAX), m, 0.0);
        }
    }

    /// The open-receptacle descent of [`BoxScene::descend`] for every ray that hit a box with
    /// contained boxes; rays in the same receptacle (the same tagged object) are tested
    /// together, against the contained boxes the tile can reach. Each ray takes at most 4
    /// steps, as there.
    fn descend_tile(&self, with: &Against<'_>, tile: &mut Tile) {
        // The rays in receptacles with contained boxes (the others have nothing to descend to).
        let mut live = tile.object.map(|o| mask(o & PARENT != 0));
        // Where each ray leaves its current box (known once it has descended).
        let mut exit = [0.0f32; N];
        let mut exit_known = [0u32; N];
        for _ in 0..4 {
            let mut todo = live;
            live = [0; N];
            while let Some(first) = todo.iter().position(|m| *m != 0) {
                let o = tile.object[first];
                let mut group = [0u32; N];
                for l in 0..N {
                    group[l] = todo[l] & mask(tile.object[l] == o);
                    todo[l] &= !group[l];
                }
                let p = self.prim_of[(o & OBJECT) as usize];
                let (start, end) = self.prims[p as usize].children;
                if start == end {
                    continue;
                }
                slab_tile(&with.boxes[p as usize], tile);
                for l in 0..N {
                    exit[l] = select(exit_known[l], exit[l], tile.t1[l]);
                }
                let mut step = Step {
                    t: exit,
                    exit,
                    object: [0; N],
                };
                for &ci in &self.children[start as usize..end as usize] {
                    if with.reach[ci as usize / 64] & (1 << (ci % 64)) != 0 {
                        let object = tagged_object(&self.prims[ci as usize]);
                        slab_tile(&with.boxes[ci as usize], tile);
                        step.take(&group, tile, object);
                    }
                }
                for l in 0..N {
                    let m = group[l] & mask(step.object[l] != 0);
                    tile.object[l] = (step.object[l] & m) | (tile.object[l] & !m);
                    tile.t[l] = select(m, step.t[l], tile.t[l]);
                    exit[l] = select(m, step.exit[l], exit[l]);
                    exit_known[l] |= m;
                    live[l] |= m;
                }
            }
            if live.iter().all(|m| *m == 0) {
                break;
            }
        }
    }

    /// The instance ids: the object hit, else the shell's surface, else a miss.
    fn ids_tile(&self, tile: &mut Tile) {
        let mut ids = [0u32; N];
        if let Some(id) = tile.shell_id {
            let id = u32::from(id);
            for l in 0..N {
                let hit = mask(tile.object[l] & HIT != 0);
                ids[l] = (tile.object[l] & OBJECT & hit) | (id & !hit);
            }
        } else {
            for l in 0..N {
                let t = tile.t[l];
                // The first axis with the smallest distance names the surface, as the strict
                // comparisons of `shell` do.
                let ok = mask(t > 0.0);
                let on_y = mask(tile.wall_x[l] > t) & mask(tile.wall_y[l] <= t);
                let rising = mask(tile.d[1][l] > 0.0);
                let y_id = (u32::from(CEILING) & rising) | (u32::from(FLOOR) & !rising);
                let shell = (y_id & on_y) | (u32::from(WALL) & !on_y);
                let shell = (shell & ok) | (u32::from(MISS) & !ok);
                let hit = mask(tile.object[l] & HIT != 0);
                ids[l] = (tile.object[l] & OBJECT & hit) | (shell & !hit);
            }
        }
        for l in 0..N {
            tile.id[l] = ids[l] as u16;
        }
    }
}

/// The nearest contained box of one descent step so far, per ray (its tagged object, 0 for
/// none yet).
struct Step {
    t: Lanes,
    exit: Lanes,
    object: Masks,
}

impl Step {
    /// Takes the box of tagged `object`, whose slab test is in `tile.t0`, `tile.t1`, for the
    /// rays of `group` it enters first.
    fn take(&mut self, group: &Masks, tile: &Tile, object: u32) {
        for l in 0..N {
            let (t0, t1) = (tile.t0[l], tile.t1[l]);
            let m = group[l] & mask(t0 <= t1) & mask(t0 > 0.0) & mask(t0 < self.t[l]);
            self.t[l] = select(m, t0, self.t[l]);
            self.exit[l] = select(m, t1, self.exit[l]);
            self.object[l] = (object & m) | (self.object[l] & !m);
        }
    }
}

/// The axis whose walls every ray (directions `d`) meets first, its numerator and the id of
/// its surface, when rounding cannot change that: the axis's directions all have one sign
/// and its largest distance is below every other axis's smallest. `None` also when the eye
/// is not strictly inside the shell.
///
/// The bounds are exact, not estimates: a direction component `(f + r·u) + w·v` is computed
/// by roundings that are each monotone, so along a row (one `v`) it is monotone in `u`, and
/// along a column in `v`; its extremes over the tile are therefore at the four corner rays.
/// Float division is monotone in the divisor, so the extremes of the directions bound every
/// ray's distance.
fn dominant_axis(
    d: &[Lanes; 3],
    to_max: &[f32; 3],
    to_min: &[f32; 3],
) -> Option<(usize, f32, u16)> {
    if (0..3).any(|a| !(to_max[a] > 0.0 && to_min[a] < 0.0)) {
        return None;
    }
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::INFINITY; 3];
    let mut side = [None; 3];
    for a in 0..3 {
        let corners = [0, SIDE - 1, N - SIDE, N - 1].map(|l| d[a][l]);
        let dmin = corners.iter().fold(f32::INFINITY, |m, x| m.min(*x));
        let dmax = corners.iter().fold(f32::NEG_INFINITY, |m, x| m.max(*x));
        if dmax > 0.0 {
            lo[a] = to_max[a] / dmax;
        }
        if dmin < 0.0 {
            lo[a] = lo[a].min(to_min[a] / dmin);
        }
        if dmin > 0.0 {
            hi[a] = to_max[a] / dmin;
            side[a] = Some(true);
        } else if dmax < 0.0 {
            hi[a] = to_min[a] / dmax;
            side[a] = Some(false);
        }
    }
    (0..3).find_map(|a| {
        let rising = side[a]?;
        let first = lo[a] > 0.0 && hi[a] <= f32::MAX && (0..3).all(|b| b == a || hi[a] < lo[b]);
        first.then(|| {
            let id = match (a, rising) {
                (1, true) => CEILING,
                (1, false) => FLOOR,
                _ => WALL,
            };
            (a, if rising { to_max[a] } else { to_min[a] }, id)
        })
    })
}

/// One candidate's slab test (as [`super::slab`], ray by ray) and the update of the best
/// hits: a ray takes the box when its depth bound is below the ray's best hit (else the
/// per-ray loop would have stopped before it) and it enters the box ahead, before that hit.
fn candidate_step(c: &Cand, tile: &mut Tile) {
    let b = &c.slab;
    let Tile {
        d,
        inv,
        inv_ready,
        oinv,
        t,
        object,
        ..
    } = tile;
    let [i0, i1, i2] = reciprocals(b, d, (inv, inv_ready), oinv);
    for l in 0..N {
        let (t0, t1) = slab_lane(b, [i0[l], i1[l], i2[l]]);
        let m = mask(c.zmin < t[l]) & mask(t0 <= t1) & mask(t0 > 0.0) & mask(t0 < t[l]);
        t[l] = select(m, t0, t[l]);
        object[l] = (c.object & m) | (object[l] & !m);
    }
}

/// The rays' reciprocal directions in the frame of box `b`: the world ones (computed once
/// per tile, when first needed) for an axis-aligned box, else computed into `oinv`.
#[inline(always)]
fn reciprocals<'a>(
    b: &SlabBox,
    d: &[Lanes; 3],
    (inv, inv_ready): (&'a mut [Lanes; 3], &mut bool),
    oinv: &'a mut [Lanes; 3],
) -> &'a [Lanes; 3] {
    if b.oriented {
        let [d0, d1, d2] = d;
        for (ax, oinv) in b.axes.iter().zip(oinv.iter_mut()) {
            for l in 0..N {
                oinv[l] = 1.0 / (ax[0] * d0[l] + ax[1] * d1[l] + ax[2] * d2[l]);
            }
        }
        oinv
    } else {
        if !*inv_ready {
            for (d, inv) in d.iter().zip(inv.iter_mut()) {
                for l in 0..N {
                    inv[l] = 1.0 / d[l];
                }
            }
            *inv_ready = true;
        }
        inv
    }
}

/// Entry `t0` and exit `t1` of the tile's rays with box `b` into the tile's scratch; a ray
/// hits when `t0 <= t1 && t0 > 0`.
fn slab_tile(b: &SlabBox, tile: &mut Tile) {
    let Tile {
        d,
        inv,
        inv_ready,
        oinv,
        t0,
        t1,
        ..
    } = tile;
    let [i0, i1, i2] = reciprocals(b, d, (inv, inv_ready), oinv);
    for l in 0..N {
        (t0[l], t1[l]) = slab_lane(b, [i0[l], i1[l], i2[l]]);
    }
}

/// One ray's slab test with box `b`, from its reciprocal direction in the box's frame.
#[inline(always)]
fn slab_lane(b: &SlabBox, inv: [f32; 3]) -> (f32, f32) {
    let mut t0 = f32::NEG_INFINITY;
    let mut t1 = f32::INFINITY;
    for (a, inv) in inv.into_iter().enumerate() {
        let ta = b.local.lo[a] * inv;
        let tb = b.local.hi[a] * inv;
        let near = if ta < tb { ta } else { tb };
        let far = if ta < tb { tb } else { ta };
        // NaN (a ray in the slab's plane) leaves the bounds unchanged.
        t0 = if near > t0 { near } else { t0 };
        t1 = if far < t1 { far } else { t1 };
    }
    (t0, t1)
}

/// All ones when `c` holds, else zero: a lane mask.
#[inline(always)]
fn mask(c: bool) -> u32 {
    0u32.wrapping_sub(u32::from(c))
}

/// `a` where `m` is all ones, `b` where it is zero (bitwise, so the compiler keeps it
/// branch-free and vectorises it).
#[inline(always)]
fn select(m: u32, a: f32, b: f32) -> f32 {
    f32::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

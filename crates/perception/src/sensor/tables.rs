//! The per-frame sums behind an observation: per-cell channel counts and depth sums, per-object
//! depth sums, and the sums over pixel boxes that give [`crate::Detection::box_depth`].
//!
//! Box sums come from a summed-area table of the depth (`f64`) and of the valid pixels:
//! entry `(X, Y)` is `Σ_{y<Y} R_y(X)`, added row after row, where `R_y(X)` is the running sum of
//! row `y`'s first `X` valid depths. With noise on, a box can be any rectangle (jittered
//! boxes, false positives), so the whole table is built ([`Tables::sum_full`]). Without noise
//! the only boxes asked for are the objects' own, so [`Tables::sum_boxes`] keeps the table
//! only at their corner columns and rows: the same additions in the same order give the same
//! numbers, without writing a table of the whole frame.

use crate::observation::{CELLS, GRID};
use crate::render::{FLOOR, Frame, MISS, is_object};

use super::Acc;

const NONE: u16 = u16::MAX;

/// Summed-area tables of one frame's depth and valid pixels (`sw` = width + 1 columns), and
/// per-cell channel counts and depth sums.
#[derive(Debug, Clone, Default)]
pub(super) struct Tables {
    sw: usize,
    sum: Vec<f64>,
    valid: Vec<u32>,
    pub(super) counts: Vec<u32>,
    pub(super) cell_sum: Vec<f32>,
    pub(super) cell_valid: Vec<u32>,
    /// Whether `sum` and `valid` hold the whole table, or `corners` the objects' corners.
    full: bool,
    corners: Corners,
}

/// The summed-area tables at the corner columns `xs` and rows `ys` of a set of boxes.
#[derive(Debug, Clone, Default)]
struct Corners {
    /// Column `X` (0..=width) → its index in the sorted corner columns, or [`NONE`].
    xi: Vec<u16>,
    /// Row `Y` (0..=height) → its index in the sorted corner rows, or [`NONE`].
    yi: Vec<u16>,
    nx: usize,
    /// `R_y(X)` of the row being summed, and the running column sums, per corner column.
    row_sum: Vec<f64>,
    row_valid: Vec<u32>,
    col_sum: Vec<f64>,
    col_valid: Vec<u32>,
    /// Per corner row, then per corner column.
    sum: Vec<f64>,
    valid: Vec<u32>,
    /// Per column: where the run starting there must stop at the latest (a new feature cell
    /// or a corner column), at most the width.
    stop: Vec<u16>,
    /// Per column: its feature-cell column.
    cx: Vec<u8>,
}

/// What a pixel's instance id adds to: its feature channel, and the object whose depth sum
/// it feeds (the floor object for floor pixels).
pub(super) struct Channels<'a> {
    /// Object index → feature channel.
    pub(super) channel: &'a [u16],
    /// The "other" channel.
    pub(super) other: u16,
    pub(super) floor: u16,
}

impl Channels<'_> {
    #[inline]
    fn of(&self, id: u16) -> (u16, Option<u16>) {
        if is_object(id) {
            (self.channel[usize::from(id)], Some(id))
        } else if id == FLOOR {
            (self.other, Some(self.floor))
        } else {
            (self.other, None)
        }
    }
}

impl Tables {
    /// Mean of the valid depths inside a box (0 when none is valid).
    ///
    /// # Panics
    /// After [`Tables::sum_boxes`], when `bbox` is not the box of one of the objects summed.
    pub(super) fn box_mean(&self, [x0, y0, x1, y1]: [u16; 4]) -> f32 {
        let (s, k) = if self.full {
            let at = |x: u16, y: u16| usize::from(y) * self.sw + usize::from(x);
            let (sum, valid) = (&self.sum, &self.valid);
            (
                sum[at(x1, y1)] - sum[at(x0, y1)] - sum[at(x1, y0)] + sum[at(x0, y0)],
                valid[at(x1, y1)] + valid[at(x0, y0)] - valid[at(x0, y1)] - valid[at(x1, y0)],
            )
        } else {
            let c = &self.corners;
            debug_assert!(
                [x0, x1].iter().all(|x| c.xi[usize::from(*x)] != NONE)
                    && [y0, y1].iter().all(|y| c.yi[usize::from(*y)] != NONE),
                "box {:?} was not summed",
                [x0, y0, x1, y1]
            );
            let at = |x: u16, y: u16| {
                usize::from(c.yi[usize::from(y)]) * c.nx + usize::from(c.xi[usize::from(x)])
            };
            let (sum, valid) = (&c.sum, &c.valid);
            (
                sum[at(x1, y1)] - sum[at(x0, y1)] - sum[at(x1, y0)] + sum[at(x0, y0)],
                valid[at(x1, y1)] + valid[at(x0, y0)] - valid[at(x0, y1)] - valid[at(x1, y0)],
            )
        };
        if k == 0 {
            0.0
        } else {
            (s / f64::from(k)) as f32
        }
    }

    fn reset_cells(&mut self, channels: usize) {
        self.counts.clear();
        self.counts.resize(channels * CELLS, 0);
        self.cell_sum.clear();
        self.cell_sum.resize(CELLS, 0.0);
        self.cell_valid.clear();
        self.cell_valid.resize(CELLS, 0);
    }

    /// From the (possibly noisy) depth: the whole summed-area tables, per-object depth sums
    /// (`acc`), and per-cell channel counts and depth sums.
    pub(super) fn sum_full(&mut self, frame: &Frame, ch: &Channels<'_>, acc: &mut [Acc]) {
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        self.full = true;
        self.reset_cells(usize::from(ch.other) + 1);
        self.sw = w + 1;
        let (sw, sh) = (self.sw, h + 1);
        let Tables {
            sum,
            valid,
            counts,
            cell_sum,
            cell_valid,
            ..
        } = self;
        sum.clear();
        sum.resize(sw * sh, 0.0);
        valid.clear();
        valid.resize(sw * sh, 0);
        let depth = frame.depth();
        let inst = frame.instance();
        for y in 0..h {
            let cy = (GRID * (y + 1) - 1) / h;
            let mut row_sum = 0.0f64;
            let mut row_valid = 0u32;
            for x in 0..w {
                let cx = (GRID * (x + 1) - 1) / w;
                let cell = cy * GRID + cx;
                let i = y * w + x;
                let t = depth[i];
                let (channel, obj) = ch.of(inst[i]);
                counts[usize::from(channel) * CELLS + cell] += 1;
                if t > 0.0 {
                    row_sum += f64::from(t);
                    row_valid += 1;
                    cell_sum[cell] += t;
                    cell_valid[cell] += 1;
                    if let Some(o) = obj {
                        let a = &mut acc[usize::from(o)];
                        a.valid += 1;
                        a.depth += t;
                    }
                }
                let s = (y + 1) * sw + x + 1;
                sum[s] = sum[s - sw] + row_sum;
                valid[s] = valid[s - sw] + row_valid;
            }
        }
    }

    /// As [`Tables::sum_full`], keeping the summed-area tables only at the corners of the
    /// boxes of `objects` (their entries in `acc`), which is all [`Tables::box_mean`] is then
    /// asked for. Pixels are visited in runs of one instance id within one feature cell, in
    /// the same order, so every sum is the same. `clean` says the depth is the renderer's
    /// (no noise), where exactly the misses have no positive depth, so runs need no test per
    /// pixel.
    pub(super) fn sum_boxes(
        &mut self,
        (frame, clean): (&Frame, bool),
        ch: &Channels<'_>,
        acc: &mut [Acc],
        objects: &[u16],
    ) {
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        self.full = false;
        self.reset_cells(usize::from(ch.other) + 1);
        let last_row = self
            .corners
            .reset(w, h, objects.iter().map(|o| &acc[usize::from(*o)]));
        let Tables {
            counts,
            cell_sum,
            cell_valid,
            corners: c,
            ..
        } = self;
        let depth = frame.depth();
        let inst = frame.instance();
        for y in 0..h {
            let cy = (GRID * (y + 1) - 1) / h;
            let (row_inst, row_depth) = (&inst[y * w..][..w], &depth[y * w..][..w]);
            let mut row_sum = 0.0f64;
            let mut row_valid = 0u32;
            let mut x = 0;
            while x < w {
                let j = c.xi[x];
                if j != NONE {
                    c.row_sum[usize::from(j)] = row_sum;
                    c.row_valid[usize::from(j)] = row_valid;
                }
                let id = row_inst[x];
                let e = run_end(row_inst, x, usize::from(c.stop[x]));
                let cell = cy * GRID + usize::from(c.cx[x]);
                let (channel, obj) = ch.of(id);
                counts[usize::from(channel) * CELLS + cell] += (e - x) as u32;
                let mut run = Run {
                    row: row_sum,
                    row_valid,
                    cell: cell_sum[cell],
                    cell_valid: cell_valid[cell],
                    obj: 0.0,
                    obj_valid: 0,
                };
                let depths = &row_depth[x..e];
                // Without depth noise only a miss has no positive depth.
                if !(clean && id == MISS) {
                    if let Some(o) = obj {
                        let a = &mut acc[usize::from(o)];
                        (run.obj, run.obj_valid) = (a.depth, a.valid);
                        run.add::<true>(depths, clean);
                        (a.depth, a.valid) = (run.obj, run.obj_valid);
                    } else {
                        run.add::<false>(depths, clean);
                    }
                }
                (row_sum, row_valid) = (run.row, run.row_valid);
                let (cs, cv) = (run.cell, run.cell_valid);
                (cell_sum[cell], cell_valid[cell]) = (cs, cv);
                x = e;
            }
            if y < last_row {
                c.end_row(y, w, row_sum, row_valid);
            }
        }
    }
}

/// The end of the run of `ids[x]` that starts at `x`, at most `stop`: eight ids compared at
/// a time.
#[inline(always)]
pub(super) fn run_end(ids: &[u16], x: usize, stop: usize) -> usize {
    let id = ids[x];
    let mut e = x + 1;
    while e + 8 <= stop {
        let mut differ = 0u32;
        for (k, i) in ids[e..e + 8].iter().enumerate() {
            differ |= u32::from(*i != id) << k;
        }
        if differ != 0 {
            return e + differ.trailing_zeros() as usize;
        }
        e += 8;
    }
    while e < stop && ids[e] == id {
        e += 1;
    }
    e
}

/// The running sums a run of pixels adds to: its row's, its cell's and its object's depth
/// sums and valid counts.
struct Run {
    row: f64,
    row_valid: u32,
    cell: f32,
    cell_valid: u32,
    obj: f32,
    obj_valid: u32,
}

impl Run {
    /// Adds the valid depths of a run, in order (into the object's sums with `OBJ`); with
    /// `clean` every depth of the run is valid.
    #[inline(always)]
    fn add<const OBJ: bool>(&mut self, depths: &[f32], clean: bool) {
        if clean {
            for &t in depths {
                self.row += f64::from(t);
                self.cell += t;
                if OBJ {
                    self.obj += t;
                }
            }
            let n = depths.len() as u32;
            self.row_valid += n;
            self.cell_valid += n;
            if OBJ {
                self.obj_valid += n;
            }
        } else {
            for &t in depths {
                if t > 0.0 {
                    self.row += f64::from(t);
                    self.row_valid += 1;
                    self.cell += t;
                    self.cell_valid += 1;
                    if OBJ {
                        self.obj += t;
                        self.obj_valid += 1;
                    }
                }
            }
        }
    }
}

impl Corners {
    /// Prepares the corner columns and rows of `boxes` in a `w × h` frame; returns the number
    /// of rows whose sums the corners need.
    fn reset<'a>(&mut self, w: usize, h: usize, boxes: impl Iterator<Item = &'a Acc>) -> usize {
        self.xi.clear();
        self.xi.resize(w + 1, NONE);
        self.yi.clear();
        self.yi.resize(h + 1, NONE);
        for a in boxes {
            for x in [a.x0, a.x1] {
                self.xi[usize::from(x)] = 0;
            }
            for y in [a.y0, a.y1] {
                self.yi[usize::from(y)] = 0;
            }
        }
        let number = |v: &mut Vec<u16>| {
            let mut n = 0u16;
            for i in v.iter_mut().filter(|i| **i != NONE) {
                *i = n;
                n += 1;
            }
            usize::from(n)
        };
        self.nx = number(&mut self.xi);
        let ny = number(&mut self.yi);
        for v in [&mut self.row_sum, &mut self.col_sum] {
            v.clear();
            v.resize(self.nx, 0.0);
        }
        for v in [&mut self.row_valid, &mut self.col_valid] {
            v.clear();
            v.resize(self.nx, 0);
        }
        self.sum.clear();
        self.sum.resize(ny * self.nx, 0.0);
        self.valid.clear();
        self.valid.resize(ny * self.nx, 0);
        self.cx.clear();
        self.cx
            .extend((0..w).map(|x| ((GRID * (x + 1) - 1) / w) as u8));
        self.stop.clear();
        self.stop.resize(w, w as u16);
        for x in (0..w.saturating_sub(1)).rev() {
            let next = x + 1;
            self.stop[x] = if self.cx[next] != self.cx[x] || self.xi[next] != NONE {
                next as u16
            } else {
                self.stop[next]
            };
        }
        // The last corner row, and the rows above it are all that is needed.
        self.yi.iter().rposition(|i| *i != NONE).unwrap_or(0)
    }

    /// Ends row `y`: records `R_y(width)`, adds every corner column's `R_y(X)` to its
    /// running sum, and keeps the running sums when `y + 1` is a corner row.
    fn end_row(&mut self, y: usize, w: usize, row_sum: f64, row_valid: u32) {
        let j = self.xi[w];
        if j != NONE {
            self.row_sum[usize::from(j)] = row_sum;
            self.row_valid[usize::from(j)] = row_valid;
        }
        for (s, r) in self.col_sum.iter_mut().zip(&self.row_sum) {
            *s += r;
        }
        for (s, r) in self.col_valid.iter_mut().zip(&self.row_valid) {
            *s += r;
        }
        let k = self.yi[y + 1];
        if k != NONE {
            let at = usize::from(k) * self.nx;
            self.sum[at..at + self.nx].copy_from_slice(&self.col_sum);
            self.valid[at..at + self.nx].copy_from_slice(&self.col_valid);
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::super::EMPTY;
    use super::*;
    use crate::render::{CEILING, WALL};

    /// A `w × h` frame of runs of ids (objects 0..6, floor, wall, ceiling, misses) with
    /// positive depths (none for misses when `clean`, else some zeros anywhere).
    fn frame() -> impl Strategy<Value = (Frame, bool)> {
        (7usize..60, 7usize..60, any::<bool>()).prop_flat_map(|(w, h, clean)| {
            let ids = prop_oneof![0u16..6, Just(FLOOR), Just(WALL), Just(CEILING), Just(MISS)];
            (
                prop::collection::vec((ids, 1usize..40), 1..(w * h / 4).max(2)),
                prop::collection::vec(prop_oneof![8 => 0.05f32..9.0, 1 => Just(0.0f32)], w * h),
            )
                .prop_map(move |(runs, depths)| {
                    let mut f = Frame::new(w as u32, h as u32);
                    let ids = runs.iter().flat_map(|(id, n)| std::iter::repeat_n(*id, *n));
                    for (i, id) in f.instance_mut().iter_mut().zip(ids.cycle()) {
                        *i = id;
                    }
                    let miss: Vec<bool> = f.instance().iter().map(|i| *i == MISS).collect();
                    for ((d, t), m) in f.depth_mut().iter_mut().zip(&depths).zip(&miss) {
                        *d = if !clean {
                            *t
                        } else if *m {
                            0.0
                        } else {
                            t.max(0.05)
                        };
                    }
                    (f, clean)
                })
        })
    }

    /// Pixel boxes per object (the floor's pixels as object 0's).
    fn boxes(f: &Frame) -> (Vec<Acc>, Vec<u16>) {
        let w = f.width() as usize;
        let mut acc = vec![EMPTY; 6];
        let mut touched = Vec::new();
        for (i, id) in f.instance().iter().enumerate() {
            let o = match *id {
                o if is_object(o) => o,
                FLOOR => 0,
                _ => continue,
            };
            let a = &mut acc[usize::from(o)];
            if a.pixels == 0 {
                touched.push(o);
            }
            a.pixels += 1;
            let (x, y) = ((i % w) as u16, (i / w) as u16);
            (a.x0, a.x1) = (a.x0.min(x), a.x1.max(x + 1));
            (a.y0, a.y1) = (a.y0.min(y), a.y1.max(y + 1));
        }
        (acc, touched)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Summing by runs with the table kept at box corners gives every count, every sum
        /// (as bit patterns) and every box mean of the whole summed-area table.
        #[test]
        fn corner_sums_are_the_whole_tables(fc in frame()) {
            let (f, clean) = fc;
            let ch = Channels { channel: &[0, 1, 2, 3, 3, 4], other: 5, floor: 0 };
            let (mut acc_full, touched) = boxes(&f);
            let mut acc_boxes = acc_full.clone();
            let (mut full, mut corners) = (Tables::default(), Tables::default());
            full.sum_full(&f, &ch, &mut acc_full);
            corners.sum_boxes((&f, clean), &ch, &mut acc_boxes, &touched);
            prop_assert_eq!(&full.counts, &corners.counts);
            prop_assert_eq!(&full.cell_valid, &corners.cell_valid);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&full.cell_sum), bits(&corners.cell_sum));
            for o in &touched {
                let (a, b) = (&acc_full[usize::from(*o)], &acc_boxes[usize::from(*o)]);
                prop_assert_eq!((a.valid, a.depth.to_bits()), (b.valid, b.depth.to_bits()));
                let bbox = [a.x0, a.y0, a.x1, a.y1];
                prop_assert_eq!(full.box_mean(bbox).to_bits(), corners.box_mean(bbox).to_bits());
            }
        }
    }
}

//! The reachable points of a scene on the regular grid, with O(1) lookup and the MoveAhead
//! rule.

use serde::{Deserialize, Serialize};

use super::{DiagonalRule, Rotation};
use crate::{Error, Result};

/// A cell of the reachable grid, in grid units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct GridPoint {
    /// Column (world x / step).
    pub x: i32,
    /// Row (world z / step).
    pub z: i32,
}

/// The reachable points of a scene on a regular grid, with O(1) lookup.
///
/// Deserializing checks the data as [`Grid::new`] does (and that the stored lookup table is
/// the one the points give), so a hand-edited file cannot break the lookup's invariants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GridData")]
pub struct Grid {
    step: f32,
    points: Vec<GridPoint>,
    min_x: i32,
    min_z: i32,
    width: usize,
    depth: usize,
    /// Dense `(z - min_z) * width + (x - min_x)` → point index, `u32::MAX` where unreachable.
    cells: Vec<u32>,
}

const NO_POINT: u32 = u32::MAX;

/// The most cells (reachable or not) the bounding rectangle of a [`Grid`] may span: 4096 × 4096,
/// a square kilometre at 0.25 m, so a stray point cannot make the lookup table huge.
pub const MAX_GRID_CELLS: usize = 1 << 24;

/// The serialized form of a [`Grid`], checked on the way in.
#[derive(Deserialize)]
struct GridData {
    step: f32,
    points: Vec<GridPoint>,
    min_x: i32,
    min_z: i32,
    width: usize,
    depth: usize,
    cells: Vec<u32>,
}

impl TryFrom<GridData> for Grid {
    type Error = Error;
    fn try_from(d: GridData) -> Result<Self> {
        let g = Grid::new(d.step, d.points)?;
        if (g.min_x, g.min_z, g.width, g.depth) != (d.min_x, d.min_z, d.width, d.depth)
            || g.cells != d.cells
        {
            return Err(Error::Config(
                "the grid's lookup table does not match its points".into(),
            ));
        }
        Ok(g)
    }
}

impl Grid {
    /// A grid from reachable points (kept in the given order: point indices are positions in
    /// `points`).
    ///
    /// # Errors
    /// [`Error::Config`] when `points` is empty, a point repeats, `step` is not positive, or
    /// the points' bounding rectangle spans more than [`MAX_GRID_CELLS`] cells.
    pub fn new(step: f32, points: Vec<GridPoint>) -> Result<Self> {
        if !(step.is_finite() && step > 0.0) {
            return Err(Error::Config(format!(
                "grid step must be positive, got {step}"
            )));
        }
        let Some(first) = points.first() else {
            return Err(Error::Config("a grid needs at least one point".into()));
        };
        let (mut min_x, mut max_x, mut min_z, mut max_z) = (first.x, first.x, first.z, first.z);
        for p in &points {
            min_x = min_x.min(p.x);
            max_x = max_x.max(p.x);
            min_z = min_z.min(p.z);
            max_z = max_z.max(p.z);
        }
        // In i64: the extent of two far-apart i32 points overflows i32.
        let width = (i64::from(max_x) - i64::from(min_x) + 1) as u64;
        let depth = (i64::from(max_z) - i64::from(min_z) + 1) as u64;
        if width.saturating_mul(depth) > MAX_GRID_CELLS as u64 {
            return Err(Error::Config(format!(
                "grid points span {width} × {depth} cells, more than {MAX_GRID_CELLS} (a point \
                 far from the others?)"
            )));
        }
        let (width, depth) = (width as usize, depth as usize);
        let mut cells = vec![NO_POINT; width * depth];
        for (i, p) in points.iter().enumerate() {
            let c = (p.z - min_z) as usize * width + (p.x - min_x) as usize;
            if cells[c] != NO_POINT {
                return Err(Error::Config(format!(
                    "grid point ({}, {}) appears twice",
                    p.x, p.z
                )));
            }
            cells[c] = u32::try_from(i).expect("fewer than 2^32 points");
        }
        Ok(Grid {
            step,
            points,
            min_x,
            min_z,
            width,
            depth,
            cells,
        })
    }

    /// Grid step in metres.
    pub fn step(&self) -> f32 {
        self.step
    }

    /// The reachable points.
    pub fn points(&self) -> &[GridPoint] {
        &self.points
    }

    /// Number of reachable points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false: a grid has at least one point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Index of the point at grid cell `(x, z)`, if reachable.
    #[inline]
    pub fn index_of(&self, x: i32, z: i32) -> Option<usize> {
        let cx = x.checked_sub(self.min_x)?;
        let cz = z.checked_sub(self.min_z)?;
        if cx < 0 || cz < 0 || cx as usize >= self.width || cz as usize >= self.depth {
            return None;
        }
        let v = self.cells[cz as usize * self.width + cx as usize];
        (v != NO_POINT).then_some(v as usize)
    }

    /// Whether grid cell `(x, z)` is reachable.
    #[inline]
    pub fn contains(&self, x: i32, z: i32) -> bool {
        self.index_of(x, z).is_some()
    }

    /// World coordinates (x, z) in metres of a point.
    pub fn world(&self, p: GridPoint) -> (f32, f32) {
        (p.x as f32 * self.step, p.z as f32 * self.step)
    }

    /// The bounding rectangle of the points in grid units: `(min_x, min_z, max_x, max_z)`.
    pub fn bounds(&self) -> (i32, i32, i32, i32) {
        (
            self.min_x,
            self.min_z,
            self.min_x + self.width as i32 - 1,
            self.min_z + self.depth as i32 - 1,
        )
    }

    /// Where a MoveAhead from `(x, z)` at `rotation` ends under `rule`, or `None` when it
    /// fails (target unreachable, or the diagonal rule forbids it).
    pub fn move_target(
        &self,
        x: i32,
        z: i32,
        rotation: Rotation,
        rule: DiagonalRule,
    ) -> Option<(i32, i32)> {
        let (dx, dz) = rotation.step();
        let (tx, tz) = (x + dx, z + dz);
        if !self.contains(tx, tz) {
            return None;
        }
        if rotation.is_diagonal() {
            let a = self.contains(x + dx, z);
            let b = self.contains(x, z + dz);
            let ok = match rule {
                DiagonalRule::Free => true,
                DiagonalRule::OneSide => a || b,
                DiagonalRule::BothSides => a && b,
            };
            if !ok {
                return None;
            }
        }
        Some((tx, tz))
    }
}

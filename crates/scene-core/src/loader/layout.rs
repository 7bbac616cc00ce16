//! ALFRED layouts: the reachable (x, z) positions of a scene, snapped to the grid.

use std::collections::HashMap;
use std::path::Path;

use crate::{Error, GridPoint, Result, npy};

/// Reads a layout `.npy` of reachable (x, z) positions and snaps it to the grid.
///
/// # Errors
/// The `.npy` errors, [`Error::NpyShape`] unless the array is (K, 2) with K ≥ 1, and
/// [`Error::BadPoint`] for a non-finite point, one more than 1 cm off the grid, a repeated
/// point, or points spread over more than [`crate::MAX_GRID_CELLS`] grid cells.
pub fn load_layout(path: &Path, step: f32) -> Result<Vec<GridPoint>> {
    let a = npy::read_2d(path)?;
    layout_points(&a, path, step)
}

/// Snaps an already-read (K, 2) array to grid points; `path` names it in errors.
///
/// # Errors
/// As [`load_layout`].
pub fn layout_points(a: &npy::Array2, path: &Path, step: f32) -> Result<Vec<GridPoint>> {
    if a.cols != 2 || a.rows == 0 || a.data.len() != a.rows * 2 {
        return Err(Error::NpyShape {
            path: path.to_owned(),
            shape: vec![a.rows, a.cols],
        });
    }
    let step = f64::from(step);
    let bad_at = |index: usize, reason: &str| Error::BadPoint {
        path: path.to_owned(),
        index,
        x: a.data[2 * index],
        z: a.data[2 * index + 1],
        reason: reason.to_owned(),
    };
    let points = a
        .data
        .chunks_exact(2)
        .enumerate()
        .map(|(index, xz)| {
            let (x, z) = (xz[0], xz[1]);
            let bad = |reason: &str| bad_at(index, reason);
            if !(x.is_finite() && z.is_finite()) {
                return Err(bad("not a finite number"));
            }
            let (gx, gz) = ((x / step).round(), (z / step).round());
            if (gx * step - x).abs() > 0.01 || (gz * step - z).abs() > 0.01 {
                return Err(bad(&format!("not on the {step} m grid")));
            }
            if gx.abs() > 1e6 || gz.abs() > 1e6 {
                return Err(bad("too far from the origin"));
            }
            Ok(GridPoint {
                x: gx as i32,
                z: gz as i32,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    // What `Grid::new` would refuse, reported here with the file and the point.
    let mut first = HashMap::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        if let Some(j) = first.insert(*p, i) {
            return Err(bad_at(i, &format!("repeats point {j}")));
        }
    }
    let (lo_x, hi_x, lo_z, hi_z) = points.iter().fold(
        (i64::MAX, i64::MIN, i64::MAX, i64::MIN),
        |(a, b, c, d), p| {
            let (x, z) = (i64::from(p.x), i64::from(p.z));
            (a.min(x), b.max(x), c.min(z), d.max(z))
        },
    );
    let cells = (hi_x - lo_x + 1).saturating_mul(hi_z - lo_z + 1);
    if cells > crate::MAX_GRID_CELLS as i64 {
        // Name the point farthest from the first one.
        let p0 = points[0];
        let far = points
            .iter()
            .enumerate()
            .max_by_key(|(_, p)| {
                (i64::from(p.x) - i64::from(p0.x)).abs() + (i64::from(p.z) - i64::from(p0.z)).abs()
            })
            .map_or(0, |(i, _)| i);
        return Err(bad_at(
            far,
            &format!(
                "the points span {cells} cells of the grid, more than {}",
                crate::MAX_GRID_CELLS
            ),
        ));
    }
    Ok(points)
}

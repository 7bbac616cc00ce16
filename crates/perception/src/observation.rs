//! What one state shows the agent: detections, visible objects, the 7×7 semantic feature map
//! and MJOLNIR's per-node object context.
//!
//! # Semantic feature map
//!
//! The image is cut into a 7×7 grid of cells ([`GRID`]; cell `(row, col)` covers pixel rows
//! `row·H/7 .. (row+1)·H/7`, integer division, row 0 at the top). For a vocabulary of `N`
//! nodes the map has `C = N + 2` channels, channel-major `[C][7][7]` (index
//! `(c·7 + row)·7 + col`):
//!
//! | channels | value | range |
//! | --- | --- | --- |
//! | `0..N` | fraction of the cell's pixels that show an object of node `c` | `[0, 1]` |
//! | `N` ("other") | fraction showing anything else: objects without a node, walls, floor, ceiling | `[0, 1]` |
//! | `N + 1` | mean depth of the cell's pixels, metres (distance along the camera's forward axis) | `[0, ~12]` |
//!
//! The `N + 1` fractions of a cell sum to 1. In a [`Observation`] the fractions are stored as
//! `u8` in units of 1/255 ([`Observation::semantic`], `[N+1][7][7]`) and the depths as `f32`
//! ([`Observation::cell_depth`], `[7][7]`); [`Observation::write_features`] writes the full
//! `[C][7][7]` `f32` tensor into a caller's buffer without allocating.
//!
//! This map is an **oracle** semantic encoding computed from the ground-truth instance image.
//! It stands in for the ResNet-18 7×7 layer-4 features of the reference code; nothing in it is
//! learned.
//!
//! # Object context (MJOLNIR, docs/PROTOCOL.md §4.4)
//!
//! `[N][4]`, node-major ([`CONTEXT_COLS`] columns per node), from this state's detections of
//! every instance of the node's types in frame (at any distance, as `objects_bb`):
//!
//! | column | value |
//! | --- | --- |
//! | 0 | 1 if any instance of the node has a box, else 0 |
//! | 1 | mean of all `x1` and `x2` of those boxes / frame width |
//! | 2 | mean of all `y1` and `y2` / frame height |
//! | 3 | area of the union rectangle `(max x2 − min x1)·(max y2 − min y1)` / (width·height) |
//!
//! All in `[0, 1]`; nodes not in frame are all zeros. MJOLNIR's fifth column (cosine similarity
//! of the node's GloVe vector to the target's) depends on the target, not on the state, and is
//! added by the agents crate.

use scene_core::ObjectType;

/// Cells per side of the feature map.
pub const GRID: usize = 7;

/// Cells of the feature map (`GRID²`).
pub const CELLS: usize = GRID * GRID;

/// Columns of the object context per node.
pub const CONTEXT_COLS: usize = 4;

/// Number of channels of the `f32` feature tensor for a vocabulary of `nodes` nodes
/// (`nodes` fractions, "other", depth).
pub const fn feature_channels(nodes: usize) -> usize {
    nodes + 2
}

/// One object instance in frame.
///
/// Pixel boxes are `[x1, y1, x2, y2]` with `x1, y1` the first and `x2, y2` one past the last
/// pixel column/row the object covers, so `(x2 − x1)·(y2 − y1)` is the box area in pixels
/// (as AI2-THOR's 300×300 `objects_bb`, whose values run 0–300).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Index of the object in [`scene_core::Scene::objects`].
    pub object: u16,
    /// Its type.
    pub object_type: ObjectType,
    /// Whether it is visible as AI2-THOR defines it (see [`crate::visibility`]).
    pub visible: bool,
    /// Whether it is a detector false positive added by a noise model (no real pixels).
    pub spurious: bool,
    /// Pixel box `[x1, y1, x2, y2]`.
    pub bbox: [u16; 4],
    /// Number of pixels showing the object.
    pub pixels: u32,
    /// Mean depth (metres) over the whole box region, whatever the pixels show (the paper's
    /// region φ for `r_depth`).
    pub box_depth: f32,
    /// Mean depth (metres) over the object's own pixels.
    pub object_depth: f32,
    /// Euclidean distance (metres) from the camera to the centre of the object's box.
    pub distance: f32,
    /// The horizontal distance (metres) the visibility rule compares: from the agent's
    /// vertical axis to the object's box (default rule) or to the nearest surface point of it
    /// seen in the frame ([`crate::VisibilityRule`]); visible iff it is within the visibility
    /// distance. Infinite for spurious detections.
    pub horizontal_distance: f32,
}

impl Detection {
    /// Box area in pixels, `(x2 − x1)·(y2 − y1)`.
    #[inline]
    pub fn box_area(&self) -> u32 {
        let [x1, y1, x2, y2] = self.bbox;
        u32::from(x2 - x1) * u32::from(y2 - y1)
    }

    /// Box area as a fraction of a `width × height` frame.
    #[inline]
    pub fn box_area_fraction(&self, width: u32, height: u32) -> f32 {
        self.box_area() as f32 / (width as f32 * height as f32)
    }

    /// The box scaled to a frame of `size × size` pixels (for comparison with AI2-THOR's
    /// 300×300 `objects_bb`), from a square frame of `from` pixels.
    pub fn bbox_scaled(&self, from: u32, size: u32) -> [f32; 4] {
        let s = size as f32 / from as f32;
        self.bbox.map(|v| f32::from(v) * s)
    }
}

/// A borrowed view of one state's observation; looking one up allocates nothing.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Fractions `[N+1][7][7]` in units of 1/255 (nodes, then "other"); see the module docs.
    pub semantic: &'a [u8],
    /// Mean depth per cell `[7][7]`, metres.
    pub cell_depth: &'a [f32],
    /// Object context `[N][4]`, node-major; see the module docs.
    pub context: &'a [f32],
    /// Every object instance in frame (visible or not), sorted by object index.
    pub detections: &'a [Detection],
    /// Indices (into [`scene_core::Scene::objects`]) of the visible objects, ascending.
    pub visible: &'a [u16],
}

impl Observation<'_> {
    /// Number of vocabulary nodes `N` the view was made with.
    pub fn nodes(&self) -> usize {
        self.context.len() / CONTEXT_COLS
    }

    /// Whether object `object` is visible.
    #[inline]
    pub fn is_visible(&self, object: u16) -> bool {
        self.visible.binary_search(&object).is_ok()
    }

    /// The detection of object `object`, if it is in frame.
    #[inline]
    pub fn detection(&self, object: u16) -> Option<&Detection> {
        self.detections
            .binary_search_by_key(&object, |d| d.object)
            .ok()
            .map(|i| &self.detections[i])
    }

    /// The first detection of type `t` (AI2-THOR's `objects_bb` order is by instance; the
    /// reference rewards use the first box of a type).
    pub fn first_of_type(&self, t: ObjectType) -> Option<&Detection> {
        self.detections.iter().find(|d| d.object_type == t)
    }

    /// Whether any instance of type `t` is visible.
    pub fn type_visible(&self, t: ObjectType) -> bool {
        self.detections
            .iter()
            .any(|d| d.visible && d.object_type == t)
    }

    /// Writes the `[N+2][7][7]` `f32` feature tensor (fractions in `[0, 1]`, then the depth
    /// channel in metres) into `out`.
    ///
    /// # Panics
    /// When `out.len() != feature_channels(N) · 49`.
    pub fn write_features(&self, out: &mut [f32]) {
        let n1 = self.semantic.len();
        assert_eq!(
            out.len(),
            n1 + CELLS,
            "the feature buffer must hold [N+2][7][7] values"
        );
        const SCALE: f32 = 1.0 / 255.0;
        for (o, s) in out[..n1].iter_mut().zip(self.semantic) {
            *o = f32::from(*s) * SCALE;
        }
        out[n1..].copy_from_slice(self.cell_depth);
    }

    /// The fraction of cell `(row, col)` showing node `channel` (or "other" for `N`).
    ///
    /// # Panics
    /// When `channel > N` or `row`, `col` are not below [`GRID`].
    pub fn fraction(&self, channel: usize, row: usize, col: usize) -> f32 {
        f32::from(self.semantic[(channel * GRID + row) * GRID + col]) / 255.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(object: u16, t: ObjectType, visible: bool) -> Detection {
        Detection {
            object,
            object_type: t,
            visible,
            spurious: false,
            bbox: [10, 20, 30, 60],
            pixels: 500,
            box_depth: 2.0,
            object_depth: 1.5,
            distance: 1.8,
            horizontal_distance: 1.2,
        }
    }

    #[test]
    fn box_area_and_lookup() {
        let d = det(3, ObjectType::Apple, true);
        assert_eq!(d.box_area(), 800);
        approx::assert_relative_eq!(d.box_area_fraction(100, 100), 0.08);
        for (a, b) in d
            .bbox_scaled(100, 300)
            .iter()
            .zip([30.0, 60.0, 90.0, 180.0])
        {
            approx::assert_relative_eq!(*a, b);
        }
        let dets = [det(1, ObjectType::Bowl, false), d];
        let semantic = vec![255u8; 3 * CELLS];
        let depth = vec![2.5f32; CELLS];
        let context = vec![0.0f32; 2 * CONTEXT_COLS];
        let obs = Observation {
            semantic: &semantic,
            cell_depth: &depth,
            context: &context,
            detections: &dets,
            visible: &[3],
        };
        assert_eq!(obs.nodes(), 2);
        assert!(obs.is_visible(3) && !obs.is_visible(1));
        assert_eq!(
            obs.detection(1).map(|d| d.object_type),
            Some(ObjectType::Bowl)
        );
        assert!(obs.detection(2).is_none());
        assert!(obs.type_visible(ObjectType::Apple) && !obs.type_visible(ObjectType::Bowl));
        let mut out = vec![0.0; feature_channels(2) * CELLS];
        obs.write_features(&mut out);
        approx::assert_relative_eq!(out[0], 1.0);
        approx::assert_relative_eq!(out[3 * CELLS], 2.5);
        approx::assert_relative_eq!(obs.fraction(2, 6, 6), 1.0);
    }
}

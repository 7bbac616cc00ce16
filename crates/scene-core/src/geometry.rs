//! Boxes in the Unity world frame (metres, y up, x/z the floor plane).

use nalgebra::{Matrix3, Point3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// An axis-aligned box given by its centre and full size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Centre of the box.
    pub center: Point3<f32>,
    /// Full extent along x, y and z (non-negative).
    pub size: Vector3<f32>,
}

impl Aabb {
    /// A box from its centre and size.
    pub fn new(center: Point3<f32>, size: Vector3<f32>) -> Self {
        Aabb { center, size }
    }

    /// A box from two opposite corners (in any order).
    pub fn from_corners(a: Point3<f32>, b: Point3<f32>) -> Self {
        let min = a.inf(&b);
        let max = a.sup(&b);
        Aabb {
            center: nalgebra::center(&min, &max),
            size: max - min,
        }
    }

    /// The corner with the smallest coordinates.
    pub fn min(&self) -> Point3<f32> {
        self.center - self.size * 0.5
    }

    /// The corner with the largest coordinates.
    pub fn max(&self) -> Point3<f32> {
        self.center + self.size * 0.5
    }

    /// Whether `p` lies inside the box or on its boundary, grown by `margin` on every side.
    pub fn contains(&self, p: &Point3<f32>, margin: f32) -> bool {
        let d = (p - self.center).abs();
        let h = self.size * 0.5 + Vector3::repeat(margin);
        d.x <= h.x && d.y <= h.y && d.z <= h.z
    }

    /// Whether the floor-plane point (x, z) lies inside the box's x/z footprint, grown by
    /// `margin`.
    pub fn contains_xz(&self, x: f32, z: f32, margin: f32) -> bool {
        (x - self.center.x).abs() <= self.size.x * 0.5 + margin
            && (z - self.center.z).abs() <= self.size.z * 0.5 + margin
    }

    /// The smallest box containing both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb::from_corners(self.min().inf(&other.min()), self.max().sup(&other.max()))
    }
}

/// An oriented box: centre, rotation (its local axes as columns) and half extents.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Obb {
    /// Centre of the box.
    pub center: Point3<f32>,
    /// Rotation from the box's local frame to the world.
    pub rotation: Rotation3<f32>,
    /// Half of the full extent along each local axis.
    pub half_extents: Vector3<f32>,
}

impl Obb {
    /// A box rotated by `yaw_deg` about the world y axis (Unity's `rotation.y`, clockwise seen
    /// from above, so that local +z turns towards +x).
    pub fn from_yaw(center: Point3<f32>, size: Vector3<f32>, yaw_deg: f32) -> Self {
        Obb {
            center,
            rotation: Rotation3::from_axis_angle(&Vector3::y_axis(), yaw_deg.to_radians()),
            half_extents: size * 0.5,
        }
    }

    /// The box spanned by 8 corner points as AI2-THOR lists them in
    /// `objectOrientedBoundingBox.cornerPoints` (corner 0 and its neighbours 1, 3 and 4).
    ///
    /// Returns `None` when the corners do not form a box (edges not orthogonal within 2°, or
    /// degenerate).
    pub fn from_corners(corners: &[Point3<f32>; 8]) -> Option<Self> {
        let c0 = corners[0];
        let mut edges = [corners[1] - c0, corners[3] - c0, corners[4] - c0];
        // Make the local y axis the edge closest to world up, so that "bottom" means bottom.
        let up = (0..3)
            .max_by(|a, b| edges[*a].y.abs().total_cmp(&edges[*b].y.abs()))
            .unwrap_or(2);
        edges.swap(1, up);
        let lengths = edges.map(|e| e.norm());
        if lengths.iter().any(|l| !l.is_finite()) {
            return None;
        }
        // Degenerate (flat) boxes happen for thin objects; keep a minimum thickness.
        let eps = 1e-4_f32;
        let mut axes = [Vector3::zeros(); 3];
        for i in 0..3 {
            if lengths[i] < eps {
                return None;
            }
            axes[i] = edges[i] / lengths[i];
        }
        let cos_tol = 2.0_f32.to_radians().sin();
        if axes[0].dot(&axes[1]).abs() > cos_tol
            || axes[0].dot(&axes[2]).abs() > cos_tol
            || axes[1].dot(&axes[2]).abs() > cos_tol
        {
            return None;
        }
        // Orthonormalise (Gram-Schmidt) and make the frame right-handed.
        let x = axes[0];
        let y = (axes[1] - x * x.dot(&axes[1])).normalize();
        let mut z = x.cross(&y);
        let mut half = Vector3::new(lengths[0], lengths[1], lengths[2]) * 0.5;
        if z.dot(&axes[2]) < 0.0 {
            z = -z;
        }
        let center = corners
            .iter()
            .fold(Vector3::zeros(), |acc, p| acc + p.coords)
            / 8.0;
        half = half.map(|h| h.max(eps));
        let m = Matrix3::from_columns(&[x, y, z]);
        Some(Obb {
            center: Point3::from(center),
            rotation: Rotation3::from_matrix_unchecked(m),
            half_extents: half,
        })
    }

    /// The 8 corners of the box.
    pub fn corners(&self) -> [Point3<f32>; 8] {
        let mut out = [Point3::origin(); 8];
        for (i, c) in out.iter_mut().enumerate() {
            let s = Vector3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            *c = self.center + self.rotation * self.half_extents.component_mul(&s);
        }
        out
    }

    /// The axis-aligned box around this box.
    pub fn aabb(&self) -> Aabb {
        let c = self.corners();
        let (min, max) = c[1..]
            .iter()
            .fold((c[0], c[0]), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
        Aabb::from_corners(min, max)
    }

    /// Whether `p` is inside the box, grown by `margin` on every side.
    pub fn contains(&self, p: &Point3<f32>, margin: f32) -> bool {
        let local = self.rotation.inverse() * (p - self.center);
        local
            .abs()
            .iter()
            .zip(self.half_extents.iter())
            .all(|(d, h)| *d <= h + margin)
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;

    use super::*;

    #[test]
    fn aabb_corners_and_containment() {
        let b = Aabb::new(Point3::new(1.0, 0.5, -1.0), Vector3::new(2.0, 1.0, 4.0));
        assert_relative_eq!(b.min(), Point3::new(0.0, 0.0, -3.0));
        assert_relative_eq!(b.max(), Point3::new(2.0, 1.0, 1.0));
        assert!(b.contains(&Point3::new(2.0, 1.0, 1.0), 0.0));
        assert!(!b.contains(&Point3::new(2.1, 1.0, 1.0), 0.0));
        assert!(b.contains(&Point3::new(2.1, 1.0, 1.0), 0.2));
        assert!(b.contains_xz(0.0, -3.0, 0.0));
        let u = b.union(&Aabb::new(
            Point3::new(5.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 1.0),
        ));
        assert_relative_eq!(u.max(), Point3::new(5.5, 1.0, 1.0));
    }

    #[test]
    fn obb_from_yaw_turns_z_towards_x() {
        let b = Obb::from_yaw(Point3::origin(), Vector3::new(2.0, 1.0, 4.0), 90.0);
        let aabb = b.aabb();
        assert_relative_eq!(aabb.size, Vector3::new(4.0, 1.0, 2.0), epsilon = 1e-5);
        // Local +z (the long side) points along world +x after a yaw of 90°.
        let local_z = b.rotation * Vector3::z();
        assert_relative_eq!(local_z, Vector3::x(), epsilon = 1e-6);
    }

    #[test]
    fn obb_round_trips_through_its_corners() {
        let b = Obb::from_yaw(
            Point3::new(1.0, 2.0, 3.0),
            Vector3::new(0.4, 0.2, 0.6),
            30.0,
        );
        let c = b.corners();
        // AI2-THOR's order: corner 0's neighbours are 1, 3 and 4; ours are 1, 2 and 4.
        let thor = [c[0], c[1], c[3], c[2], c[4], c[5], c[7], c[6]];
        let back = Obb::from_corners(&thor).expect("a box");
        assert_relative_eq!(back.center, b.center, epsilon = 1e-5);
        let mut h1: Vec<f32> = back.half_extents.iter().copied().collect();
        let mut h0: Vec<f32> = b.half_extents.iter().copied().collect();
        h1.sort_by(f32::total_cmp);
        h0.sort_by(f32::total_cmp);
        for (a, b) in h1.iter().zip(&h0) {
            assert_relative_eq!(a, b, epsilon = 1e-5);
        }
        assert!(back.contains(&Point3::new(1.0, 2.0, 3.0), 0.0));
    }

    #[test]
    fn skewed_corners_are_not_a_box() {
        let mut c = [Point3::origin(); 8];
        c[1] = Point3::new(1.0, 0.0, 0.0);
        c[3] = Point3::new(1.0, 0.0, 1.0);
        c[4] = Point3::new(0.0, 1.0, 0.0);
        assert!(Obb::from_corners(&c).is_none());
    }
}

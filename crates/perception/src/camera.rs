//! The pinhole camera at the agent's eye.
//!
//! The camera sits at [`Pose::eye`] (agent position + `eye_offset`, 1.575 m above the floor by
//! default). Heading `yaw` turns it about the world y axis (0° looks along +z, 90° along +x);
//! `horizon` pitches it, positive looking down. Its basis:
//!
//! ```text
//! forward = ( sin(yaw)·cos(h), −sin(h), cos(yaw)·cos(h) )
//! right   = ( cos(yaw),          0,     −sin(yaw)       )
//! up      = ( sin(yaw)·sin(h),  cos(h), cos(yaw)·sin(h) )
//! ```
//!
//! Pixel `(x, y)` (column, row; row 0 at the top) of a `W × H` frame looks along
//! `forward + u·right + v·up` with `u = (2(x + ½)/W − 1)·tan(fov/2)` and
//! `v = (1 − 2(y + ½)/H)·tan(fov/2)`. That direction has a forward component of exactly 1, so
//! the ray parameter `t` of a hit *is* its depth along the forward axis (AI2-THOR's depth
//! convention).

use nalgebra::{Point3, Vector3};
use scene_core::Pose;

/// A pinhole camera with a square or rectangular frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Position of the optical centre.
    pub eye: Point3<f32>,
    /// Unit forward axis.
    pub forward: Vector3<f32>,
    /// Unit right axis (image x grows along it).
    pub right: Vector3<f32>,
    /// Unit up axis (image y grows against it).
    pub up: Vector3<f32>,
    /// `tan(fov / 2)`.
    pub tan_half: f32,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
}

impl Camera {
    /// The camera of `pose` with field of view `fov_deg` and a `width × height` frame.
    pub fn new(pose: &Pose, fov_deg: f32, width: u32, height: u32) -> Self {
        Self::look(
            pose.eye(),
            pose.yaw_deg,
            pose.horizon_deg,
            fov_deg,
            width,
            height,
        )
    }

    /// A camera at `eye` with heading `yaw_deg` and pitch `horizon_deg` (positive down).
    pub fn look(
        eye: Point3<f32>,
        yaw_deg: f32,
        horizon_deg: f32,
        fov_deg: f32,
        width: u32,
        height: u32,
    ) -> Self {
        let (sy, cy) = yaw_deg.to_radians().sin_cos();
        let (sh, ch) = horizon_deg.to_radians().sin_cos();
        Camera {
            eye,
            forward: Vector3::new(sy * ch, -sh, cy * ch),
            right: Vector3::new(cy, 0.0, -sy),
            up: Vector3::new(sy * sh, ch, cy * sh),
            tan_half: (fov_deg.to_radians() * 0.5).tan(),
            width,
            height,
        }
    }

    /// The image-plane coordinate `u` of pixel column `x` (its centre).
    #[inline]
    pub fn u_of(&self, x: f32) -> f32 {
        ((2.0 * (x + 0.5)) / self.width as f32 - 1.0) * self.tan_half
    }

    /// The image-plane coordinate `v` of pixel row `y` (its centre).
    #[inline]
    pub fn v_of(&self, y: f32) -> f32 {
        (1.0 - (2.0 * (y + 0.5)) / self.height as f32) * self.tan_half
    }

    /// The (unnormalised, forward component 1) direction through the centre of pixel `(x, y)`.
    #[inline]
    pub fn pixel_dir(&self, x: u32, y: u32) -> Vector3<f32> {
        self.dir_uv(self.u_of(x as f32), self.v_of(y as f32))
    }

    /// The direction `forward + u·right + v·up`.
    #[inline]
    pub fn dir_uv(&self, u: f32, v: f32) -> Vector3<f32> {
        self.forward + self.right * u + self.up * v
    }

    /// Projects a world point to continuous pixel coordinates and its depth; `None` behind the
    /// camera.
    pub fn project(&self, p: &Point3<f32>) -> Option<(f32, f32, f32)> {
        let d = p - self.eye;
        let z = d.dot(&self.forward);
        if z <= 1e-6 {
            return None;
        }
        let u = d.dot(&self.right) / z / self.tan_half;
        let v = d.dot(&self.up) / z / self.tan_half;
        Some((
            (u + 1.0) * 0.5 * self.width as f32,
            (1.0 - v) * 0.5 * self.height as f32,
            z,
        ))
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;

    use super::*;

    #[test]
    fn basis_is_orthonormal_and_follows_unity() {
        for yaw in [0.0, 45.0, 90.0, 270.0] {
            for h in [-30.0, 0.0, 30.0] {
                let c = Camera::look(Point3::origin(), yaw, h, 90.0, 10, 10);
                assert_relative_eq!(c.forward.norm(), 1.0, epsilon = 1e-6);
                assert_relative_eq!(c.up.norm(), 1.0, epsilon = 1e-6);
                assert_relative_eq!(c.forward.dot(&c.up), 0.0, epsilon = 1e-6);
                assert_relative_eq!(c.forward.dot(&c.right), 0.0, epsilon = 1e-6);
                // Left-handed (Unity): right × up = forward... with y up, x right, z forward.
                assert_relative_eq!(c.up.cross(&c.forward), c.right, epsilon = 1e-6);
            }
        }
        let c = Camera::look(Point3::origin(), 90.0, 0.0, 90.0, 10, 10);
        assert_relative_eq!(c.forward, Vector3::x(), epsilon = 1e-6);
        let down = Camera::look(Point3::origin(), 0.0, 30.0, 90.0, 10, 10);
        assert!(down.forward.y < 0.0, "positive horizon looks down");
    }

    #[test]
    fn projection_inverts_pixel_rays() {
        let c = Camera::look(Point3::new(1.0, 1.5, -2.0), 135.0, 30.0, 90.0, 64, 48);
        let d = c.pixel_dir(10, 40);
        let p = c.eye + d * 3.0;
        let (x, y, z) = c.project(&p).unwrap();
        assert_relative_eq!(x, 10.5, epsilon = 1e-3);
        assert_relative_eq!(y, 40.5, epsilon = 1e-3);
        assert_relative_eq!(z, 3.0, epsilon = 1e-5);
        assert!(c.project(&(c.eye - c.forward)).is_none());
    }
}

//! PNG pictures of frames for people: a colour-mapped depth image and an instance image.
//!
//! - Depth: near is bright yellow, far is dark purple (a piecewise-linear "inferno"-like
//!   map over `0..max_depth` metres); missing pixels (depth 0) are black.
//! - Instances: each object gets a stable colour hashed from its index; the floor is brown,
//!   walls are light grey, the ceiling is white and misses are black.

use std::path::Path;

use image::{Rgb, RgbImage};

use crate::render::{CEILING, FLOOR, Frame, WALL, is_object};
use crate::{Error, Result};

const INFERNO: [[u8; 3]; 6] = [
    [252, 255, 164],
    [249, 142, 9],
    [188, 55, 84],
    [120, 28, 109],
    [40, 11, 84],
    [0, 0, 4],
];

/// The colour of a depth, `0..max` mapped near-bright to far-dark.
pub fn depth_colour(depth: f32, max: f32) -> [u8; 3] {
    if depth <= 0.0 || !depth.is_finite() {
        return [0, 0, 0];
    }
    let x = (depth / max).clamp(0.0, 1.0) * (INFERNO.len() - 1) as f32;
    let i = (x.floor() as usize).min(INFERNO.len() - 2);
    let f = x - i as f32;
    let (a, b) = (INFERNO[i], INFERNO[i + 1]);
    [0, 1, 2].map(|c| (f32::from(a[c]) * (1.0 - f) + f32::from(b[c]) * f).round() as u8)
}

/// The colour of an instance id.
pub fn instance_colour(id: u16) -> [u8; 3] {
    match id {
        FLOOR => [150, 110, 70],
        WALL => [205, 205, 210],
        CEILING => [250, 250, 250],
        _ if !is_object(id) => [0, 0, 0],
        _ => {
            let mut h = crate::hash::Fnv::new();
            h.write(&id.to_le_bytes());
            let v = h.finish();
            // Keep colours saturated enough to stand out from the grey background.
            [
                (v & 0xff) as u8,
                ((v >> 8) & 0xff) as u8,
                ((v >> 16) & 0xff) as u8,
            ]
            .map(|c| 40 + c / 6 * 5)
        }
    }
}

/// The depth image of `frame`; `max_depth` (metres) is the darkest depth.
pub fn depth_image(frame: &Frame, max_depth: f32) -> RgbImage {
    RgbImage::from_fn(frame.width(), frame.height(), |x, y| {
        Rgb(depth_colour(frame.depth_at(x, y), max_depth))
    })
}

/// The instance image of `frame`.
pub fn instance_image(frame: &Frame) -> RgbImage {
    RgbImage::from_fn(frame.width(), frame.height(), |x, y| {
        Rgb(instance_colour(frame.instance_at(x, y)))
    })
}

/// Writes `img` as a PNG file atomically ([`scene_core::temp::write_atomic`]): the file is
/// complete or absent (the old one kept), never empty or cut short, and every failure of
/// the write (a full disk included) is an error.
///
/// # Errors
/// [`Error::Image`] naming the file when encoding or writing fails.
pub fn save_png(img: &RgbImage, path: &Path) -> Result<()> {
    let err = |source| Error::Image {
        path: path.to_owned(),
        source,
    };
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(err)?;
    scene_core::temp::write_atomic(path, &bytes).map_err(|e| err(image::ImageError::IoError(e)))
}

/// Writes the colour-mapped depth image of `frame` as a PNG ([`save_png`]).
///
/// # Errors
/// [`Error::Image`] when the file cannot be written.
pub fn write_depth_png(frame: &Frame, max_depth: f32, path: &Path) -> Result<()> {
    save_png(&depth_image(frame, max_depth), path)
}

/// Writes the instance image of `frame` as a PNG ([`save_png`]).
///
/// # Errors
/// [`Error::Image`] when the file cannot be written.
pub fn write_instance_png(frame: &Frame, path: &Path) -> Result<()> {
    save_png(&instance_image(frame), path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_are_ordered_and_distinct() {
        assert_eq!(depth_colour(0.0, 5.0), [0, 0, 0]);
        assert_eq!(depth_colour(0.001, 5.0), [252, 255, 164]);
        assert_eq!(depth_colour(50.0, 5.0), [0, 0, 4]);
        let bright = |c: [u8; 3]| c.iter().map(|v| u32::from(*v)).sum::<u32>();
        assert!(bright(depth_colour(1.0, 5.0)) > bright(depth_colour(4.0, 5.0)));
        assert_ne!(instance_colour(1), instance_colour(2));
        assert_eq!(instance_colour(WALL), [205, 205, 210]);
    }

    #[test]
    fn pngs_are_written_and_read_back() {
        let mut f = Frame::new(4, 3);
        f.depth_mut().fill(2.0);
        let dir = tempfile::tempdir().unwrap();
        let (d, i) = (dir.path().join("d.png"), dir.path().join("i.png"));
        write_depth_png(&f, 5.0, &d).unwrap();
        write_instance_png(&f, &i).unwrap();
        let back = image::open(&d).unwrap().to_rgb8();
        assert_eq!(back.dimensions(), (4, 3));
        assert_eq!(back.get_pixel(0, 0).0, depth_colour(2.0, 5.0));
        // A folder that cannot exist (under a file): an error, and nothing left behind.
        let e = write_depth_png(&f, 5.0, &d.join("x.png")).unwrap_err();
        assert!(e.to_string().contains("d.png"), "{e}");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 2, "no temporary file");
    }
}

//! Top-down pictures of a scene (`objnav scene show`): the floor, the reachable grid, object
//! footprints coloured by type with labels, and an optional agent pose arrow.

use std::path::Path;

use anyhow::Context as _;
use image::{Rgb, RgbImage};
use scene_core::{AgentState, NavConfig, Scene};

/// Pixels per metre.
const SCALE: f32 = 90.0;
/// Margin around the floor, metres.
const MARGIN: f32 = 0.4;

/// Draws `scene` (and `pose`, if given) and writes it as a PNG to `out`.
pub(crate) fn write_map(
    scene: &Scene,
    cfg: &NavConfig,
    pose: Option<&AgentState>,
    out: &Path,
) -> anyhow::Result<()> {
    let img = draw(scene, cfg, pose);
    img.save(out)
        .with_context(|| format!("cannot write {}", out.display()))
}

/// World (x, z) → image (column, row): +x to the right, +z up.
struct View {
    min_x: f32,
    max_z: f32,
}

impl View {
    fn px(&self, x: f32, z: f32) -> (f32, f32) {
        ((x - self.min_x) * SCALE, (self.max_z - z) * SCALE)
    }
}

pub(crate) fn draw(scene: &Scene, cfg: &NavConfig, pose: Option<&AgentState>) -> RgbImage {
    let floor = scene.floor_box();
    let (lo, hi) = (floor.min(), floor.max());
    let view = View {
        min_x: lo.x - MARGIN,
        max_z: hi.z + MARGIN,
    };
    let w = ((hi.x - lo.x + 2.0 * MARGIN) * SCALE).ceil() as u32;
    let h = ((hi.z - lo.z + 2.0 * MARGIN) * SCALE).ceil() as u32 + 14;
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    // Floor.
    let (x0, y0) = view.px(lo.x, hi.z);
    let (x1, y1) = view.px(hi.x, lo.z);
    fill_rect(&mut img, x0, y0, x1, y1, Rgb([232, 232, 226]), 1.0);
    // Reachable grid points.
    let step = scene.grid.step();
    for p in scene.grid.points() {
        let (x, z) = (p.x as f32 * step, p.z as f32 * step);
        let (cx, cy) = view.px(x, z);
        fill_rect(
            &mut img,
            cx - 2.0,
            cy - 2.0,
            cx + 2.0,
            cy + 2.0,
            Rgb([90, 150, 90]),
            1.0,
        );
    }
    // Objects, largest footprint first so small ones stay visible on top.
    let mut order: Vec<usize> = (0..scene.objects.len())
        .filter(|&i| i != scene.floor)
        .collect();
    let area = |i: usize| {
        let s = scene.objects[i].aabb.size;
        s.x * s.z
    };
    order.sort_by(|a, b| area(*b).total_cmp(&area(*a)));
    for &i in &order {
        let o = &scene.objects[i];
        let colour = type_colour(o.object_type.index());
        let b = o.best_box();
        // Footprint: the convex hull of the box's corners projected on the floor.
        let quad = convex_hull(b.corners().iter().map(|c| view.px(c.x, c.z)).collect());
        fill_polygon(&mut img, &quad, colour, 0.35);
        for k in 0..quad.len() {
            let (a, c) = (quad[k], quad[(k + 1) % quad.len()]);
            line(&mut img, a, c, darken(colour));
        }
    }
    draw_labels(&mut img, scene, &view, &order);
    if let Some(s) = pose {
        draw_agent(&mut img, &view, cfg, s);
    }
    let caption = format!(
        "{} ({}): {} objects, {} reachable points, {:.2} m grid",
        scene.name,
        scene.room_type,
        scene.objects.len(),
        scene.grid.len(),
        step
    );
    text(&mut img, 4.0, (h - 11) as f32, &caption, Rgb([0, 0, 0]));
    img
}

/// Type names over the boxes (after all boxes), skipping any that would overlap an earlier one.
fn draw_labels(img: &mut RgbImage, scene: &Scene, view: &View, order: &[usize]) {
    let mut labels: Vec<(f32, f32, f32, f32)> = Vec::new();
    for &i in order.iter().rev() {
        let o = &scene.objects[i];
        let name = o.object_type.name();
        let (cx, cy) = view.px(o.aabb.center.x, o.aabb.center.z);
        let tw = 8.0 * name.len() as f32;
        let r = (cx - tw / 2.0, cy - 4.0, cx + tw / 2.0, cy + 4.0);
        if labels
            .iter()
            .any(|l| r.0 < l.2 && l.0 < r.2 && r.1 < l.3 && l.1 < r.3)
        {
            continue;
        }
        labels.push(r);
        fill_rect(
            img,
            r.0 - 1.0,
            r.1 - 1.0,
            r.2 + 1.0,
            r.3 + 1.0,
            Rgb([255, 255, 255]),
            0.7,
        );
        text(
            img,
            r.0,
            r.1,
            name,
            darken(type_colour(o.object_type.index())),
        );
    }
}

/// The agent at state `s`: an arrow along its heading.
fn draw_agent(img: &mut RgbImage, view: &View, cfg: &NavConfig, s: &AgentState) {
    let p = cfg.pose(s);
    let (cx, cy) = view.px(p.position.x, p.position.z);
    let yaw = p.yaw_deg.to_radians();
    // Heading in image space: +z is up (−row), +x right.
    let (dx, dy) = (yaw.sin(), -yaw.cos());
    let tip = (cx + dx * 22.0, cy + dy * 22.0);
    let left = (cx - dy * 8.0 - dx * 4.0, cy + dx * 8.0 - dy * 4.0);
    let right = (cx + dy * 8.0 - dx * 4.0, cy - dx * 8.0 - dy * 4.0);
    fill_polygon(img, &[tip, left, right], Rgb([200, 30, 30]), 1.0);
}

/// A distinct, stable colour per type index (golden-angle hues).
fn type_colour(i: usize) -> Rgb<u8> {
    let hue = (i as f32 * 137.508) % 360.0;
    hsv(hue, 0.65, 0.85)
}

fn hsv(h: f32, s: f32, v: f32) -> Rgb<u8> {
    let c = v * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let to = |f: f32| ((f + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    Rgb([to(r), to(g), to(b)])
}

fn darken(c: Rgb<u8>) -> Rgb<u8> {
    Rgb(c.0.map(|v| (f32::from(v) * 0.55) as u8))
}

fn blend(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>, alpha: f32) {
    if x < 0 || y < 0 || x >= i64::from(img.width()) || y >= i64::from(img.height()) {
        return;
    }
    let p = img.get_pixel_mut(x as u32, y as u32);
    for k in 0..3 {
        p.0[k] = (f32::from(p.0[k]) * (1.0 - alpha) + f32::from(c.0[k]) * alpha).round() as u8;
    }
}

fn fill_rect(img: &mut RgbImage, x0: f32, y0: f32, x1: f32, y1: f32, c: Rgb<u8>, alpha: f32) {
    for y in y0.min(y1).round() as i64..=y0.max(y1).round() as i64 {
        for x in x0.min(x1).round() as i64..=x0.max(x1).round() as i64 {
            blend(img, x, y, c, alpha);
        }
    }
}

/// Convex hull (Andrew's monotone chain), counter-clockwise in image coordinates.
fn convex_hull(mut pts: Vec<(f32, f32)>) -> Vec<(f32, f32)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-3 && (a.1 - b.1).abs() < 1e-3);
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f32, f32), a: (f32, f32), b: (f32, f32)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f32, f32)> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f32, f32)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Fills a convex polygon (points in order around it).
fn fill_polygon(img: &mut RgbImage, pts: &[(f32, f32)], c: Rgb<u8>, alpha: f32) {
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for p in pts {
        x0 = x0.min(p.0);
        y0 = y0.min(p.1);
        x1 = x1.max(p.0);
        y1 = y1.max(p.1);
    }
    for y in y0.floor() as i64..=y1.ceil() as i64 {
        for x in x0.floor() as i64..=x1.ceil() as i64 {
            let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
            let mut sign = 0i32;
            let inside = (0..pts.len()).all(|k| {
                let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
                let cross = (b.0 - a.0) * (py - a.1) - (b.1 - a.1) * (px - a.0);
                let s = if cross > 0.0 {
                    1
                } else if cross < 0.0 {
                    -1
                } else {
                    0
                };
                if s == 0 {
                    return true;
                }
                if sign == 0 {
                    sign = s;
                }
                s == sign
            });
            if inside {
                blend(img, x, y, c, alpha);
            }
        }
    }
}

fn line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), c: Rgb<u8>) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    for k in 0..=n {
        let t = k as f32 / n as f32;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        blend(img, x.round() as i64, y.round() as i64, c, 1.0);
    }
}

/// Writes `s` with the 8×8 public-domain bitmap font; (x, y) is the top-left corner.
fn text(img: &mut RgbImage, x: f32, y: f32, s: &str, c: Rgb<u8>) {
    for (i, ch) in s.chars().enumerate() {
        let Some(glyph) = font8x8::legacy::BASIC_LEGACY.get(ch as usize) else {
            continue;
        };
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) != 0 {
                    blend(
                        img,
                        (x + (i * 8 + col) as f32).round() as i64,
                        (y + row as f32).round() as i64,
                        c,
                        1.0,
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_fill_covers_the_inside_only() {
        let mut img = RgbImage::from_pixel(10, 10, Rgb([0, 0, 0]));
        let sq = convex_hull(vec![(2.0, 2.0), (8.0, 2.0), (8.0, 8.0), (2.0, 8.0)]);
        fill_polygon(&mut img, &sq, Rgb([255, 0, 0]), 1.0);
        assert_eq!(img.get_pixel(5, 5).0, [255, 0, 0]);
        assert_eq!(img.get_pixel(0, 0).0, [0, 0, 0]);
        assert_eq!(img.get_pixel(9, 5).0, [0, 0, 0]);
    }

    #[test]
    fn hull_of_a_square_with_inner_points() {
        let h = convex_hull(vec![
            (0.0, 0.0),
            (1.0, 0.0),
            (0.5, 0.5),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.2, 0.8),
        ]);
        assert_eq!(h.len(), 4);
    }

    #[test]
    fn colours_differ_between_neighbouring_types() {
        assert_ne!(type_colour(0), type_colour(1));
        assert_ne!(type_colour(5), type_colour(6));
    }

    #[test]
    fn text_draws_pixels() {
        let mut img = RgbImage::from_pixel(40, 10, Rgb([255, 255, 255]));
        text(&mut img, 0.0, 0.0, "Ab", Rgb([0, 0, 0]));
        let dark = img.pixels().filter(|p| p.0 == [0, 0, 0]).count();
        assert!(dark > 10);
    }
}

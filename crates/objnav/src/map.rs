//! Top-down pictures of a scene (`objnav scene show`): the floor, the reachable grid, object
//! footprints coloured by type with labels, and an optional agent pose arrow; and of an
//! evaluation episode on it (`objnav episode`): the path, the target instances, the parents that
//! paid partial rewards, and a strip chart of the reward terms per step.

use std::path::Path;

use anyhow::Context as _;
use image::{Rgb, RgbImage};
use nav_env::metrics::{EpisodeResult, PathMetric, Trajectory};
use scene_core::{Action, AgentState, NavConfig, Scene};

/// Pixels per metre.
const SCALE: f32 = 90.0;
/// Margin around the floor, metres.
const MARGIN: f32 = 0.4;
/// The largest side of a map, pixels.
const MAX_SIDE: u32 = 8192;

/// Draws `scene` (and `pose`, if given) and writes it as a PNG to `out`.
pub(crate) fn write_map(
    scene: &Scene,
    cfg: &NavConfig,
    pose: Option<&AgentState>,
    out: &Path,
) -> anyhow::Result<()> {
    let img = draw(scene, cfg, pose);
    perception::png::save_png(&img, out).with_context(|| format!("cannot write {}", out.display()))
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
    let (mut img, view) = draw_scene(scene, 0, 14, &|_| None);
    let h = img.height();
    if let Some(s) = pose {
        draw_agent(&mut img, &view, cfg, s);
    }
    let caption = format!(
        "{} ({}): {} objects, {} reachable points, {:.2} m grid",
        scene.name,
        scene.room_type,
        scene.objects.len(),
        scene.grid.len(),
        scene.grid.step()
    );
    text(&mut img, 4.0, (h - 11) as f32, &caption, Rgb([0, 0, 0]));
    img
}

/// The floor, the grid and the objects, on a canvas at least `min_w` wide (the map centred)
/// with `below` empty rows under the map; `highlight` gives objects an outline colour.
fn draw_scene(
    scene: &Scene,
    min_w: u32,
    below: u32,
    highlight: &dyn Fn(usize) -> Option<Rgb<u8>>,
) -> (RgbImage, View) {
    let floor = scene.floor_box();
    let (lo, hi) = (floor.min(), floor.max());
    // Scenes are at most scene_core::MAX_FLOOR_SIDE (50 m, 4,572 px) a side; a scene built
    // without the loader's checks is cut to MAX_SIDE pixels rather than allocating its size.
    let map_w = (((hi.x - lo.x + 2.0 * MARGIN) * SCALE).ceil() as u32).min(MAX_SIDE);
    let w = map_w.max(min_w);
    let pad = (w - map_w) as f32 / 2.0 / SCALE;
    let view = View {
        min_x: lo.x - MARGIN - pad,
        max_z: hi.z + MARGIN,
    };
    let h = (((hi.z - lo.z + 2.0 * MARGIN) * SCALE).ceil() as u32).min(MAX_SIDE) + below;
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
    // Highlighted objects on top, with a thick outline.
    for &i in &order {
        let Some(c) = highlight(i) else { continue };
        let b = scene.objects[i].best_box();
        let quad = convex_hull(b.corners().iter().map(|c| view.px(c.x, c.z)).collect());
        fill_polygon(&mut img, &quad, c, 0.3);
        for k in 0..quad.len() {
            thick_line(&mut img, quad[k], quad[(k + 1) % quad.len()], c, 3.0);
        }
    }
    draw_labels(&mut img, scene, &view, &order);
    (img, view)
}

/// Outline of the target instances.
const TARGET: Rgb<u8> = Rgb([215, 25, 30]);
/// Outline of the parents that paid partial rewards.
const PARENT: Rgb<u8> = Rgb([25, 95, 230]);
/// The start marker.
const START: Rgb<u8> = Rgb([0, 150, 60]);
/// Path colour at the start and at the end.
const PATH_FROM: Rgb<u8> = Rgb([30, 30, 30]);
const PATH_TO: Rgb<u8> = Rgb([255, 130, 0]);
/// The reward terms in the strip chart: name, colour.
const TERMS: [(&str, Rgb<u8>); 5] = [
    ("step_penalty", Rgb([110, 110, 110])),
    ("success", Rgb([0, 160, 70])),
    ("partial_target", Rgb([215, 25, 30])),
    ("partial_parents", Rgb([25, 95, 230])),
    ("shaping", Rgb([160, 60, 200])),
];
/// Height of the strip chart's plot area.
const CHART_H: u32 = 130;
/// Left margin of the chart (y labels).
const CHART_LEFT: f32 = 56.0;
/// Line height of 8×8 text.
const LINE: f32 = 12.0;

/// Draws episode `index` of an evaluation (`result`, which must hold a trajectory) on `scene`;
/// `source` names the result file in the caption.
pub(crate) fn draw_episode(
    scene: &Scene,
    result: &EpisodeResult,
    index: usize,
    source: &str,
) -> anyhow::Result<RgbImage> {
    let traj = result.trajectory.as_ref().with_context(|| {
        format!("episode {index} of {source} holds no trajectory (written by an older objnav eval: evaluate again)")
    })?;
    let target = result.target;
    let mut parents: Vec<usize> = traj
        .steps
        .iter()
        .filter(|s| s.partial_parents != 0.0)
        .flat_map(|s| s.objects.iter().map(|&o| usize::from(o)))
        .filter(|&o| o < scene.objects.len() && !target.contains(scene.objects[o].object_type))
        .collect();
    parents.sort_unstable();
    parents.dedup();
    let highlight = |i: usize| {
        if target.contains(scene.objects[i].object_type) {
            Some(TARGET)
        } else if parents.binary_search(&i).is_ok() {
            Some(PARENT)
        } else {
            None
        }
    };
    let spl = result.spl(PathMetric::Actions);
    let title = format!(
        "episode {index} of {source}: {} ({}), target {}",
        result.scene,
        result.room,
        target.name()
    );
    let stats = format!(
        "success: {}  length: {}  optimal: {}  SPL: {spl:.3}  reward: {:.3}  travelled: {:.2} m",
        if result.success { "yes" } else { "no" },
        result.length,
        result
            .optimal
            .map_or_else(|| "unreachable".to_owned(), |l| l.to_string()),
        result.reward,
        result.travelled_m,
    );
    let min_w = (8 * title.len().max(stats.len()).max(76) + 16) as u32;
    let below = (3.0 * LINE + 8.0) as u32 + CHART_H + (4.0 * LINE) as u32;
    let (mut img, view) = draw_scene(scene, min_w, below, &highlight);
    // Target instances also get a ring, so that small ones stand out.
    for o in scene
        .objects
        .iter()
        .filter(|o| target.contains(o.object_type))
    {
        let (cx, cy) = view.px(o.aabb.center.x, o.aabb.center.z);
        ring(&mut img, cx, cy, 11.0, TARGET);
    }
    draw_path(&mut img, &view, traj);
    let map_h = img.height() - below;
    let mut y = map_h as f32 + 4.0;
    // Map legend.
    let mut x = 4.0;
    for (name, c) in [
        ("start", START),
        ("target instances", TARGET),
        ("parents that paid", PARENT),
    ] {
        x = legend_entry(&mut img, x, y, name, c);
    }
    text(&mut img, x, y, "path:", Rgb([0, 0, 0]));
    x = legend_entry(&mut img, x + 48.0, y, "first step ->", PATH_FROM);
    legend_entry(&mut img, x - 8.0, y, "last (arrows: heading)", PATH_TO);
    y += LINE;
    // Term legend.
    x = 4.0;
    text(&mut img, x, y, "reward per step:", Rgb([0, 0, 0]));
    x += 8.0 * 17.0;
    for (name, c) in TERMS {
        x = legend_entry(&mut img, x, y, name, c);
    }
    y += LINE + 6.0;
    draw_chart(&mut img, y, traj);
    y += CHART_H as f32 + LINE + 8.0;
    text(&mut img, 4.0, y, &title, Rgb([0, 0, 0]));
    text(&mut img, 4.0, y + LINE, &stats, Rgb([0, 0, 0]));
    Ok(img)
}

/// A coloured square and a name at (x, y); returns where the next entry starts.
fn legend_entry(img: &mut RgbImage, x: f32, y: f32, name: &str, c: Rgb<u8>) -> f32 {
    fill_rect(img, x, y, x + 7.0, y + 7.0, c, 1.0);
    text(img, x + 11.0, y, name, Rgb([0, 0, 0]));
    x + 11.0 + 8.0 * name.len() as f32 + 14.0
}

fn lerp(a: Rgb<u8>, b: Rgb<u8>, t: f32) -> Rgb<u8> {
    Rgb(std::array::from_fn(|k| {
        (f32::from(a.0[k]) * (1.0 - t) + f32::from(b.0[k]) * t).round() as u8
    }))
}

/// The path as a polyline from dark (start) to orange (end), a heading arrow at every state,
/// the start ringed.
fn draw_path(img: &mut RgbImage, view: &View, traj: &Trajectory) {
    let states: Vec<AgentState> = std::iter::once(traj.start)
        .chain(traj.steps.iter().map(|s| s.state))
        .collect();
    let n = (states.len() - 1).max(1) as f32;
    let at = |s: &AgentState| view.px(s.x as f32 * traj.grid_m, s.z as f32 * traj.grid_m);
    for (k, w) in states.windows(2).enumerate() {
        if (w[0].x, w[0].z) != (w[1].x, w[1].z) {
            let c = lerp(PATH_FROM, PATH_TO, (k as f32 + 0.5) / n);
            thick_line(img, at(&w[0]), at(&w[1]), c, 3.0);
        }
    }
    let mut drawn: Vec<(i32, i32, u32)> = Vec::new();
    for (k, s) in states.iter().enumerate().rev() {
        let key = (s.x, s.z, s.rotation.degrees());
        if drawn.contains(&key) {
            continue;
        }
        drawn.push(key);
        let (cx, cy) = at(s);
        let yaw = (s.rotation.degrees() as f32).to_radians();
        let (dx, dy) = (yaw.sin(), -yaw.cos());
        let tip = (cx + dx * 14.0, cy + dy * 14.0);
        let base = (cx + dx * 6.0, cy + dy * 6.0);
        let left = (base.0 - dy * 4.0, base.1 + dx * 4.0);
        let right = (base.0 + dy * 4.0, base.1 - dx * 4.0);
        let c = lerp(PATH_FROM, PATH_TO, k as f32 / n);
        line(img, (cx, cy), base, c);
        fill_polygon(img, &[tip, left, right], c, 1.0);
    }
    let (sx, sy) = at(&traj.start);
    ring(img, sx, sy, 8.0, START);
    text(img, sx - 12.0, sy - 20.0, "start", START);
    if let Some(last) = traj.steps.last() {
        let (ex, ey) = at(&last.state);
        let c = if last.action == Action::Done && last.success > 0.0 {
            START
        } else {
            TARGET
        };
        fill_rect(img, ex - 3.0, ey - 3.0, ex + 3.0, ey + 3.0, c, 1.0);
    }
}

/// A ring of radius `r`, 2 px wide.
fn ring(img: &mut RgbImage, cx: f32, cy: f32, r: f32, c: Rgb<u8>) {
    for y in clamp_span(cy - r - 2.0, cy + r + 2.0, img.height()) {
        for x in clamp_span(cx - r - 2.0, cx + r + 2.0, img.width()) {
            let d = ((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)).sqrt();
            if (d - r).abs() <= 1.2 {
                blend(img, x, y, c, 1.0);
            }
        }
    }
}

/// Signed log scale: 0 at 0, ±1 at ±0.01, ±2 at ±0.1, … (step penalties and success rewards
/// on one axis).
fn symlog(v: f32) -> f32 {
    v.signum() * (1.0 + v.abs() / 0.01).log10()
}

/// The reward terms per step as grouped bars on a signed log axis, from row `top`.
fn draw_chart(img: &mut RgbImage, top: f32, traj: &Trajectory) {
    let grey = Rgb([200, 200, 200]);
    let (left, right) = (CHART_LEFT, img.width() as f32 - 12.0);
    let bottom = top + CHART_H as f32;
    let values: Vec<[f32; 5]> = traj
        .steps
        .iter()
        .map(|s| {
            [
                s.step_penalty,
                s.success,
                s.partial_target,
                s.partial_parents,
                s.shaping,
            ]
        })
        .collect();
    let used: Vec<usize> = (0..5)
        .filter(|&t| values.iter().any(|v| v[t] != 0.0))
        .collect();
    let (mut lo, mut hi) = (symlog(-0.01), symlog(0.01));
    for v in values.iter().flatten() {
        lo = lo.min(symlog(*v));
        hi = hi.max(symlog(*v));
    }
    let y_of = |f: f32| bottom - (f - lo) / (hi - lo) * CHART_H as f32;
    // Ticks and grid lines (labels that would overlap the previous one are left out).
    let mut labelled: Vec<f32> = Vec::new();
    for tick in [0.0f32, -0.01, 0.01, -0.1, 0.1, -1.0, 1.0, -10.0, 10.0] {
        let f = symlog(tick);
        if f < lo - 1e-6 || f > hi + 1e-6 {
            continue;
        }
        let y = y_of(f);
        let c = if tick == 0.0 { Rgb([0, 0, 0]) } else { grey };
        line(img, (left, y), (right, y), c);
        if labelled.iter().any(|l| (l - y).abs() < 12.0) {
            continue;
        }
        labelled.push(y);
        let label = format!("{tick}");
        text(
            img,
            left - 4.0 - 8.0 * label.len() as f32,
            y - 4.0,
            &label,
            Rgb([0, 0, 0]),
        );
    }
    line(img, (left, top), (left, bottom), Rgb([0, 0, 0]));
    let n = values.len().max(1);
    let slot = (right - left) / n as f32;
    let bar = (slot * 0.8 / used.len().max(1) as f32).max(1.0);
    let zero = y_of(0.0);
    for (k, v) in values.iter().enumerate() {
        let x0 = left + slot * k as f32 + slot * 0.1;
        for (j, &t) in used.iter().enumerate() {
            if v[t] == 0.0 {
                continue;
            }
            let x = x0 + bar * j as f32;
            fill_rect(
                img,
                x,
                zero,
                x + bar - 1.0,
                y_of(symlog(v[t])),
                TERMS[t].1,
                1.0,
            );
        }
    }
    // Step numbers under the axis, spaced so they do not collide.
    let every = [1usize, 2, 5, 10, 20, 25, 50, 100, 200, 500]
        .into_iter()
        .find(|e| slot * *e as f32 >= 32.0)
        .unwrap_or(1000);
    for k in (1..=n).filter(|k| *k == 1 || k % every == 0) {
        let label = k.to_string();
        let cx = left + slot * (k as f32 - 0.5);
        text(
            img,
            cx - 4.0 * label.len() as f32,
            bottom + 3.0,
            &label,
            Rgb([0, 0, 0]),
        );
    }
    text(img, 4.0, bottom + 3.0, "step", Rgb([0, 0, 0]));
}

/// A line `w` pixels wide.
fn thick_line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), c: Rgb<u8>, w: f32) {
    let Some((a, b)) = clip(img, a, b, w + 1.0) else {
        return;
    };
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    let r = w / 2.0;
    for k in 0..=n {
        let t = k as f32 / n as f32;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        fill_rect(
            img,
            x - r + 0.5,
            y - r + 0.5,
            x + r - 0.5,
            y + r - 0.5,
            c,
            1.0,
        );
    }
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

/// The pixel range `lo..=hi` cut to `0..size`: drawing never loops over pixels off the
/// image, however large a shape is (an `as` cast saturates, and NaN becomes 0).
fn clamp_span(lo: f32, hi: f32, size: u32) -> std::ops::RangeInclusive<i64> {
    let last = i64::from(size) - 1;
    (lo as i64).max(0)..=(hi as i64).min(last)
}

fn fill_rect(img: &mut RgbImage, x0: f32, y0: f32, x1: f32, y1: f32, c: Rgb<u8>, alpha: f32) {
    let ys = clamp_span(y0.min(y1).round(), y0.max(y1).round(), img.height());
    let xs = clamp_span(x0.min(x1).round(), x0.max(x1).round(), img.width());
    for y in ys {
        for x in xs.clone() {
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
    for y in clamp_span(y0.floor(), y1.ceil(), img.height()) {
        for x in clamp_span(x0.floor(), x1.ceil(), img.width()) {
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

/// The part of the segment a–b within `margin` pixels of the image (Liang–Barsky), or `None`
/// when it misses the image: a line's steps are bounded by the image, not by its length.
fn clip(
    img: &RgbImage,
    a: (f32, f32),
    b: (f32, f32),
    margin: f32,
) -> Option<((f32, f32), (f32, f32))> {
    // In f64: an end 10¹² px away leaves f32 no precision for the pixels that matter.
    let m = f64::from(margin);
    let (ax, ay) = (f64::from(a.0), f64::from(a.1));
    let (dx, dy) = (f64::from(b.0) - ax, f64::from(b.1) - ay);
    let (hi_x, hi_y) = (f64::from(img.width()) + m, f64::from(img.height()) + m);
    let (mut t0, mut t1) = (0f64, 1f64);
    for (p, q) in [
        (-dx, ax + m),
        (dx, hi_x - ax),
        (-dy, ay + m),
        (dy, hi_y - ay),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if !(t0 <= t1 && t0.is_finite() && t1.is_finite()) {
        return None;
    }
    // An end inside the image stays exactly as given, so unclipped lines draw as before.
    let at = |t: f64| ((ax + dx * t) as f32, (ay + dy * t) as f32);
    Some((
        if t0 > 0.0 { at(t0) } else { a },
        if t1 < 1.0 { at(t1) } else { b },
    ))
}

fn line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), c: Rgb<u8>) {
    let Some((a, b)) = clip(img, a, b, 1.0) else {
        return;
    };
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

    /// Shapes far larger than the image (a scene 10⁴ m wide) draw in time bounded by the
    /// image: the loops are cut to it.
    #[test]
    fn huge_shapes_are_cut_to_the_image() {
        let mut img = RgbImage::from_pixel(20, 10, Rgb([0, 0, 0]));
        fill_rect(&mut img, -1e12, -1e12, 1e12, 1e12, Rgb([9, 9, 9]), 1.0);
        assert!(img.pixels().all(|p| p.0 == [9, 9, 9]));
        let huge = [(-1e12, -1e12), (1e12, -1e12), (1e12, 1e12), (-1e12, 1e12)];
        fill_polygon(&mut img, &huge, Rgb([1, 2, 3]), 1.0);
        assert!(img.pixels().all(|p| p.0 == [1, 2, 3]));
        ring(&mut img, 5.0, 5.0, 1e12, Rgb([4, 4, 4]));
        line(&mut img, (-1e12, 5.0), (1e12, 5.0), Rgb([7, 7, 7]));
        assert_eq!(img.get_pixel(0, 5).0, [7, 7, 7]);
        assert_eq!(img.get_pixel(19, 5).0, [7, 7, 7]);
        thick_line(&mut img, (10.0, -1e12), (10.0, 1e12), Rgb([8, 8, 8]), 3.0);
        assert_eq!(img.get_pixel(10, 0).0, [8, 8, 8]);
        line(&mut img, (-50.0, -50.0), (-40.0, -30.0), Rgb([6, 6, 6]));
        assert!(clip(&img, (-50.0, -50.0), (-40.0, -30.0), 1.0).is_none());
        assert_eq!(
            clip(&img, (1.5, 2.5), (3.5, 4.5), 1.0),
            Some(((1.5, 2.5), (3.5, 4.5)))
        );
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

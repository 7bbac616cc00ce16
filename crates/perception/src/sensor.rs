//! From a pose to an observation: render, detect, judge visibility, build the feature map
//! and the object context.

use nalgebra::Point3;
use rand::{Rng, RngExt};
use scene_core::{ObjectType, Pose, Scene};

use self::tables::{Channels, Tables};
use crate::noise::{apply_depth_noise, frame_rng, standard_normal};
use crate::observation::{CELLS, CONTEXT_COLS, Detection, GRID, Observation};
use crate::render::{BoxScene, FLOOR, Frame, is_object};
use crate::vocab::Vocabulary;
use crate::{Camera, PerceptionConfig, Result, VisibilityRule};

/// The object a pixel of instance id `id` counts for when objects are measured: itself, the
/// floor object's index `floor` for floor pixels, nothing for walls, ceiling and misses.
#[inline]
fn measured_id(id: u16, floor: u16) -> Option<u16> {
    if is_object(id) {
        Some(id)
    } else if id == FLOOR {
        Some(floor)
    } else {
        None
    }
}

mod tables;

/// Everything needed to observe one scene from any pose; immutable and shareable between
/// threads (each thread brings its own [`Scratch`]).
#[derive(Debug, Clone)]
pub struct Sensor {
    box_scene: BoxScene,
    cfg: PerceptionConfig,
    types: Vec<ObjectType>,
    centers: Vec<Point3<f32>>,
    boxes: Vec<scene_core::Obb>,
    /// Object index → feature channel (`nodes` = "other").
    channel: Vec<u16>,
    /// Object index → vocabulary node (`u16::MAX` for none).
    node: Vec<u16>,
    nodes: usize,
}

/// Reusable per-thread buffers of a [`Sensor`].
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    /// The last rendered frame (after depth noise).
    pub frame: Frame,
    objects: Objects,
    tables: Tables,
}

/// Per-object accumulators of one frame, and the objects in frame.
#[derive(Debug, Clone, Default)]
struct Objects {
    acc: Vec<Acc>,
    touched: Vec<u16>,
}

#[derive(Debug, Clone, Copy)]
struct Acc {
    pixels: u32,
    valid: u32,
    x0: u16,
    y0: u16,
    x1: u16,
    y1: u16,
    depth: f32,
    hd2: f32,
}

const EMPTY: Acc = Acc {
    pixels: 0,
    valid: 0,
    x0: u16::MAX,
    y0: u16::MAX,
    x1: 0,
    y1: 0,
    depth: 0.0,
    hd2: f32::INFINITY,
};

/// An owned observation (what [`Sensor::observe`] fills); [`ObservationBuf::view`] borrows it
/// as an [`Observation`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObservationBuf {
    /// See [`Observation::semantic`].
    pub semantic: Vec<u8>,
    /// See [`Observation::cell_depth`].
    pub cell_depth: Vec<f32>,
    /// See [`Observation::context`].
    pub context: Vec<f32>,
    /// See [`Observation::detections`].
    pub detections: Vec<Detection>,
    /// See [`Observation::visible`].
    pub visible: Vec<u16>,
}

impl ObservationBuf {
    /// The borrowed view.
    pub fn view(&self) -> Observation<'_> {
        Observation {
            semantic: &self.semantic,
            cell_depth: &self.cell_depth,
            context: &self.context,
            detections: &self.detections,
            visible: &self.visible,
        }
    }
}

impl Sensor {
    /// A sensor for `scene` with vocabulary `vocab` under `cfg`.
    ///
    /// # Errors
    /// [`crate::Error::Config`] or [`crate::Error::SceneCore`] for invalid settings,
    /// [`crate::Error::Scene`] for a scene with too many objects.
    pub fn new(scene: &Scene, vocab: &Vocabulary, cfg: &PerceptionConfig) -> Result<Self> {
        cfg.validate()?;
        let box_scene = BoxScene::new(scene, cfg.min_ceiling)?;
        let nodes = vocab.len();
        let node: Vec<u16> = scene
            .objects
            .iter()
            .map(|o| vocab.node_of(o.object_type).map_or(u16::MAX, |n| n as u16))
            .collect();
        let channel = node
            .iter()
            .map(|n| if *n == u16::MAX { nodes as u16 } else { *n })
            .collect();
        Ok(Sensor {
            box_scene,
            cfg: cfg.clone(),
            types: scene.objects.iter().map(|o| o.object_type).collect(),
            centers: scene.objects.iter().map(|o| o.best_box().center).collect(),
            boxes: scene.objects.iter().map(|o| o.best_box()).collect(),
            channel,
            node,
            nodes,
        })
    }

    /// The scene's boxes and room shell, prepared for ray casting.
    pub fn box_scene(&self) -> &BoxScene {
        &self.box_scene
    }

    /// The settings.
    pub fn config(&self) -> &PerceptionConfig {
        &self.cfg
    }

    /// Number of vocabulary nodes.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// The camera of `pose` under the sensor's settings.
    pub fn camera(&self, pose: &Pose) -> Camera {
        Camera::new(
            pose,
            self.cfg.fov_deg,
            self.cfg.resolution,
            self.cfg.resolution,
        )
    }

    /// Renders the noiseless depth and instance frame of `pose`.
    pub fn render(&self, pose: &Pose, frame: &mut Frame) {
        self.box_scene.render(&self.camera(pose), frame);
    }

    /// Renders `poses` in parallel (rayon, one [`Frame`] per worker) and calls `f` with each
    /// pose's index and noiseless frame, in no particular order.
    pub fn render_par<F>(&self, poses: &[Pose], f: F)
    where
        F: Fn(usize, &Frame) + Sync + Send,
    {
        use rayon::prelude::*;
        poses
            .par_iter()
            .enumerate()
            .for_each_init(Frame::default, |frame, (i, p)| {
                self.render(p, frame);
                f(i, frame);
            });
    }

    /// Observes the scene from `pose`: renders into `scratch.frame`, then fills `out`.
    /// `stream` selects the noise generator of this frame (e.g. the state id); it is unused
    /// when noise is off.
    pub fn observe(
        &self,
        pose: &Pose,
        stream: u64,
        scratch: &mut Scratch,
        out: &mut ObservationBuf,
    ) {
        let cam = self.camera(pose);
        self.box_scene.render(&cam, &mut scratch.frame);
        let mut rng = self
            .cfg
            .noise
            .is_on()
            .then(|| frame_rng(self.cfg.noise.seed, stream));
        self.analyse(&cam, scratch, out, rng.as_mut());
    }

    /// Detections, visibility, features and context of the frame in `scratch.frame` (rendered
    /// from `cam`); applies depth noise to that frame first when configured.
    fn analyse(
        &self,
        cam: &Camera,
        scratch: &mut Scratch,
        out: &mut ObservationBuf,
        mut rng: Option<&mut rand_chacha::ChaCha8Rng>,
    ) {
        let Scratch {
            frame,
            objects,
            tables,
        } = scratch;
        let floor = self.box_scene.floor_object() as u16;
        let channels = Channels {
            channel: &self.channel,
            other: self.nodes as u16,
            floor,
        };
        if self.cfg.visibility_rule == VisibilityRule::ObjectExtent {
            self.measure_runs(frame, floor, objects);
        } else {
            // Clean horizontal distances need clean depth: compute them before noise.
            self.measure_objects(cam, frame, floor, objects);
        }
        if let Some(r) = rng.as_deref_mut() {
            apply_depth_noise(&self.cfg.noise, frame.depth_mut(), r);
        }
        if self.cfg.noise.detector_on() {
            // Jittered and spurious boxes can be anywhere: keep the whole table.
            tables.sum_full(frame, &channels, &mut objects.acc);
        } else {
            let clean = !self.cfg.noise.depth_on();
            tables.sum_boxes(
                (frame, clean),
                &channels,
                &mut objects.acc,
                &objects.touched,
            );
        }
        self.feature_map(frame, tables, out);
        self.detect(cam, floor, objects, tables, out);
        if let Some(r) = rng
            && self.cfg.noise.detector_on()
        {
            self.detector_noise(cam, r, tables, out);
        }
        self.context(cam, out);
    }

    /// Per object in frame (the floor's pixels counted as the floor object's): pixel count and
    /// pixel box, a run of equal ids at a time (what the object-extent rule needs).
    fn measure_runs(&self, frame: &Frame, floor: u16, objects: &mut Objects) {
        let Objects { acc, touched } = objects;
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        acc.clear();
        acc.resize(self.types.len(), EMPTY);
        touched.clear();
        for (y, row) in frame.instance().chunks_exact(w).take(h).enumerate() {
            let mut x = 0;
            while x < w {
                let id = row[x];
                let start = x;
                x = tables::run_end(row, x, w);
                let Some(obj) = measured_id(id, floor) else {
                    continue;
                };
                let a = &mut acc[usize::from(obj)];
                if a.pixels == 0 {
                    touched.push(obj);
                }
                a.pixels += (x - start) as u32;
                a.x0 = a.x0.min(start as u16);
                a.x1 = a.x1.max(x as u16);
                a.y0 = a.y0.min(y as u16);
                a.y1 = a.y1.max(y as u16 + 1);
            }
        }
    }

    /// Per object in frame (the floor's pixels counted as the floor object's): pixel count,
    /// pixel box and the smallest horizontal distance of a seen point, from the clean depth.
    fn measure_objects(&self, cam: &Camera, frame: &Frame, floor: u16, objects: &mut Objects) {
        let Objects { acc, touched } = objects;
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        acc.clear();
        acc.resize(self.types.len(), EMPTY);
        touched.clear();
        let depth = frame.depth();
        let inst = frame.instance();
        for y in 0..h {
            let v = cam.v_of(y as f32);
            let row = y * w;
            for x in 0..w {
                let id = inst[row + x];
                let Some(obj) = measured_id(id, floor) else {
                    continue;
                };
                let a = &mut acc[usize::from(obj)];
                if a.pixels == 0 {
                    touched.push(obj);
                }
                a.pixels += 1;
                a.x0 = a.x0.min(x as u16);
                a.x1 = a.x1.max(x as u16 + 1);
                a.y0 = a.y0.min(y as u16);
                a.y1 = a.y1.max(y as u16 + 1);
                let t = depth[row + x];
                let d = cam.dir_uv(cam.u_of(x as f32), v);
                let (dx, dz) = (t * d.x, t * d.z);
                a.hd2 = a.hd2.min(dx * dx + dz * dz);
            }
        }
    }

    /// The feature map: per cell, each channel's fraction of the pixels and the mean depth.
    fn feature_map(&self, frame: &Frame, tables: &Tables, out: &mut ObservationBuf) {
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        let channels = self.nodes + 1;
        out.semantic.clear();
        out.semantic.resize(channels * CELLS, 0);
        out.cell_depth.clear();
        out.cell_depth.resize(CELLS, 0.0);
        for cell in 0..CELLS {
            let (cy, cx) = (cell / GRID, cell % GRID);
            let rows = (cy + 1) * h / GRID - cy * h / GRID;
            let cols = (cx + 1) * w / GRID - cx * w / GRID;
            let total = (rows * cols) as f32;
            for c in 0..channels {
                let k = tables.counts[c * CELLS + cell];
                if k > 0 {
                    out.semantic[c * CELLS + cell] = (k as f32 / total * 255.0).round() as u8;
                }
            }
            if tables.cell_valid[cell] > 0 {
                out.cell_depth[cell] = tables.cell_sum[cell] / tables.cell_valid[cell] as f32;
            }
        }
    }

    /// One detection per object in frame, in object order, and the visible ones under the
    /// visibility rule.
    fn detect(
        &self,
        cam: &Camera,
        floor: u16,
        objects: &mut Objects,
        tables: &Tables,
        out: &mut ObservationBuf,
    ) {
        let Objects { acc, touched } = objects;
        touched.sort_unstable();
        out.detections.clear();
        out.visible.clear();
        let vis2 = self.cfg.visibility_distance * self.cfg.visibility_distance;
        for &o in touched.iter() {
            let a = &acc[usize::from(o)];
            let bbox = [a.x0, a.y0, a.x1, a.y1];
            let hd2 = match self.cfg.visibility_rule {
                VisibilityRule::SeenPoint => a.hd2,
                VisibilityRule::ObjectExtent => {
                    if o == floor {
                        0.0
                    } else {
                        axis_distance2(&self.boxes[usize::from(o)], &cam.eye)
                    }
                }
            };
            let visible = hd2 <= vis2;
            if visible {
                out.visible.push(o);
            }
            out.detections.push(Detection {
                object: o,
                object_type: self.types[usize::from(o)],
                visible,
                spurious: false,
                bbox,
                pixels: a.pixels,
                box_depth: tables.box_mean(bbox),
                object_depth: if a.valid > 0 {
                    a.depth / a.valid as f32
                } else {
                    0.0
                },
                distance: (self.centers[usize::from(o)] - cam.eye).norm(),
                horizontal_distance: hd2.sqrt(),
            });
        }
    }

    fn detector_noise(
        &self,
        cam: &Camera,
        rng: &mut impl Rng,
        tables: &Tables,
        out: &mut ObservationBuf,
    ) {
        let n = &self.cfg.noise;
        let (w, h) = (cam.width as f32, cam.height as f32);
        if n.miss_rate > 0.0 {
            out.detections
                .retain(|_| rng.random::<f32>() >= n.miss_rate);
        }
        if n.box_jitter > 0.0 {
            for d in &mut out.detections {
                let [x0, y0, x1, y1] = d.bbox.map(f32::from);
                let (bw, bh) = (x1 - x0, y1 - y0);
                let mut j = |v: f32, side: f32, lim: f32| {
                    (v + n.box_jitter * side * standard_normal(rng))
                        .round()
                        .clamp(0.0, lim)
                };
                let nx0 = j(x0, bw, w - 1.0);
                let ny0 = j(y0, bh, h - 1.0);
                let nx1 = j(x1, bw, w).max(nx0 + 1.0);
                let ny1 = j(y1, bh, h).max(ny0 + 1.0);
                d.bbox = [nx0 as u16, ny0 as u16, nx1 as u16, ny1 as u16];
                d.box_depth = tables.box_mean(d.bbox);
            }
        }
        if n.false_positive_rate > 0.0 && rng.random::<f32>() < n.false_positive_rate {
            let n_obj = self.types.len() as u16;
            let o = rng.random_range(0..n_obj);
            if o as usize != self.box_scene.floor_object()
                && out.detections.iter().all(|d| d.object != o)
            {
                let bw = rng.random_range(2..=(cam.width / 3).max(2)) as u16;
                let bh = rng.random_range(2..=(cam.height / 3).max(2)) as u16;
                let x0 = rng.random_range(0..=(cam.width as u16 - bw));
                let y0 = rng.random_range(0..=(cam.height as u16 - bh));
                let bbox = [x0, y0, x0 + bw, y0 + bh];
                let depth = tables.box_mean(bbox);
                let det = Detection {
                    object: o,
                    object_type: self.types[usize::from(o)],
                    visible: false,
                    spurious: true,
                    bbox,
                    pixels: 0,
                    box_depth: depth,
                    object_depth: depth,
                    distance: (self.centers[usize::from(o)] - cam.eye).norm(),
                    horizontal_distance: f32::INFINITY,
                };
                let at = out.detections.partition_point(|d| d.object < o);
                out.detections.insert(at, det);
            }
        }
    }

    /// MJOLNIR's object context from the detections.
    fn context(&self, cam: &Camera, out: &mut ObservationBuf) {
        let n = self.nodes;
        out.context.clear();
        out.context.resize(n * CONTEXT_COLS, 0.0);
        // Per node: count of boxes, sum of x1+x2, sum of y1+y2, union extents.
        let (w, h) = (cam.width as f32, cam.height as f32);
        let mut any = false;
        for d in &out.detections {
            let node = self.node[usize::from(d.object)];
            if node == u16::MAX {
                continue;
            }
            any = true;
            let c = &mut out.context[usize::from(node) * CONTEXT_COLS..][..CONTEXT_COLS];
            let [x0, y0, x1, y1] = d.bbox.map(f32::from);
            // While accumulating: c[0] box count, c[1] sum of x1 + x2, c[2] of y1 + y2.
            c[0] += 1.0;
            c[1] += x0 + x1;
            c[2] += y0 + y1;
        }
        if !any {
            return;
        }
        // Union rectangles per node.
        for node in 0..n {
            let c = &mut out.context[node * CONTEXT_COLS..][..CONTEXT_COLS];
            let k = c[0];
            if k == 0.0 {
                continue;
            }
            let (mut ux0, mut uy0, mut ux1, mut uy1) = (u16::MAX, u16::MAX, 0u16, 0u16);
            for d in &out.detections {
                if usize::from(self.node[usize::from(d.object)]) == node {
                    ux0 = ux0.min(d.bbox[0]);
                    uy0 = uy0.min(d.bbox[1]);
                    ux1 = ux1.max(d.bbox[2]);
                    uy1 = uy1.max(d.bbox[3]);
                }
            }
            c[0] = 1.0;
            c[1] = c[1] / (2.0 * k) / w;
            c[2] = c[2] / (2.0 * k) / h;
            c[3] = f32::from(ux1 - ux0) * f32::from(uy1 - uy0) / (w * h);
        }
    }
}

/// Squared horizontal distance from the vertical line through `eye` to the box (0 when the
/// line passes through it). Exact for boxes turned about the vertical only.
fn axis_distance2(b: &scene_core::Obb, eye: &Point3<f32>) -> f32 {
    let p = Point3::new(eye.x, b.center.y, eye.z);
    let local = b.rotation.inverse() * (p - b.center);
    let clamped = local.zip_map(&b.half_extents, |v, h| v.clamp(-h, h));
    let q = b.center + b.rotation * clamped;
    (q.x - p.x).powi(2) + (q.z - p.z).powi(2)
}

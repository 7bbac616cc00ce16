//! Prepared scenes: every state of a scene rendered once, stored compactly, looked up in O(1).
//!
//! # In memory
//!
//! Per state, flat arrays indexed by [`StateId`]: the dense `u8` semantic map (`(N+1)·49`
//! bytes), the cell depths (49 `f32`), the object context (`N·4` `f32`), and CSR ranges into
//! the detections and the visible-object ids. [`PreparedScene::observation`] only slices them.
//! Per object, the states from which it is visible (CSR), for goal sets and BFS.
//!
//! # File format (version [`FORMAT_VERSION`], little-endian)
//!
//! ```text
//! magic        8 bytes  "OBJNAVPS"
//! version      u32
//! scene_fp     u64      FNV-1a of the scene's JSON form (objects, boxes, grid)
//! config_fp    u64      PerceptionConfig::fingerprint
//! vocab_fp     u64      Vocabulary::fingerprint
//! payload_len  u64
//! crc          u32      crc32 (IEEE) of the header from `version` to `payload_len`, then of
//!                       the payload (so damaged fingerprints read as corruption, not as stale)
//! payload:
//!   scene name           u32 length + UTF-8
//!   config               u32 length + JSON (PerceptionConfig)
//!   nodes, objects       u32, u32
//!   objects              per object: type index u8, id (u32 length + UTF-8)
//!   grid                 step f32, point count u32, points (i32 x, i32 z)
//!   states               u32 (must equal points · 8 · horizons)
//!   per state:
//!     semantic           u16 count, then (u16 index into [N+1][7][7], u8 value)
//!     cell depth         49 × f32
//!     context            u16 count, then (u16 node, 4 × f32)
//!     detections         u16 count, then per detection: object u16, flags u8
//!                        (1 visible, 2 spurious), bbox 4 × u16, pixels u32,
//!                        box_depth, object_depth, distance, horizontal_distance (f32)
//!     visible            u16 count, then u16 object ids
//! ```
//!
//! The state graph is rebuilt from the stored grid and the config's [`scene_core::NavConfig`]
//! (deterministic). A file is rejected ([`Error::Prepared`]) when its magic, version, length
//! or checksum is wrong, when it does not parse exactly, or, in [`PreparedScene::read_checked`]
//! and [`PreparedScene::load_or_build`], when any of the three fingerprints differs from the
//! scene, settings and vocabulary at hand; `load_or_build` then rebuilds and rewrites it.

use std::path::{Path, PathBuf};

use indicatif::ProgressBar;
use rayon::prelude::*;
use scene_core::{Grid, GridPoint, ObjectType, Scene, StateGraph, StateId};

use crate::hash::Fnv;
use crate::observation::{CELLS, CONTEXT_COLS, Detection, Observation};
use crate::sensor::{ObservationBuf, Scratch, Sensor};
use crate::vocab::Vocabulary;
use crate::{Error, PerceptionConfig, Result};

/// Version of the prepared-scene file format (2: the checksum also covers the header).
pub const FORMAT_VERSION: u32 = 2;

/// The most vocabulary nodes a prepared scene can hold: the file indexes the `[N+1][7][7]`
/// semantic map with 16 bits.
pub const MAX_NODES: usize = (u16::MAX as usize + 1) / CELLS - 1;

const MAGIC: &[u8; 8] = b"OBJNAVPS";
const HEADER_LEN: usize = 8 + 4 + 8 + 8 + 8 + 8 + 4;

/// A scene with every state observed once.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedScene {
    scene: String,
    config: PerceptionConfig,
    nodes: usize,
    graph: StateGraph,
    object_types: Vec<ObjectType>,
    object_ids: Vec<String>,
    semantic: Vec<u8>,
    cell_depth: Vec<f32>,
    context: Vec<f32>,
    det_start: Vec<u32>,
    detections: Vec<Detection>,
    vis_start: Vec<u32>,
    visible: Vec<u16>,
    obj_start: Vec<u32>,
    obj_states: Vec<u32>,
    fingerprints: Fingerprints,
}

/// The three fingerprints a prepared scene is tied to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fingerprints {
    /// Of the scene data ([`scene_fingerprint`]).
    pub scene: u64,
    /// Of the settings ([`PerceptionConfig::fingerprint`]).
    pub config: u64,
    /// Of the vocabulary ([`Vocabulary::fingerprint`]).
    pub vocab: u64,
}

impl Fingerprints {
    /// The fingerprints of a scene, settings and vocabulary.
    pub fn of(scene: &Scene, vocab: &Vocabulary, cfg: &PerceptionConfig) -> Self {
        Fingerprints {
            scene: scene_fingerprint(scene),
            config: cfg.fingerprint(),
            vocab: vocab.fingerprint(),
        }
    }
}

/// FNV-1a of the scene's JSON form: changes when any object, box or grid point changes.
///
/// # Panics
/// Never: a scene is plain data, which always serialises (serde_json writes NaN as `null`).
pub fn scene_fingerprint(scene: &Scene) -> u64 {
    let json = serde_json::to_vec(scene).expect("a scene serialises");
    let mut h = Fnv::new();
    h.write(&json);
    h.finish()
}

/// How [`PreparedScene::load_or_build`] got its result.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Provenance {
    /// Read from a valid, current file.
    Loaded,
    /// Built, because the file was missing.
    BuiltMissing,
    /// Built, because the file was rejected (the reason is kept).
    Rebuilt(String),
}

impl PreparedScene {
    /// Observes every state of `scene` (in parallel with rayon).
    ///
    /// # Errors
    /// As [`Sensor::new`], [`Error::SceneCore`] when the state graph cannot be built, and
    /// [`Error::Config`] for a vocabulary of more than [`MAX_NODES`] nodes.
    pub fn build(scene: &Scene, vocab: &Vocabulary, cfg: &PerceptionConfig) -> Result<Self> {
        Self::build_with_progress(scene, vocab, cfg, None)
    }

    /// As [`PreparedScene::build`], advancing `progress` by one per state.
    ///
    /// # Errors
    /// As [`PreparedScene::build`].
    pub fn build_with_progress(
        scene: &Scene,
        vocab: &Vocabulary,
        cfg: &PerceptionConfig,
        progress: Option<&ProgressBar>,
    ) -> Result<Self> {
        if vocab.len() > MAX_NODES {
            return Err(Error::Config(format!(
                "a vocabulary of {} nodes is too large for prepared scenes (at most {MAX_NODES}: \
                 the file indexes the [N+1][7][7] map with 16 bits)",
                vocab.len()
            )));
        }
        let sensor = Sensor::new(scene, vocab, cfg)?;
        let graph = scene.state_graph(&cfg.nav)?;
        let n = graph.len();
        let chunk = 64;
        let bufs: Vec<Vec<ObservationBuf>> = (0..n.div_ceil(chunk))
            .into_par_iter()
            .map_init(Scratch::default, |scratch, c| {
                let range = c * chunk..((c + 1) * chunk).min(n);
                let len = range.len();
                let out: Vec<ObservationBuf> = range
                    .map(|i| {
                        let id = StateId(i as u32);
                        let pose = cfg.nav.pose(&graph.state(id));
                        let mut o = ObservationBuf::default();
                        sensor.observe(&pose, i as u64, scratch, &mut o);
                        o
                    })
                    .collect();
                if let Some(p) = progress {
                    p.inc(len as u64);
                }
                out
            })
            .collect();
        let mut b = Builder::new(scene, vocab.len(), cfg, graph);
        for o in bufs.iter().flatten() {
            b.push(o);
        }
        Ok(b.finish(Fingerprints::of(scene, vocab, cfg)))
    }

    /// The file name of a prepared scene: `{scene}-{resolution}px-{config fingerprint}.prep`.
    pub fn file_name(scene: &str, cfg: &PerceptionConfig) -> String {
        format!(
            "{scene}-{}px-{:016x}.prep",
            cfg.resolution,
            cfg.fingerprint()
        )
    }

    /// Loads `dir/`[`file_name`](Self::file_name) if it is valid and current, else builds the
    /// scene and (re)writes the file (creating `dir`).
    ///
    /// # Errors
    /// As [`PreparedScene::build`], and [`Error::Io`] when the file cannot be written.
    pub fn load_or_build(
        dir: &Path,
        scene: &Scene,
        vocab: &Vocabulary,
        cfg: &PerceptionConfig,
        progress: Option<&ProgressBar>,
    ) -> Result<(Self, Provenance)> {
        let path = dir.join(Self::file_name(&scene.name, cfg));
        let provenance = if path.exists() {
            match Self::read_checked(&path, scene, vocab, cfg) {
                Ok(p) => {
                    if let Some(pb) = progress {
                        pb.inc(p.len() as u64);
                    }
                    return Ok((p, Provenance::Loaded));
                }
                Err(e) => Provenance::Rebuilt(e.to_string()),
            }
        } else {
            Provenance::BuiltMissing
        };
        let p = Self::build_with_progress(scene, vocab, cfg, progress)?;
        std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.to_owned(),
            source,
        })?;
        p.write(&path)?;
        Ok((p, provenance))
    }

    /// Writes the scene to `path` (through a temporary file renamed into place).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be written.
    pub fn write(&self, path: &Path) -> Result<()> {
        let bytes = self.to_bytes();
        let tmp = PathBuf::from(format!("{}.tmp{}", path.display(), std::process::id()));
        let io = |source| Error::Io {
            path: path.to_owned(),
            source,
        };
        std::fs::write(&tmp, &bytes).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Reads a file, checking its magic, version, length and checksum (not its fingerprints).
    ///
    /// # Errors
    /// [`Error::Io`] when it cannot be read, [`Error::Prepared`] when it is not a valid file
    /// of this version.
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_bytes(&bytes).map_err(|reason| Error::Prepared {
            path: path.to_owned(),
            reason,
        })
    }

    /// As [`PreparedScene::read`], and checks that the file was made from exactly this scene,
    /// vocabulary and settings.
    ///
    /// # Errors
    /// As [`PreparedScene::read`]; [`Error::Prepared`] naming the fingerprint that differs.
    pub fn read_checked(
        path: &Path,
        scene: &Scene,
        vocab: &Vocabulary,
        cfg: &PerceptionConfig,
    ) -> Result<Self> {
        let p = Self::read(path)?;
        let want = Fingerprints::of(scene, vocab, cfg);
        let got = p.fingerprints;
        let stale = |what: &str| Error::Prepared {
            path: path.to_owned(),
            reason: format!("stale: made from other {what}"),
        };
        if got.scene != want.scene {
            return Err(stale("scene data"));
        }
        if got.config != want.config {
            return Err(stale("perception settings"));
        }
        if got.vocab != want.vocab {
            return Err(stale("vocabulary"));
        }
        Ok(p)
    }

    /// The serialised file.
    ///
    /// # Panics
    /// Never: the settings always serialise, and [`PreparedScene::build`] refuses
    /// vocabularies too large for the format's 16-bit counts.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Writer::default();
        p.str(&self.scene);
        p.str(&serde_json::to_string(&self.config).expect("the config serialises"));
        p.u32(self.nodes as u32);
        p.u32(self.object_types.len() as u32);
        for (t, id) in self.object_types.iter().zip(&self.object_ids) {
            p.u8(t.index() as u8);
            p.str(id);
        }
        let grid = self.graph.grid();
        p.f32(grid.step());
        p.u32(grid.len() as u32);
        for pt in grid.points() {
            p.i32(pt.x);
            p.i32(pt.z);
        }
        p.u32(self.len() as u32);
        for s in 0..self.len() {
            let o = self.observation(StateId(s as u32));
            let nz = o.semantic.iter().filter(|v| **v != 0).count();
            p.u16(nz as u16);
            for (i, v) in o.semantic.iter().enumerate() {
                if *v != 0 {
                    p.u16(i as u16);
                    p.u8(*v);
                }
            }
            for d in o.cell_depth {
                p.f32(*d);
            }
            let ctx: Vec<usize> = (0..self.nodes)
                .filter(|n| o.context[n * CONTEXT_COLS] != 0.0)
                .collect();
            p.u16(ctx.len() as u16);
            for n in ctx {
                p.u16(n as u16);
                for v in &o.context[n * CONTEXT_COLS..][..CONTEXT_COLS] {
                    p.f32(*v);
                }
            }
            p.u16(o.detections.len() as u16);
            for d in o.detections {
                p.u16(d.object);
                p.u8(u8::from(d.visible) | (u8::from(d.spurious) << 1));
                for v in d.bbox {
                    p.u16(v);
                }
                p.u32(d.pixels);
                p.f32(d.box_depth);
                p.f32(d.object_depth);
                p.f32(d.distance);
                p.f32(d.horizontal_distance);
            }
            p.u16(o.visible.len() as u16);
            for v in o.visible {
                p.u16(*v);
            }
        }
        let payload = p.0;
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&self.fingerprints.scene.to_le_bytes());
        out.extend_from_slice(&self.fingerprints.config.to_le_bytes());
        out.extend_from_slice(&self.fingerprints.vocab.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        let crc = checksum(&out[MAGIC.len()..], &payload);
        out.extend_from_slice(&crc.to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Parses a serialised file.
    ///
    /// # Errors
    /// A message saying what is wrong (magic, version, length, checksum, contents).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < HEADER_LEN {
            return Err(format!("truncated header ({} bytes)", bytes.len()));
        }
        if &bytes[..8] != MAGIC {
            return Err("not a prepared-scene file (bad magic)".into());
        }
        let mut h = Reader(&bytes[8..HEADER_LEN]);
        let version = h.u32()?;
        if version != FORMAT_VERSION {
            return Err(format!(
                "format version {version}, this build reads {FORMAT_VERSION}"
            ));
        }
        let fingerprints = Fingerprints {
            scene: h.u64()?,
            config: h.u64()?,
            vocab: h.u64()?,
        };
        let len = h.u64()?;
        let crc = h.u32()?;
        let payload = &bytes[HEADER_LEN..];
        if payload.len() as u64 != len {
            return Err(format!(
                "payload is {} bytes, header says {len}",
                payload.len()
            ));
        }
        if checksum(&bytes[MAGIC.len()..HEADER_LEN - 4], payload) != crc {
            return Err("checksum mismatch (corrupted file)".into());
        }
        let mut r = Reader(payload);
        let scene = r.str()?;
        let config: PerceptionConfig =
            serde_json::from_str(&r.str()?).map_err(|e| format!("config: {e}"))?;
        config.validate().map_err(|e| e.to_string())?;
        let nodes = r.u32()? as usize;
        let n_obj = r.u32()? as usize;
        let mut object_types = Vec::with_capacity(n_obj);
        let mut object_ids = Vec::with_capacity(n_obj);
        for _ in 0..n_obj {
            let t = r.u8()?;
            object_types.push(
                ObjectType::from_index(usize::from(t))
                    .ok_or_else(|| format!("unknown object type index {t}"))?,
            );
            object_ids.push(r.str()?);
        }
        let step = r.f32()?;
        let n_pts = r.u32()? as usize;
        let mut pts = Vec::with_capacity(n_pts.min(1 << 20));
        for _ in 0..n_pts {
            pts.push(GridPoint {
                x: r.i32()?,
                z: r.i32()?,
            });
        }
        let grid = Grid::new(step, pts).map_err(|e| format!("grid: {e}"))?;
        let graph = StateGraph::build(&grid, &config.nav).map_err(|e| format!("graph: {e}"))?;
        let n_states = r.u32()? as usize;
        if n_states != graph.len() {
            return Err(format!("{n_states} states, the graph has {}", graph.len()));
        }
        let sem_len = (nodes + 1) * CELLS;
        let mut b = Builder::with_parts(scene, nodes, config, graph, object_types, object_ids);
        let mut o = ObservationBuf::default();
        for _ in 0..n_states {
            o.semantic.clear();
            o.semantic.resize(sem_len, 0);
            for _ in 0..r.u16()? {
                let i = usize::from(r.u16()?);
                let v = r.u8()?;
                *o.semantic
                    .get_mut(i)
                    .ok_or_else(|| format!("semantic index {i} out of range"))? = v;
            }
            o.cell_depth.clear();
            for _ in 0..CELLS {
                o.cell_depth.push(r.f32()?);
            }
            o.context.clear();
            o.context.resize(nodes * CONTEXT_COLS, 0.0);
            for _ in 0..r.u16()? {
                let node = usize::from(r.u16()?);
                if node >= nodes {
                    return Err(format!("context node {node} out of range"));
                }
                for c in 0..CONTEXT_COLS {
                    o.context[node * CONTEXT_COLS + c] = r.f32()?;
                }
            }
            o.detections.clear();
            for _ in 0..r.u16()? {
                let object = r.u16()?;
                let flags = r.u8()?;
                let bbox = [r.u16()?, r.u16()?, r.u16()?, r.u16()?];
                let object_type = *b
                    .object_types
                    .get(usize::from(object))
                    .ok_or_else(|| format!("detection of unknown object {object}"))?;
                o.detections.push(Detection {
                    object,
                    object_type,
                    visible: flags & 1 != 0,
                    spurious: flags & 2 != 0,
                    bbox,
                    pixels: r.u32()?,
                    box_depth: r.f32()?,
                    object_depth: r.f32()?,
                    distance: r.f32()?,
                    horizontal_distance: r.f32()?,
                });
            }
            o.visible.clear();
            for _ in 0..r.u16()? {
                let v = r.u16()?;
                if usize::from(v) >= n_obj {
                    return Err(format!("visible object {v} out of range"));
                }
                o.visible.push(v);
            }
            b.push(&o);
        }
        if !r.0.is_empty() {
            return Err(format!("{} trailing bytes", r.0.len()));
        }
        Ok(b.finish(fingerprints))
    }

    /// The observation of state `id`: slices into the prepared arrays, no allocation.
    ///
    /// # Panics
    /// When `id` is not a state of this scene.
    #[inline]
    pub fn observation(&self, id: StateId) -> Observation<'_> {
        let s = id.index();
        let sem = (self.nodes + 1) * CELLS;
        let ctx = self.nodes * CONTEXT_COLS;
        let (d0, d1) = (self.det_start[s] as usize, self.det_start[s + 1] as usize);
        let (v0, v1) = (self.vis_start[s] as usize, self.vis_start[s + 1] as usize);
        Observation {
            semantic: &self.semantic[s * sem..(s + 1) * sem],
            cell_depth: &self.cell_depth[s * CELLS..(s + 1) * CELLS],
            context: &self.context[s * ctx..(s + 1) * ctx],
            detections: &self.detections[d0..d1],
            visible: &self.visible[v0..v1],
        }
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.det_start.len() - 1
    }

    /// Whether there are no states (never for a real scene).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The state graph (rebuilt from the stored grid and the config's navigation settings).
    pub fn graph(&self) -> &StateGraph {
        &self.graph
    }

    /// The scene's name.
    pub fn scene_name(&self) -> &str {
        &self.scene
    }

    /// The settings the scene was prepared with.
    pub fn config(&self) -> &PerceptionConfig {
        &self.config
    }

    /// The fingerprints the scene is tied to.
    pub fn fingerprints(&self) -> Fingerprints {
        self.fingerprints
    }

    /// Number of vocabulary nodes `N`.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// Frame width and height in pixels.
    pub fn resolution(&self) -> u32 {
        self.config.resolution
    }

    /// Number of objects (indices as in [`Scene::objects`]).
    pub fn object_count(&self) -> usize {
        self.object_types.len()
    }

    /// Type of object `i`.
    ///
    /// # Panics
    /// When `i >= self.object_count()`.
    pub fn object_type(&self, i: usize) -> ObjectType {
        self.object_types[i]
    }

    /// AI2-THOR id of object `i`.
    ///
    /// # Panics
    /// When `i >= self.object_count()`.
    pub fn object_id(&self, i: usize) -> &str {
        &self.object_ids[i]
    }

    /// The states (raw [`StateId`] values, ascending) from which object `i` is visible.
    ///
    /// # Panics
    /// When `i >= self.object_count()`.
    pub fn states_seeing(&self, i: usize) -> &[u32] {
        &self.obj_states[self.obj_start[i] as usize..self.obj_start[i + 1] as usize]
    }

    /// Objects visible from at least one state, ascending (the reference code's
    /// `visible_object_map` keys).
    pub fn visible_objects(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.object_count()).filter(|i| !self.states_seeing(*i).is_empty())
    }

    /// The goal states of target type `t`: every state from which any instance of `t` is
    /// visible, ascending and without repeats (feed them to [`StateGraph::distances_to`]).
    pub fn goal_states(&self, t: ObjectType) -> Vec<StateId> {
        let mut v: Vec<u32> = (0..self.object_count())
            .filter(|i| self.object_types[*i] == t)
            .flat_map(|i| self.states_seeing(i).iter().copied())
            .collect();
        v.sort_unstable();
        v.dedup();
        v.into_iter().map(StateId).collect()
    }

    /// Whether any instance of `t` is visible in state `id`.
    ///
    /// # Panics
    /// When `id` is not a state of this scene.
    #[inline]
    pub fn type_visible(&self, id: StateId, t: ObjectType) -> bool {
        self.observation(id)
            .visible
            .iter()
            .any(|o| self.object_types[usize::from(*o)] == t)
    }
}

/// Accumulates per-state observations into flat arrays.
struct Builder {
    scene: String,
    nodes: usize,
    config: PerceptionConfig,
    graph: StateGraph,
    object_types: Vec<ObjectType>,
    object_ids: Vec<String>,
    semantic: Vec<u8>,
    cell_depth: Vec<f32>,
    context: Vec<f32>,
    det_start: Vec<u32>,
    detections: Vec<Detection>,
    vis_start: Vec<u32>,
    visible: Vec<u16>,
}

impl Builder {
    fn new(scene: &Scene, nodes: usize, cfg: &PerceptionConfig, graph: StateGraph) -> Self {
        Self::with_parts(
            scene.name.clone(),
            nodes,
            cfg.clone(),
            graph,
            scene.objects.iter().map(|o| o.object_type).collect(),
            scene.objects.iter().map(|o| o.id.clone()).collect(),
        )
    }

    fn with_parts(
        scene: String,
        nodes: usize,
        config: PerceptionConfig,
        graph: StateGraph,
        object_types: Vec<ObjectType>,
        object_ids: Vec<String>,
    ) -> Self {
        let n = graph.len();
        Builder {
            scene,
            nodes,
            config,
            object_types,
            object_ids,
            semantic: Vec::with_capacity(n * (nodes + 1) * CELLS),
            cell_depth: Vec::with_capacity(n * CELLS),
            context: Vec::with_capacity(n * nodes * CONTEXT_COLS),
            det_start: vec![0],
            detections: Vec::new(),
            vis_start: vec![0],
            visible: Vec::new(),
            graph,
        }
    }

    fn push(&mut self, o: &ObservationBuf) {
        self.semantic.extend_from_slice(&o.semantic);
        self.cell_depth.extend_from_slice(&o.cell_depth);
        self.context.extend_from_slice(&o.context);
        self.detections.extend_from_slice(&o.detections);
        self.det_start.push(self.detections.len() as u32);
        self.visible.extend_from_slice(&o.visible);
        self.vis_start.push(self.visible.len() as u32);
    }

    fn finish(self, fingerprints: Fingerprints) -> PreparedScene {
        let n_obj = self.object_types.len();
        let mut count = vec![0u32; n_obj + 1];
        for v in &self.visible {
            count[usize::from(*v) + 1] += 1;
        }
        for i in 0..n_obj {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut obj_states = vec![0u32; self.visible.len()];
        for s in 0..self.vis_start.len() - 1 {
            for v in &self.visible[self.vis_start[s] as usize..self.vis_start[s + 1] as usize] {
                let f = &mut fill[usize::from(*v)];
                obj_states[*f as usize] = s as u32;
                *f += 1;
            }
        }
        PreparedScene {
            scene: self.scene,
            config: self.config,
            nodes: self.nodes,
            graph: self.graph,
            object_types: self.object_types,
            object_ids: self.object_ids,
            semantic: self.semantic,
            cell_depth: self.cell_depth,
            context: self.context,
            det_start: self.det_start,
            detections: self.detections,
            vis_start: self.vis_start,
            visible: self.visible,
            obj_start: count,
            obj_states,
            fingerprints,
        }
    }
}

/// The file's checksum: crc32 of the header fields after the magic (without the checksum
/// itself), then of the payload.
fn checksum(header: &[u8], payload: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(header);
    h.update(payload);
    h.finalize()
}

#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn i32(&mut self, v: i32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.0.extend_from_slice(s.as_bytes());
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        if self.0.len() < N {
            return Err("truncated payload".into());
        }
        let (a, b) = self.0.split_at(N);
        self.0 = b;
        Ok(a.try_into().expect("N bytes"))
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16, String> {
        self.take().map(u16::from_le_bytes)
    }
    fn u32(&mut self) -> Result<u32, String> {
        self.take().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Result<u64, String> {
        self.take().map(u64::from_le_bytes)
    }
    fn i32(&mut self) -> Result<i32, String> {
        self.take().map(i32::from_le_bytes)
    }
    fn f32(&mut self) -> Result<f32, String> {
        self.take().map(f32::from_le_bytes)
    }
    fn str(&mut self) -> Result<String, String> {
        let n = self.u32()? as usize;
        if self.0.len() < n {
            return Err("truncated string".into());
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        String::from_utf8(a.to_vec()).map_err(|_| "invalid UTF-8".to_owned())
    }
}

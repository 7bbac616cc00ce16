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
//! (deterministic). A file is rejected ([`Error::Prepared`], with a [`PrepIssue`] saying why)
//! when its magic, version, length or checksum is wrong, when it does not parse exactly, or,
//! in [`PreparedScene::read_checked`] and [`PreparedScene::load_or_build`], when any of the
//! three fingerprints differs from the scene, settings and vocabulary at hand
//! ([`PrepIssue::Mismatch`]); `load_or_build` then rebuilds and rewrites it, as it does when an
//! existing file cannot be read.

mod builder;
mod format;
#[cfg(test)]
mod tests;

use std::path::Path;

use rayon::prelude::*;
use scene_core::{ObjectType, Progress, Scene, Silent, StateGraph, StateId};

use self::builder::Builder;
use crate::error::{Fingerprint, PrepIssue};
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

    /// `Err` with the first fingerprint (scene, settings, vocabulary) that differs from
    /// `want`.
    fn mismatch(&self, want: &Fingerprints) -> Result<(), Fingerprint> {
        if self.scene != want.scene {
            return Err(Fingerprint::Scene);
        }
        if self.config != want.config {
            return Err(Fingerprint::Config);
        }
        if self.vocab != want.vocab {
            return Err(Fingerprint::Vocabulary);
        }
        Ok(())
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
        Self::build_with_progress(scene, vocab, cfg, &Silent)
    }

    /// As [`PreparedScene::build`], reporting each finished state to `progress`
    /// ([`Progress::advance`] with the scene's name, a chunk of states at a time, from the
    /// worker threads). It never calls `start`, `note` or `finish`: the caller frames the
    /// work (one bar over many scenes, say).
    ///
    /// # Errors
    /// As [`PreparedScene::build`].
    pub fn build_with_progress(
        scene: &Scene,
        vocab: &Vocabulary,
        cfg: &PerceptionConfig,
        progress: &dyn Progress,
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
                progress.advance(len as u64, &scene.name);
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
    /// The [`Provenance`] says which: [`Provenance::BuiltMissing`] when there was no file,
    /// [`Provenance::Rebuilt`] with the reason (the [`Error::Prepared`] message, naming the
    /// file and the [`PrepIssue`]) when it was damaged, of another version, stale, or could
    /// not be read. `progress` advances by the scene's state count either way, as
    /// [`PreparedScene::build_with_progress`] does.
    ///
    /// # Errors
    /// As [`PreparedScene::build`], and [`Error::Io`] when the file cannot be written.
    pub fn load_or_build(
        dir: &Path,
        scene: &Scene,
        vocab: &Vocabulary,
        cfg: &PerceptionConfig,
        progress: &dyn Progress,
    ) -> Result<(Self, Provenance)> {
        let name = Self::file_name(&scene.name, cfg);
        let path = dir.join(&name);
        // The temporary files of earlier, killed writes of this file (a live writer's stay).
        scene_core::temp::remove_stale(dir, &name).map_err(|source| Error::Io {
            path: dir.to_owned(),
            source,
        })?;
        let provenance = match Self::read_checked(&path, scene, vocab, cfg) {
            Ok(p) => {
                progress.advance(p.len() as u64, &scene.name);
                return Ok((p, Provenance::Loaded));
            }
            Err(e) => rejection(e)?,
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
        scene_core::temp::write_atomic(path, &self.to_bytes()).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })
    }

    /// Reads a file, checking its magic, version, length and checksum (not its fingerprints).
    ///
    /// # Errors
    /// [`Error::Io`] when it cannot be read, [`Error::Prepared`] when it is not a valid file
    /// of this version.
    pub fn read(path: &Path) -> Result<Self> {
        Self::read_expecting(path, None)
    }

    /// As [`PreparedScene::read`], and checks that the file was made from exactly this scene,
    /// vocabulary and settings: its fingerprints, then its name, settings, node count, objects
    /// and grid against them, before any state is read.
    ///
    /// # Errors
    /// As [`PreparedScene::read`]; [`Error::Prepared`] with [`PrepIssue::Mismatch`] naming
    /// the fingerprint that differs, or [`PrepIssue::Malformed`] naming the count or field
    /// that does not fit the scene although the fingerprints do.
    pub fn read_checked(
        path: &Path,
        scene: &Scene,
        vocab: &Vocabulary,
        cfg: &PerceptionConfig,
    ) -> Result<Self> {
        let expect = format::Expected {
            scene,
            nodes: vocab.len(),
            config: cfg,
            fingerprints: Fingerprints::of(scene, vocab, cfg),
        };
        Self::read_expecting(path, Some(&expect))
    }

    /// Reads and parses `path`, checked against `expect` when given; errors name the file.
    fn read_expecting(path: &Path, expect: Option<&format::Expected<'_>>) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&bytes, expect).map_err(|reason| Error::Prepared {
            path: path.to_owned(),
            reason,
        })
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

/// What [`PreparedScene::load_or_build`] does when reading its file failed with `e`: build
/// afresh when there is no file, rebuild with the reason shown when the file is unusable or
/// unreadable, and give up on any other error.
fn rejection(e: Error) -> Result<Provenance> {
    match e {
        Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            Ok(Provenance::BuiltMissing)
        }
        Error::Io { path, source } => Ok(Provenance::Rebuilt(
            Error::Prepared {
                path,
                reason: PrepIssue::from(&source),
            }
            .to_string(),
        )),
        e @ Error::Prepared { .. } => Ok(Provenance::Rebuilt(e.to_string())),
        e => Err(e),
    }
}

//! What every environment of one `make_vec` shares: the scenes (prepared observations and task
//! views), the reward, the targets' GloVe vectors and, when frames are asked for, one sensor per
//! scene to render them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use nav_env::SceneSet;
use perception::vocab::Vocabulary;
use perception::{ObservationBuf, PerceptionConfig, Scratch, Sensor};
use reward_shaping::{AnyReward, PriorConfig, RewardConfig};
use scene_core::{DataDir, NUM_TARGETS, Progress, SceneId, Split, StateId, Target};

/// Dimension of the target's GloVe vector in the observations.
pub(crate) const GLOVE_DIM: usize = 300;

/// MJOLNIR's GloVe table of the iTHOR-v1 types, in `DATA/priors/`.
const GLOVE_FILE: &str = "mjolnir_glove_thorv1_300.json";

/// An error for Python: the message says what and why (file, field, reason).
pub(crate) type Result<T> = std::result::Result<T, String>;

/// `s` parsed as a `what` (a scene, split, action, ...), or a `ValueError` naming both.
pub(crate) fn parse<T: std::str::FromStr>(what: &str, s: &str) -> pyo3::PyResult<T>
where
    T::Err: std::fmt::Display,
{
    s.parse()
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("{what} `{s}`: {e}")))
}

/// The data folder: `data_dir` when given, else the data shipped inside objnav (unpacked once
/// into the cache folder, as the command line does).
pub(crate) fn data_dir(data_dir: Option<&Path>) -> Result<DataDir> {
    let root = match data_dir {
        Some(p) => p.to_owned(),
        None => {
            let cache = ithor_data::default_cache_dir();
            ithor_data::materialize(&cache).map_err(|e| {
                format!(
                    "unpacking the shipped iTHOR data into {} (set {} to another folder): {e}",
                    cache.display(),
                    ithor_data::CACHE_DIR_ENV
                )
            })?
        }
    };
    DataDir::new(&root).map_err(|e| format!("data folder {}: {e}", root.display()))
}

/// The default folder of prepared scenes: `prepared/` in objnav's cache folder.
pub(crate) fn default_prepared_dir() -> PathBuf {
    ithor_data::default_cache_dir().join("prepared")
}

/// Tells the user on stderr which scenes are loaded and which had to be rendered first.
struct Notes;

impl Progress for Notes {
    fn start(&self, what: &str, total: u64) {
        if what == "states" {
            eprintln!(
                "objnav: loading the scenes ({total} states; a scene's first use renders it)"
            );
        }
    }
    fn advance(&self, _n: u64, _item: &str) {}
    fn note(&self, message: &str) {
        eprintln!("objnav: {message}");
    }
}

/// The settings of a world.
pub(crate) struct WorldSpec {
    pub data_dir: Option<PathBuf>,
    pub prepared_dir: Option<PathBuf>,
    pub scenes: Vec<SceneId>,
    pub resolution: u32,
    pub reward: RewardConfig,
    pub prior: PriorConfig,
    pub split: Split,
    /// Side in pixels of the depth and instance frames to render per step (0: none).
    pub frames: u32,
    pub verbose: bool,
}

/// Renders depth and instance frames of one scene at the frames' resolution.
struct FrameSensor {
    sensor: Sensor,
    scratch: Scratch,
    obs: ObservationBuf,
}

/// What every environment of a vector environment shares.
pub(crate) struct World {
    pub set: SceneSet,
    pub reward: AnyReward,
    pub vocab: Vocabulary,
    data: DataDir,
    glove: BTreeMap<String, Vec<f32>>,
    /// Each target's GloVe vector, looked up on first use ([`Target::index`]).
    target_glove: Vec<Option<Arc<[f32]>>>,
    frames: u32,
    frame_cfg: PerceptionConfig,
    /// One sensor per scene, built on first use; a lock each, as every slot may render.
    sensors: Vec<Mutex<Option<FrameSensor>>>,
}

#[derive(serde::Deserialize)]
struct GloveFile {
    vectors: BTreeMap<String, Vec<f64>>,
}

impl World {
    pub(crate) fn load(spec: WorldSpec) -> Result<World> {
        if spec.scenes.is_empty() {
            return Err("no scenes: name at least one (or a split part that has some)".into());
        }
        let data = data_dir(spec.data_dir.as_deref())?;
        let prepared = spec.prepared_dir.unwrap_or_else(default_prepared_dir);
        let cfg = PerceptionConfig::with_resolution(spec.resolution);
        cfg.validate()
            .map_err(|e| format!("resolution {}: {e}", spec.resolution))?;
        let progress: &dyn Progress = if spec.verbose {
            &Notes
        } else {
            &scene_core::Silent
        };
        let set = SceneSet::load(&data, &spec.scenes, &prepared, &cfg, progress).map_err(|e| {
            format!(
                "loading the scenes (prepared in {}): {e}",
                prepared.display()
            )
        })?;
        let reward = nav_env::build_reward(&spec.reward, &spec.prior, &data, spec.split)
            .map_err(|e| format!("reward: {e}"))?;
        let vocab = Vocabulary::load(&data).map_err(|e| format!("vocabulary: {e}"))?;
        let glove = read_glove(&data.priors().join(GLOVE_FILE))?;
        let frame_cfg = PerceptionConfig::with_resolution(spec.frames.max(1));
        if spec.frames > 0 {
            frame_cfg
                .validate()
                .map_err(|e| format!("frames {}: {e}", spec.frames))?;
        }
        let sensors = (0..set.len()).map(|_| Mutex::new(None)).collect();
        Ok(World {
            set,
            reward,
            vocab,
            data,
            glove,
            target_glove: vec![None; NUM_TARGETS],
            frames: spec.frames,
            frame_cfg,
            sensors,
        })
    }

    /// The data folder.
    pub(crate) fn data(&self) -> &DataDir {
        &self.data
    }

    /// Side of the rendered frames (0: none).
    pub(crate) fn frames(&self) -> u32 {
        self.frames
    }

    /// Number of vocabulary nodes `N` (the semantic map has `N + 1` channels).
    pub(crate) fn nodes(&self) -> usize {
        self.vocab.len()
    }

    /// The GloVe vector of `target` (the rule of the models' encoder: a type's MJOLNIR node,
    /// else the target's own v1 name).
    pub(crate) fn glove(&mut self, target: Target) -> Result<Arc<[f32]>> {
        if let Some(v) = &self.target_glove[target.index()] {
            return Ok(v.clone());
        }
        let v: Arc<[f32]> = self
            .vocab
            .glove_keys(target)
            .find_map(|k| self.glove.get(k))
            .ok_or_else(|| format!("target {target} has no GloVe vector in {GLOVE_FILE}"))?
            .as_slice()
            .into();
        self.target_glove[target.index()] = Some(v.clone());
        Ok(v)
    }

    /// Renders state `state` of scene `scene` at the frames' resolution into `depth` (metres)
    /// and `instance` (object index, or a background id from 65,532 on), row-major.
    pub(crate) fn render(
        &self,
        scene: usize,
        state: StateId,
        depth: &mut [f32],
        instance: &mut [u16],
    ) -> Result<()> {
        let mut slot = self.sensors[scene]
            .lock()
            .map_err(|_| "a rendering thread panicked".to_owned())?;
        if slot.is_none() {
            let id = self.set.tasks()[scene].id;
            let loaded = self
                .data
                .load_scene(id)
                .map_err(|e| format!("loading {id} for its frames: {e}"))?;
            let sensor = Sensor::new(&loaded, &self.vocab, &self.frame_cfg)
                .map_err(|e| format!("{id}: {e}"))?;
            *slot = Some(FrameSensor {
                sensor,
                scratch: Scratch::default(),
                obs: ObservationBuf::default(),
            });
        }
        let Some(f) = slot.as_mut() else {
            return Err("a scene's sensor was not built".into());
        };
        let graph = &self.set.tasks()[scene].graph;
        let pose = self.frame_cfg.nav.pose(&graph.state(state));
        f.sensor
            .observe(&pose, u64::from(state.0), &mut f.scratch, &mut f.obs);
        depth.copy_from_slice(f.scratch.frame.depth());
        instance.copy_from_slice(f.scratch.frame.instance());
        Ok(())
    }
}

fn read_glove(path: &Path) -> Result<BTreeMap<String, Vec<f32>>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("reading {}: {e}", path.display()))?;
    let file: GloveFile =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    file.vectors
        .into_iter()
        .map(|(k, v)| {
            if v.len() == GLOVE_DIM {
                Ok((k, v.into_iter().map(|x| x as f32).collect()))
            } else {
                Err(format!(
                    "{}: `{k}` has {} values, expected {GLOVE_DIM}",
                    path.display(),
                    v.len()
                ))
            }
        })
        .collect()
}

//! The scenes an environment can be placed in: prepared observations of perception and the
//! task's view of each scene (state graph, goal states per target), aligned by index.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use perception::vocab::Vocabulary;
use perception::{PerceptionConfig, PreparedScene, Provenance};
use scene_core::{
    DataDir, Distances, NUM_TARGETS, Progress, SceneId, StateId, Target, geodesic_metres,
};

use crate::episodes::{Episode, SceneTask};
use crate::{Error, Result};

/// Shortest paths to one (scene, target)'s goal states.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalPaths {
    /// Actions from every state (the BFS of the state graph; SPL's `L`).
    pub actions: Distances,
    /// Geodesic metres from every grid point (infinite where no goal is reachable).
    pub metres: Vec<f32>,
}

/// The scenes an environment can be placed in: prepared observations and task views, aligned
/// by index.
#[derive(Debug, Clone)]
pub struct SceneSet {
    pub(crate) scenes: Vec<Arc<PreparedScene>>,
    pub(crate) tasks: Vec<SceneTask>,
    /// Shortest paths to each (scene, target)'s goal states, computed on first use: an
    /// episode reset is then a lookup instead of a BFS and a Dijkstra.
    goals: Vec<Vec<OnceLock<Arc<GoalPaths>>>>,
}

impl SceneSet {
    /// A scene set over prepared scenes (iTHOR scenes only: the task needs a room type).
    ///
    /// # Errors
    /// [`Error::Config`] when a prepared scene's name is not an iTHOR FloorPlan, or two scenes
    /// share a name.
    pub fn new(scenes: Vec<Arc<PreparedScene>>) -> Result<SceneSet> {
        let mut tasks = Vec::with_capacity(scenes.len());
        for p in &scenes {
            let id: SceneId = p.scene_name().parse().map_err(|_| {
                Error::Config(format!(
                    "prepared scene `{}` is not an iTHOR FloorPlan",
                    p.scene_name()
                ))
            })?;
            if tasks.iter().any(|t: &SceneTask| t.id == id) {
                return Err(Error::Config(format!("scene {id} appears twice")));
            }
            let visibility = (0..p.object_count()).map(|i| {
                let states = p.states_seeing(i).iter().map(|s| StateId(*s)).collect();
                (i as u32, p.object_type(i), states)
            });
            tasks.push(SceneTask::new(id, Arc::new(p.graph().clone()), visibility));
        }
        let goals = (0..scenes.len())
            .map(|_| (0..NUM_TARGETS).map(|_| OnceLock::new()).collect())
            .collect();
        Ok(SceneSet {
            scenes,
            tasks,
            goals,
        })
    }

    /// Loads (or prepares, on first use) `scenes` with perception settings `cfg`, keeping the
    /// prepared files in `prepared_dir`. `progress` counts states (loaded or rendered) and is
    /// told of every rebuilt file.
    ///
    /// # Errors
    /// Scene loading, preparation and I/O errors; as [`SceneSet::new`].
    pub fn load(
        data: &DataDir,
        scenes: &[SceneId],
        prepared_dir: &Path,
        cfg: &PerceptionConfig,
        progress: &dyn Progress,
    ) -> Result<SceneSet> {
        let vocab = Vocabulary::load(data)?;
        let loaded = scenes
            .iter()
            .map(|id| data.load_scene(*id))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let states: usize = loaded
            .iter()
            .map(|s| s.grid.len() * 8 * cfg.nav.horizons.len())
            .sum();
        progress.start("states", states as u64);
        let mut prepared = Vec::with_capacity(scenes.len());
        for scene in &loaded {
            progress.advance(0, &scene.name);
            let (p, how) =
                PreparedScene::load_or_build(prepared_dir, scene, &vocab, cfg, progress)?;
            if let Provenance::Rebuilt(why) = how {
                progress.note(&format!("{}: rebuilt ({why})", scene.name));
            }
            prepared.push(Arc::new(p));
        }
        progress.finish();
        SceneSet::new(prepared)
    }

    /// Shortest paths from every state of scene `scene` to the states where an instance of
    /// `target` (of any of its types) is visible: in actions (BFS over the state graph) and in
    /// metres (geodesic over the grid). Computed once per (scene, target) and shared by every
    /// environment.
    pub fn goal_paths(&self, scene: usize, target: impl Into<Target>) -> Arc<GoalPaths> {
        let target = target.into();
        self.goals[scene][target.index()]
            .get_or_init(|| {
                let task = &self.tasks[scene];
                let mut points: Vec<usize> = task
                    .goal_states(target)
                    .iter()
                    .map(|s| task.graph.point_of(*s))
                    .collect();
                points.sort_unstable();
                points.dedup();
                let cfg = &self.scenes[scene].config().nav;
                Arc::new(GoalPaths {
                    actions: task.distances(target),
                    metres: geodesic_metres(task.graph.grid(), cfg, &points),
                })
            })
            .clone()
    }

    /// The task views, by scene index.
    pub fn tasks(&self) -> &[SceneTask] {
        &self.tasks
    }

    /// The prepared scene at `index`.
    pub fn scene(&self, index: usize) -> &PreparedScene {
        &self.scenes[index]
    }

    /// Index of scene `id`.
    pub fn index_of(&self, id: SceneId) -> Option<usize> {
        self.tasks.iter().position(|t| t.id == id)
    }

    /// Number of scenes.
    pub fn len(&self) -> usize {
        self.scenes.len()
    }

    /// Whether the set has no scenes.
    pub fn is_empty(&self) -> bool {
        self.scenes.is_empty()
    }
}

impl SceneSet {
    /// Checks that every episode's scene is in the set and its start is a state of it.
    ///
    /// # Errors
    /// [`Error::Episodes`] naming the first bad episode.
    pub fn check(&self, episodes: &[Episode]) -> Result<()> {
        for (i, e) in episodes.iter().enumerate() {
            let Some(s) = self.index_of(e.scene) else {
                return Err(Error::Episodes(format!(
                    "episode {i}: scene {} is not loaded",
                    e.scene
                )));
            };
            let start = e.start.state()?;
            if self.tasks[s].graph.id(&start).is_none() {
                return Err(Error::Episodes(format!(
                    "episode {i}: start ({}, {}, {}°, {}°) is not a state of {}",
                    e.start.x, e.start.z, e.start.rotation, e.start.horizon, e.scene
                )));
            }
        }
        Ok(())
    }
}

//! A scene: its objects, floor and reachable grid.

use serde::{Deserialize, Serialize};

use crate::{
    Aabb, Grid, NavConfig, ObjectType, Result, RoomType, SceneId, SceneObject, Split, SplitPart,
    StateGraph,
};

/// One room: objects, the floor's box and the reachable 0.25 m grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The scene's name (`FloorPlan201`, or a user's own name).
    pub name: String,
    /// The iTHOR scene, when the name is one.
    pub id: Option<SceneId>,
    /// Room type (from the FloorPlan number for iTHOR scenes).
    pub room_type: RoomType,
    /// All objects, in a deterministic order (sorted by `objectId` for map-form dumps, file
    /// order for list-form dumps).
    pub objects: Vec<SceneObject>,
    /// Index of the `Floor` object in [`Scene::objects`].
    pub floor: usize,
    /// The reachable grid.
    pub grid: Grid,
}

impl Scene {
    /// The floor's axis-aligned box.
    ///
    /// # Panics
    /// When [`Scene::floor`] is not an index of [`Scene::objects`] (never for a scene made by
    /// the loader or [`Scene::from_parts`]).
    pub fn floor_box(&self) -> &Aabb {
        &self.objects[self.floor].aabb
    }

    /// Indices of the objects of type `t`.
    pub fn objects_of(&self, t: ObjectType) -> impl Iterator<Item = usize> + '_ {
        self.objects
            .iter()
            .enumerate()
            .filter(move |(_, o)| o.object_type == t)
            .map(|(i, _)| i)
    }

    /// Index of the object with AI2-THOR id `id`.
    pub fn object_index(&self, id: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.id == id)
    }

    /// The state graph of the scene under `cfg`.
    ///
    /// # Errors
    /// [`crate::Error::Config`] when `cfg` is invalid or its grid step differs from the
    /// scene's.
    pub fn state_graph(&self, cfg: &NavConfig) -> Result<StateGraph> {
        if (cfg.grid_size - self.grid.step()).abs() > 1e-6 {
            return Err(crate::Error::Config(format!(
                "grid_size {} differs from the scene's grid step {}",
                cfg.grid_size,
                self.grid.step()
            )));
        }
        StateGraph::build(&self.grid, cfg)
    }

    /// Distinct object types present, sorted.
    pub fn object_types(&self) -> Vec<ObjectType> {
        let mut t: Vec<ObjectType> = self.objects.iter().map(|o| o.object_type).collect();
        t.sort_unstable();
        t.dedup();
        t
    }

    /// A summary for listings (`objnav scenes`).
    pub fn summary(&self, split: Split, cfg: &NavConfig) -> SceneSummary {
        SceneSummary {
            name: self.name.clone(),
            room_type: self.room_type,
            split: split.name().to_owned(),
            part: self.id.map(|id| split.part_of(id)),
            objects: self.objects.len(),
            object_types: self.object_types().len(),
            reachable_points: self.grid.len(),
            states: self.grid.len() * crate::Rotation::COUNT * cfg.horizons.len(),
            floor_size_m: [self.floor_box().size.x, self.floor_box().size.z],
        }
    }
}

/// What `objnav scenes` lists for one scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneSummary {
    /// Scene name.
    pub name: String,
    /// Room type.
    pub room_type: RoomType,
    /// The split the part refers to.
    pub split: String,
    /// Part of the split (none for scenes that are not iTHOR FloorPlans).
    pub part: Option<SplitPart>,
    /// Number of objects.
    pub objects: usize,
    /// Number of distinct object types.
    pub object_types: usize,
    /// Number of reachable grid points.
    pub reachable_points: usize,
    /// Number of agent states (points × 8 rotations × horizons).
    pub states: usize,
    /// Floor extent along x and z, metres.
    pub floor_size_m: [f32; 2],
}

//! Loading scenes from AI2-THOR metadata dumps and ALFRED layout files.
//!
//! A data directory is laid out as the shipped data (crate `ithor-data`) is:
//!
//! ```text
//! DATA/ithor/objects/FloorPlan{N}.json        AI2-THOR metadata["objects"] (list or objectId map)
//! DATA/ithor/layouts/FloorPlan{N}-layout.npy  (K, 2) float array of reachable (x, z)
//! DATA/ithor/assets/asset-database.json       unrotated asset sizes (optional)
//! DATA/priors/...                             embeddings and parent tables (other crates)
//! ```
//!
//! The library takes the folder's path ([`DataDir::new`]); which folder to use (a flag, an
//! environment variable, the shipped data) is the command line's choice.

mod assets;
mod json;
mod layout;
mod objects;
mod plausible;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use crate::{Error, Grid, GridPoint, ObjectType, Result, RoomType, Scene, SceneId, SceneObject};

pub use assets::AssetDb;
pub use layout::{layout_points, load_layout};
pub use objects::{load_objects, objects_to_json, parse_objects};
pub use plausible::{
    MAX_FLOOR_OFFSET, MAX_FLOOR_SIDE, MAX_OBJECT_SIZE, MIN_FLOOR_SIDE, OBJECT_MARGIN,
};

/// A data directory holding `ithor/` (and `priors/`).
#[derive(Debug, Clone)]
pub struct DataDir {
    root: PathBuf,
    assets: Arc<OnceLock<Option<AssetDb>>>,
}

impl DataDir {
    /// A data directory at `path`: either the folder that contains `ithor/`, or the `ithor/`
    /// folder itself.
    ///
    /// # Errors
    /// [`Error::NoData`] when neither `path/ithor/objects` nor `path/objects` exists.
    pub fn new(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let root = if path.join("ithor").join("objects").is_dir() {
            path.to_owned()
        } else if path.join("objects").is_dir() && path.join("layouts").is_dir() {
            path.parent()
                .map_or_else(|| PathBuf::from(".."), Path::to_owned)
        } else {
            return Err(Error::NoData {
                path: path.to_owned(),
            });
        };
        Ok(DataDir {
            root,
            assets: Arc::new(OnceLock::new()),
        })
    }

    /// The root (the folder holding `ithor/`).
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The `ithor/` folder.
    pub fn ithor(&self) -> PathBuf {
        self.root.join("ithor")
    }

    /// The `priors/` folder.
    pub fn priors(&self) -> PathBuf {
        self.root.join("priors")
    }

    /// The metadata dump of scene `name`.
    pub fn objects_path(&self, name: &str) -> PathBuf {
        self.ithor().join("objects").join(format!("{name}.json"))
    }

    /// The layout of scene `name`.
    pub fn layout_path(&self, name: &str) -> PathBuf {
        self.ithor()
            .join("layouts")
            .join(format!("{name}-layout.npy"))
    }

    /// The asset database, loaded once; `None` when the file is absent.
    ///
    /// # Errors
    /// As [`AssetDb::load`] when the file exists but is broken.
    pub fn assets(&self) -> Result<Option<&AssetDb>> {
        if let Some(a) = self.assets.get() {
            return Ok(a.as_ref());
        }
        let path = self.ithor().join("assets").join("asset-database.json");
        let db = if path.is_file() {
            Some(AssetDb::load(&path)?)
        } else {
            None
        };
        Ok(self.assets.get_or_init(|| db).as_ref())
    }

    /// Loads iTHOR scene `id`.
    ///
    /// # Errors
    /// Any loading error, naming the file, object and field.
    pub fn load_scene(&self, id: SceneId) -> Result<Scene> {
        let name = id.to_string();
        let objects = load_objects(&self.objects_path(&name), self.assets()?)?;
        let points = load_layout(&self.layout_path(&name), 0.25)?;
        Scene::from_parts(
            name,
            Some(id),
            id.room_type(),
            objects,
            points,
            0.25,
            &self.objects_path(&id.to_string()),
        )
    }

    /// Loads a scene of any name from its two files (a user's own AI2-THOR dump).
    ///
    /// # Errors
    /// Any loading error, naming the file, object and field.
    pub fn load_custom(
        &self,
        name: &str,
        room_type: RoomType,
        objects: &Path,
        layout: &Path,
    ) -> Result<Scene> {
        let objs = load_objects(objects, self.assets()?)?;
        let points = load_layout(layout, 0.25)?;
        let id = name.parse::<SceneId>().ok();
        Scene::from_parts(name.to_owned(), id, room_type, objs, points, 0.25, objects)
    }
}

impl Scene {
    /// Assembles a scene from loaded parts.
    ///
    /// # Errors
    /// [`Error::Floor`] (naming `objects_path`) unless exactly one object is a `Floor`,
    /// [`Error::Config`] for an invalid grid, and [`Error::InvalidField`] for a floor, object
    /// or grid point out of the plausible bounds (`MAX_FLOOR_SIDE` and the other constants
    /// beside it).
    pub fn from_parts(
        name: String,
        id: Option<SceneId>,
        room_type: RoomType,
        objects: Vec<SceneObject>,
        points: Vec<GridPoint>,
        step: f32,
        objects_path: &Path,
    ) -> Result<Scene> {
        let floors: Vec<usize> = objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.object_type == ObjectType::Floor)
            .map(|(i, _)| i)
            .collect();
        if floors.len() != 1 {
            return Err(Error::Floor {
                path: objects_path.to_owned(),
                found: floors.len(),
            });
        }
        let grid = Grid::new(step, points)?;
        plausible::check(&objects, floors[0], &grid, objects_path)?;
        Ok(Scene {
            name,
            id,
            room_type,
            objects,
            floor: floors[0],
            grid,
        })
    }
}

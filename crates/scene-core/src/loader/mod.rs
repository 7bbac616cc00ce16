//! Loading scenes from AI2-THOR metadata dumps and ALFRED layout files.
//!
//! A data directory is laid out like `../shared/data`:
//!
//! ```text
//! DATA/ithor/objects/FloorPlan{N}.json        AI2-THOR metadata["objects"] (list or objectId map)
//! DATA/ithor/layouts/FloorPlan{N}-layout.npy  (K, 2) float array of reachable (x, z)
//! DATA/ithor/assets/asset-database.json       unrotated asset sizes (optional)
//! DATA/priors/...                             embeddings and parent tables (other crates)
//! ```
//!
//! [`DataDir::discover`] finds it from a flag, then `OBJNAV_DATA_DIR`, then a `shared/data`
//! folder beside any ancestor of the working directory (so `../shared/data` from a checkout).

mod assets;
mod json;
mod layout;
mod objects;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use crate::{Error, Grid, GridPoint, ObjectType, Result, RoomType, Scene, SceneId, SceneObject};

pub use assets::AssetDb;
pub use layout::{layout_points, load_layout};
pub use objects::{load_objects, objects_to_json, parse_objects};

/// Environment variable naming the data directory.
pub const DATA_DIR_ENV: &str = "OBJNAV_DATA_DIR";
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
                searched: path.display().to_string(),
            });
        };
        Ok(DataDir {
            root,
            assets: Arc::new(OnceLock::new()),
        })
    }

    /// Finds the data directory: `flag`, else `$OBJNAV_DATA_DIR`, else `shared/data` beside
    /// the working directory or any of its ancestors.
    ///
    /// # Errors
    /// [`Error::NoData`] naming every place searched, with where to get the data.
    pub fn discover(flag: Option<&Path>) -> Result<Self> {
        if let Some(p) = flag {
            return DataDir::new(p);
        }
        let mut searched = Vec::new();
        if let Some(p) = std::env::var_os(DATA_DIR_ENV) {
            let p = PathBuf::from(p);
            match DataDir::new(&p) {
                Ok(d) => return Ok(d),
                Err(_) => searched.push(format!("${DATA_DIR_ENV}={}", p.display())),
            }
        }
        if let Ok(cwd) = std::env::current_dir() {
            for a in cwd.ancestors() {
                let candidate = a.join("shared").join("data");
                if let Ok(d) = DataDir::new(&candidate) {
                    return Ok(d);
                }
            }
            searched.push(format!(
                "shared/data beside {} and its ancestors",
                cwd.display()
            ));
        }
        Err(Error::NoData {
            searched: searched.join("; "),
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
    /// [`Error::Floor`] (naming `objects_path`) unless exactly one object is a `Floor`, and
    /// [`Error::Config`] for an invalid grid.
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
        Ok(Scene {
            name,
            id,
            room_type,
            objects,
            floor: floors[0],
            grid: Grid::new(step, points)?,
        })
    }
}

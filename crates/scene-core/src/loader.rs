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

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use nalgebra::{Point3, Vector3};
use serde_json::Value;

use crate::{
    Aabb, Error, Grid, GridPoint, Obb, ObbSource, ObjectType, OrientedBox, Result, RoomType, Scene,
    SceneId, SceneObject, npy,
};

/// Environment variable naming the data directory.
pub const DATA_DIR_ENV: &str = "OBJNAV_DATA_DIR";

/// The marker a non-finite JSON number is rewritten to before parsing.
const NONFINITE: &str = "<objnav: non-finite number>";

/// Unrotated sizes of AI2-THOR assets (`assets/asset-database.json`), by `assetId`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AssetDb {
    sizes: HashMap<String, Vector3<f32>>,
}

impl AssetDb {
    /// Parses the ProcTHOR asset database (`{objectType: [{assetId, boundingBox}, ...]}`).
    ///
    /// # Errors
    /// [`Error::Io`] or [`Error::Json`] when the file cannot be read or parsed, and
    /// [`Error::InvalidField`] for an entry without a usable box.
    pub fn load(path: &Path) -> Result<Self> {
        let text = read_text(path)?;
        let v: Value = parse_json(&text, path)?;
        let mut sizes = HashMap::new();
        let Value::Object(types) = v else {
            return Err(invalid(
                path,
                "(top level)",
                "",
                "expected an object of types",
            ));
        };
        for (ty, list) in types {
            let Value::Array(list) = list else {
                return Err(invalid(path, &ty, "", "expected a list of assets"));
            };
            for (i, a) in list.iter().enumerate() {
                let ctx = Ctx {
                    path,
                    object: format!("{ty}[{i}]"),
                };
                let id = ctx.string(a, "assetId")?;
                let b = ctx.get(a, "boundingBox")?;
                let size = ctx.vec3(b, "boundingBox")?;
                sizes.insert(id.to_owned(), size);
            }
        }
        Ok(AssetDb { sizes })
    }

    /// The unrotated size of an asset.
    pub fn size(&self, asset_id: &str) -> Option<Vector3<f32>> {
        self.sizes.get(asset_id).copied()
    }

    /// Number of assets.
    pub fn len(&self) -> usize {
        self.sizes.len()
    }

    /// Whether the database is empty.
    pub fn is_empty(&self) -> bool {
        self.sizes.is_empty()
    }
}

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

/// Reads a layout `.npy` of reachable (x, z) positions and snaps it to the grid.
///
/// # Errors
/// The `.npy` errors, [`Error::NpyShape`] unless the array is (K, 2) with K ≥ 1, and
/// [`Error::BadPoint`] for a non-finite point, one more than 1 cm off the grid, a repeated
/// point, or points spread over more than [`crate::MAX_GRID_CELLS`] grid cells.
pub fn load_layout(path: &Path, step: f32) -> Result<Vec<GridPoint>> {
    let a = npy::read_2d(path)?;
    layout_points(&a, path, step)
}

/// Snaps an already-read (K, 2) array to grid points; `path` names it in errors.
///
/// # Errors
/// As [`load_layout`].
pub fn layout_points(a: &npy::Array2, path: &Path, step: f32) -> Result<Vec<GridPoint>> {
    if a.cols != 2 || a.rows == 0 || a.data.len() != a.rows * 2 {
        return Err(Error::NpyShape {
            path: path.to_owned(),
            shape: vec![a.rows, a.cols],
        });
    }
    let step = f64::from(step);
    let bad_at = |index: usize, reason: &str| Error::BadPoint {
        path: path.to_owned(),
        index,
        x: a.data[2 * index],
        z: a.data[2 * index + 1],
        reason: reason.to_owned(),
    };
    let points = a
        .data
        .chunks_exact(2)
        .enumerate()
        .map(|(index, xz)| {
            let (x, z) = (xz[0], xz[1]);
            let bad = |reason: &str| bad_at(index, reason);
            if !(x.is_finite() && z.is_finite()) {
                return Err(bad("not a finite number"));
            }
            let (gx, gz) = ((x / step).round(), (z / step).round());
            if (gx * step - x).abs() > 0.01 || (gz * step - z).abs() > 0.01 {
                return Err(bad(&format!("not on the {step} m grid")));
            }
            if gx.abs() > 1e6 || gz.abs() > 1e6 {
                return Err(bad("too far from the origin"));
            }
            Ok(GridPoint {
                x: gx as i32,
                z: gz as i32,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    // What `Grid::new` would refuse, reported here with the file and the point.
    let mut first = HashMap::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        if let Some(j) = first.insert(*p, i) {
            return Err(bad_at(i, &format!("repeats point {j}")));
        }
    }
    let (lo_x, hi_x, lo_z, hi_z) = points.iter().fold(
        (i64::MAX, i64::MIN, i64::MAX, i64::MIN),
        |(a, b, c, d), p| {
            let (x, z) = (i64::from(p.x), i64::from(p.z));
            (a.min(x), b.max(x), c.min(z), d.max(z))
        },
    );
    let cells = (hi_x - lo_x + 1).saturating_mul(hi_z - lo_z + 1);
    if cells > crate::MAX_GRID_CELLS as i64 {
        // Name the point farthest from the first one.
        let p0 = points[0];
        let far = points
            .iter()
            .enumerate()
            .max_by_key(|(_, p)| {
                (i64::from(p.x) - i64::from(p0.x)).abs() + (i64::from(p.z) - i64::from(p0.z)).abs()
            })
            .map_or(0, |(i, _)| i);
        return Err(bad_at(
            far,
            &format!(
                "the points span {cells} cells of the grid, more than {}",
                crate::MAX_GRID_CELLS
            ),
        ));
    }
    Ok(points)
}

/// Reads an AI2-THOR `metadata["objects"]` dump: a JSON list of object dicts, or an
/// `objectId -> object` map.
///
/// # Errors
/// [`Error::Io`], [`Error::Json`] (truncated or invalid JSON), [`Error::MissingField`],
/// [`Error::InvalidField`], [`Error::NonFinite`] (`NaN`/`Infinity`) and
/// [`Error::UnknownObjectType`], each naming the file, object and field.
pub fn load_objects(path: &Path, assets: Option<&AssetDb>) -> Result<Vec<SceneObject>> {
    let text = read_text(path)?;
    parse_objects(&text, path, assets)
}

/// Parses the text of a metadata dump; `path` names it in errors. See [`load_objects`].
///
/// # Errors
/// As [`load_objects`].
pub fn parse_objects(
    text: &str,
    path: &Path,
    assets: Option<&AssetDb>,
) -> Result<Vec<SceneObject>> {
    let v = parse_json(text, path)?;
    let raw: Vec<(String, &Value)> = match &v {
        Value::Array(list) => list
            .iter()
            .enumerate()
            .map(|(i, o)| (format!("#{i}"), o))
            .collect(),
        Value::Object(map) => map.iter().map(|(k, o)| (k.clone(), o)).collect(),
        _ => {
            return Err(invalid(
                path,
                "(top level)",
                "",
                "expected a list of objects or an objectId -> object map",
            ));
        }
    };
    let mut objects = Vec::with_capacity(raw.len());
    let mut parent_ids = Vec::with_capacity(raw.len());
    for (fallback, o) in raw {
        let (obj, parents) = parse_object(o, path, &fallback, assets)?;
        objects.push(obj);
        parent_ids.push(parents);
    }
    let index: HashMap<&str, usize> = objects
        .iter()
        .enumerate()
        .map(|(i, o)| (o.id.as_str(), i))
        .collect();
    if index.len() != objects.len() {
        let mut seen = std::collections::HashSet::new();
        let dup = objects
            .iter()
            .find(|o| !seen.insert(o.id.as_str()))
            .map(|o| o.id.clone())
            .unwrap_or_default();
        return Err(invalid(path, &dup, "objectId", "appears twice"));
    }
    let resolved: Vec<Vec<usize>> = parent_ids
        .iter()
        .zip(&objects)
        .map(|(ps, o)| {
            ps.iter()
                .map(|p| {
                    index.get(p.as_str()).copied().ok_or_else(|| {
                        invalid(
                            path,
                            &o.id,
                            "parentReceptacles",
                            &format!("unknown objectId `{p}`"),
                        )
                    })
                })
                .collect::<Result<Vec<usize>>>()
        })
        .collect::<Result<_>>()?;
    for (o, ps) in objects.iter_mut().zip(resolved) {
        o.parents = ps;
    }
    Ok(objects)
}

fn parse_object(
    o: &Value,
    path: &Path,
    fallback: &str,
    assets: Option<&AssetDb>,
) -> Result<(SceneObject, Vec<String>)> {
    if !o.is_object() {
        return Err(invalid(path, fallback, "", "expected a JSON object"));
    }
    let id = match o.get("objectId") {
        Some(Value::String(s)) => s.clone(),
        Some(Value::Null) | None if !fallback.starts_with('#') => fallback.to_owned(),
        Some(Value::Null) | None => {
            return Err(Error::MissingField {
                path: path.to_owned(),
                object: fallback.to_owned(),
                field: "objectId".into(),
            });
        }
        Some(_) => return Err(invalid(path, fallback, "objectId", "expected a string")),
    };
    let ctx = Ctx { path, object: id };
    let type_name = ctx.string(o, "objectType")?;
    let object_type = ObjectType::from_name(type_name).ok_or_else(|| Error::UnknownObjectType {
        path: path.to_owned(),
        object: ctx.object.clone(),
        name: type_name.to_owned(),
    })?;
    let position = Point3::from(ctx.vec3(ctx.get(o, "position")?, "position")?);
    let rotation = ctx.vec3(ctx.get(o, "rotation")?, "rotation")?;
    let bb = ctx.get(o, "axisAlignedBoundingBox")?;
    let center = ctx.vec3(
        ctx.field(bb, "axisAlignedBoundingBox", "center")?,
        "axisAlignedBoundingBox.center",
    )?;
    let size = ctx.vec3(
        ctx.field(bb, "axisAlignedBoundingBox", "size")?,
        "axisAlignedBoundingBox.size",
    )?;
    if size.iter().any(|s| *s < 0.0) {
        return Err(invalid(
            path,
            &ctx.object,
            "axisAlignedBoundingBox.size",
            "negative size",
        ));
    }
    let aabb = Aabb::new(Point3::from(center), size);
    let receptacle = ctx.boolean(o, "receptacle")?;
    let pickupable = ctx.boolean(o, "pickupable")?;
    let asset_id = match o.get("assetId") {
        Some(Value::String(s)) if !s.is_empty() => Some(s.clone()),
        _ => None,
    };
    let sim_visible = match o.get("visible") {
        Some(Value::Bool(b)) => Some(*b),
        Some(Value::Null) | None => None,
        Some(_) => return Err(invalid(path, &ctx.object, "visible", "expected a boolean")),
    };
    let sim_distance = match o.get("distance") {
        Some(Value::Null) | None => None,
        Some(v) => Some(ctx.number(v, "distance")?),
    };
    let parents = match o.get("parentReceptacles") {
        Some(Value::Null) | None => Vec::new(),
        Some(Value::Array(list)) => list
            .iter()
            .map(|p| {
                p.as_str().map(str::to_owned).ok_or_else(|| {
                    invalid(path, &ctx.object, "parentReceptacles", "expected strings")
                })
            })
            .collect::<Result<_>>()?,
        Some(_) => {
            return Err(invalid(
                path,
                &ctx.object,
                "parentReceptacles",
                "expected a list of objectIds",
            ));
        }
    };
    let obb = oriented_box(o, &ctx, &aabb, rotation.y, asset_id.as_deref(), assets)?;
    Ok((
        SceneObject {
            id: ctx.object,
            object_type,
            asset_id,
            position,
            rotation,
            aabb,
            obb,
            parents: Vec::new(),
            receptacle,
            pickupable,
            sim_visible,
            sim_distance,
        },
        parents,
    ))
}

/// The oriented box of an object (see [`ObbSource`]).
fn oriented_box(
    o: &Value,
    ctx: &Ctx<'_>,
    aabb: &Aabb,
    yaw: f32,
    asset_id: Option<&str>,
    assets: Option<&AssetDb>,
) -> Result<Option<OrientedBox>> {
    match o.get("objectOrientedBoundingBox") {
        Some(Value::Null) | None => {}
        Some(obb) => {
            let field = "objectOrientedBoundingBox.cornerPoints";
            let corners = ctx.field(obb, "objectOrientedBoundingBox", "cornerPoints")?;
            let Value::Array(list) = corners else {
                return Err(invalid(ctx.path, &ctx.object, field, "expected a list"));
            };
            if list.len() != 8 {
                return Err(invalid(
                    ctx.path,
                    &ctx.object,
                    field,
                    &format!("expected 8 corners, found {}", list.len()),
                ));
            }
            let mut pts = [Point3::origin(); 8];
            for (i, c) in list.iter().enumerate() {
                let f = format!("{field}[{i}]");
                let Value::Array(xyz) = c else {
                    return Err(invalid(ctx.path, &ctx.object, &f, "expected [x, y, z]"));
                };
                if xyz.len() != 3 {
                    return Err(invalid(ctx.path, &ctx.object, &f, "expected [x, y, z]"));
                }
                pts[i] = Point3::new(
                    ctx.number(&xyz[0], &f)?,
                    ctx.number(&xyz[1], &f)?,
                    ctx.number(&xyz[2], &f)?,
                );
            }
            // Corner sets that are not a box (rare, thin objects) fall back to the AABB.
            return Ok(Obb::from_corners(&pts).map(|obb| OrientedBox {
                obb,
                source: ObbSource::Simulator,
            }));
        }
    }
    // Furniture: only worth an oriented box when turned off the axes.
    let off_axis = {
        let r = yaw.rem_euclid(90.0);
        r.min(90.0 - r) > 1.0
    };
    if !off_axis {
        return Ok(None);
    }
    let from_db = asset_id
        .and_then(|a| assets.and_then(|db| db.size(a)))
        .map(|size| Obb::from_yaw(aabb.center, size, yaw))
        .filter(|obb| {
            // Accept the database size only when the turned box explains the simulator's AABB
            // (assets can be scaled in a scene).
            let s = obb.aabb().size;
            (s.x - aabb.size.x).abs() <= 0.1 * aabb.size.x.max(0.05)
                && (s.z - aabb.size.z).abs() <= 0.1 * aabb.size.z.max(0.05)
        });
    if let Some(obb) = from_db {
        return Ok(Some(OrientedBox {
            obb,
            source: ObbSource::AssetDatabase,
        }));
    }
    Ok(solve_yawed_size(aabb, yaw).map(|size| OrientedBox {
        obb: Obb::from_yaw(aabb.center, size, yaw),
        source: ObbSource::Solved,
    }))
}

/// Solves the unrotated footprint (a, b) from an AABB footprint (sx, sz) and a yaw:
/// `sx = a|cos| + b|sin|`, `sz = a|sin| + b|cos|`. `None` near 45° (ill-conditioned) or when
/// the solution is not positive.
fn solve_yawed_size(aabb: &Aabb, yaw_deg: f32) -> Option<Vector3<f32>> {
    let (s, c) = yaw_deg.to_radians().sin_cos();
    let (s, c) = (s.abs(), c.abs());
    let det = c * c - s * s;
    if det.abs() < 0.2 {
        return None;
    }
    let a = (aabb.size.x * c - aabb.size.z * s) / det;
    let b = (aabb.size.z * c - aabb.size.x * s) / det;
    (a > 0.01 && b > 0.01).then(|| Vector3::new(a, aabb.size.y, b))
}

/// Writes objects back as an AI2-THOR `metadata["objects"]` list (the fields this loader
/// reads), so scenes edited or generated in Rust can be saved and loaded again.
///
/// Parent indices become `parentReceptacles` objectIds; simulator oriented boxes become
/// `objectOrientedBoundingBox.cornerPoints` (other oriented boxes are derived data and are
/// rebuilt on load).
///
/// # Panics
/// When a parent index is not an index into `objects`.
pub fn objects_to_json(objects: &[SceneObject]) -> Value {
    let v3 = |v: &Vector3<f32>| serde_json::json!({"x": v.x, "y": v.y, "z": v.z});
    let list = objects
        .iter()
        .map(|o| {
            let obb = match &o.obb {
                Some(OrientedBox {
                    obb,
                    source: ObbSource::Simulator,
                }) => {
                    let c = obb.corners();
                    // AI2-THOR's corner order: 0 and its neighbours 1, 3, 4 (see Obb::from_corners).
                    let order = [0usize, 1, 3, 2, 4, 5, 7, 6];
                    let pts: Vec<Value> = order
                        .iter()
                        .map(|&i| serde_json::json!([c[i].x, c[i].y, c[i].z]))
                        .collect();
                    serde_json::json!({ "cornerPoints": pts })
                }
                _ => Value::Null,
            };
            let parents: Vec<&str> = o.parents.iter().map(|&p| objects[p].id.as_str()).collect();
            serde_json::json!({
                "objectId": o.id,
                "objectType": o.object_type.name(),
                "assetId": o.asset_id.clone().unwrap_or_default(),
                "position": v3(&o.position.coords),
                "rotation": v3(&o.rotation),
                "axisAlignedBoundingBox": {"center": v3(&o.aabb.center.coords), "size": v3(&o.aabb.size)},
                "objectOrientedBoundingBox": obb,
                "parentReceptacles": if parents.is_empty() { Value::Null } else { serde_json::json!(parents) },
                "receptacle": o.receptacle,
                "pickupable": o.pickupable,
                "visible": o.sim_visible,
                "distance": o.sim_distance,
            })
        })
        .collect();
    Value::Array(list)
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

fn parse_json(text: &str, path: &Path) -> Result<Value> {
    let text = sanitize_nonfinite(text);
    serde_json::from_str(&text).map_err(|e| Error::Json {
        path: path.to_owned(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })
}

/// Rewrites the bare `NaN`, `Infinity` and `-Infinity` tokens that Python's `json` writes
/// (outside strings) into a marker string, so they parse and are reported as
/// [`Error::NonFinite`] with their field instead of as a syntax error.
fn sanitize_nonfinite(text: &str) -> Cow<'_, str> {
    if !text.contains("NaN") && !text.contains("Infinity") {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 64);
    let bytes = text.as_bytes();
    let (mut i, mut in_string, mut escaped) = (0, false, false);
    let mut last = 0;
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            if escaped {
                escaped = false;
            } else if b == b'\\' {
                escaped = true;
            } else if b == b'"' {
                in_string = false;
            }
            i += 1;
            continue;
        }
        if b == b'"' {
            in_string = true;
            i += 1;
            continue;
        }
        let rest = &text[i..];
        let token = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|t| rest.starts_with(t));
        if let Some(t) = token {
            out.push_str(&text[last..i]);
            out.push('"');
            out.push_str(NONFINITE);
            out.push('"');
            i += t.len();
            last = i;
        } else {
            i += 1;
        }
    }
    out.push_str(&text[last..]);
    Cow::Owned(out)
}

fn invalid(path: &Path, object: &str, field: &str, reason: &str) -> Error {
    Error::InvalidField {
        path: path.to_owned(),
        object: object.to_owned(),
        field: field.to_owned(),
        reason: reason.to_owned(),
    }
}

/// Field accessors that name the file and object in their errors.
struct Ctx<'a> {
    path: &'a Path,
    object: String,
}

impl Ctx<'_> {
    fn missing(&self, field: &str) -> Error {
        Error::MissingField {
            path: self.path.to_owned(),
            object: self.object.clone(),
            field: field.to_owned(),
        }
    }

    fn get<'v>(&self, o: &'v Value, field: &str) -> Result<&'v Value> {
        match o.get(field) {
            None | Some(Value::Null) => Err(self.missing(field)),
            Some(v) => Ok(v),
        }
    }

    fn field<'v>(&self, o: &'v Value, parent: &str, field: &str) -> Result<&'v Value> {
        match o.get(field) {
            None | Some(Value::Null) => Err(self.missing(&format!("{parent}.{field}"))),
            Some(v) => Ok(v),
        }
    }

    fn string<'v>(&self, o: &'v Value, field: &str) -> Result<&'v str> {
        self.get(o, field)?
            .as_str()
            .ok_or_else(|| invalid(self.path, &self.object, field, "expected a string"))
    }

    fn boolean(&self, o: &Value, field: &str) -> Result<bool> {
        self.get(o, field)?
            .as_bool()
            .ok_or_else(|| invalid(self.path, &self.object, field, "expected true or false"))
    }

    fn number(&self, v: &Value, field: &str) -> Result<f32> {
        match v {
            Value::Number(n) => {
                let x = n.as_f64().unwrap_or(f64::NAN) as f32;
                if x.is_finite() {
                    Ok(x)
                } else {
                    Err(Error::NonFinite {
                        path: self.path.to_owned(),
                        object: self.object.clone(),
                        field: field.to_owned(),
                    })
                }
            }
            Value::String(s) if s == NONFINITE => Err(Error::NonFinite {
                path: self.path.to_owned(),
                object: self.object.clone(),
                field: field.to_owned(),
            }),
            Value::Null => Err(self.missing(field)),
            _ => Err(invalid(self.path, &self.object, field, "expected a number")),
        }
    }

    fn vec3(&self, v: &Value, field: &str) -> Result<Vector3<f32>> {
        if !v.is_object() {
            return Err(invalid(
                self.path,
                &self.object,
                field,
                "expected {x, y, z}",
            ));
        }
        let c = |k: &str| -> Result<f32> {
            let f = format!("{field}.{k}");
            match v.get(k) {
                None => Err(self.missing(&f)),
                Some(x) => self.number(x, &f),
            }
        };
        Ok(Vector3::new(c("x")?, c("y")?, c("z")?))
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;

    use super::*;

    fn obj(id: &str, ty: &str, parents: &str) -> String {
        format!(
            r#"{{"objectId": "{id}", "objectType": "{ty}", "position": {{"x": 1.0, "y": 0.5, "z": -1.0}},
            "rotation": {{"x": 0, "y": 0, "z": 0}},
            "axisAlignedBoundingBox": {{"center": {{"x": 1.0, "y": 0.5, "z": -1.0}}, "size": {{"x": 0.2, "y": 0.4, "z": 0.2}}}},
            "objectOrientedBoundingBox": null, "parentReceptacles": {parents},
            "receptacle": false, "pickupable": true, "visible": true, "distance": 1.5}}"#
        )
    }

    fn p() -> &'static Path {
        Path::new("objects.json")
    }

    #[test]
    fn list_and_map_forms_load_alike() {
        let a = obj("Apple|1", "Apple", r#"["CounterTop|1"]"#);
        let c = obj("CounterTop|1", "CounterTop", "null");
        let list = format!("[{a}, {c}]");
        let map = format!(r#"{{"Apple|1": {a}, "CounterTop|1": {c}}}"#);
        let l = parse_objects(&list, p(), None).unwrap();
        let m = parse_objects(&map, p(), None).unwrap();
        assert_eq!(l, m);
        assert_eq!(l[0].object_type, ObjectType::Apple);
        assert_eq!(l[0].parents, vec![1]);
        assert_eq!(l[0].sim_visible, Some(true));
        assert_relative_eq!(l[0].sim_distance.unwrap(), 1.5);
        assert_relative_eq!(l[0].aabb.size.y, 0.4);
    }

    #[test]
    fn map_keys_stand_in_for_a_missing_object_id() {
        let a = obj("X", "Apple", "null").replace(r#""objectId": "X", "#, "");
        let m = parse_objects(&format!(r#"{{"Apple|7": {a}}}"#), p(), None).unwrap();
        assert_eq!(m[0].id, "Apple|7");
        let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
        assert!(
            matches!(err, Error::MissingField { ref field, ref object, .. } if field == "objectId" && object == "#0"),
            "{err}"
        );
    }

    #[test]
    fn truncated_json_is_a_json_error() {
        let a = obj("Apple|1", "Apple", "null");
        let text = format!("[{a}]");
        let err = parse_objects(&text[..text.len() / 2], p(), None).unwrap_err();
        assert!(matches!(err, Error::Json { .. }), "{err}");
        assert!(err.to_string().contains("objects.json"));
    }

    #[test]
    fn missing_fields_are_named() {
        let a = obj("Apple|1", "Apple", "null").replace(
            r#""size": {"x": 0.2, "y": 0.4, "z": 0.2}"#,
            r#""size": {"x": 0.2, "z": 0.2}"#,
        );
        let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
        match err {
            Error::MissingField { object, field, .. } => {
                assert_eq!(object, "Apple|1");
                assert_eq!(field, "axisAlignedBoundingBox.size.y");
            }
            e => panic!("unexpected {e}"),
        }
        let a = obj("Apple|1", "Apple", "null").replace(r#""pickupable": true,"#, "");
        let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
        assert!(matches!(err, Error::MissingField { ref field, .. } if field == "pickupable"));
    }

    #[test]
    fn nan_coordinates_are_non_finite_errors() {
        let a = obj("Apple|1", "Apple", "null")
            .replace(r#""position": {"x": 1.0"#, r#""position": {"x": NaN"#);
        let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
        assert!(
            matches!(err, Error::NonFinite { ref field, ref object, .. } if field == "position.x" && object == "Apple|1"),
            "{err}"
        );
        // "NaN" inside a string is left alone.
        let a = obj("NaN|Infinity", "Apple", "null");
        assert_eq!(
            parse_objects(&format!("[{a}]"), p(), None).unwrap()[0].id,
            "NaN|Infinity"
        );
        let a = obj("Apple|1", "Apple", "null")
            .replace(r#""distance": 1.5"#, r#""distance": -Infinity"#);
        assert!(matches!(
            parse_objects(&format!("[{a}]"), p(), None),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn unknown_types_and_parents_are_typed_errors() {
        let a = obj("Robot|1", "Robot", "null");
        let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
        assert!(matches!(err, Error::UnknownObjectType { ref name, .. } if name == "Robot"));
        let a = obj("Apple|1", "Apple", r#"["Nowhere|1"]"#);
        let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
        assert!(
            matches!(err, Error::InvalidField { ref field, .. } if field == "parentReceptacles"),
            "{err}"
        );
        let err = parse_objects("42", p(), None).unwrap_err();
        assert!(matches!(err, Error::InvalidField { .. }));
        let a = obj("Apple|1", "Apple", "null");
        let err = parse_objects(&format!("[{a}, {a}]"), p(), None).unwrap_err();
        assert!(matches!(err, Error::InvalidField { ref field, .. } if field == "objectId"));
    }

    #[test]
    fn wrong_json_types_are_invalid_fields() {
        let a = obj("Apple|1", "Apple", "null")
            .replace(r#""receptacle": false"#, r#""receptacle": "no""#);
        let err = parse_objects(&format!("[{a}]"), p(), None).unwrap_err();
        assert!(matches!(err, Error::InvalidField { ref field, .. } if field == "receptacle"));
    }

    #[test]
    fn yawed_furniture_gets_a_solved_box() {
        // A 2 x 1 footprint turned by 30°: AABB = (2c + s, 2s + c).
        let (s, c) = 30f32.to_radians().sin_cos();
        let aabb = Aabb::new(
            Point3::origin(),
            Vector3::new(2.0 * c + s, 1.0, 2.0 * s + c),
        );
        let size = solve_yawed_size(&aabb, 30.0).unwrap();
        assert_relative_eq!(size.x, 2.0, epsilon = 1e-4);
        assert_relative_eq!(size.z, 1.0, epsilon = 1e-4);
        assert!(solve_yawed_size(&aabb, 45.0).is_none());
    }

    #[test]
    fn layout_points_snap_and_reject() {
        let a = npy::Array2 {
            rows: 2,
            cols: 2,
            data: vec![1.5, -2.0, 0.25, 0.0],
        };
        let pts = layout_points(&a, p(), 0.25).unwrap();
        assert_eq!(
            pts,
            vec![GridPoint { x: 6, z: -8 }, GridPoint { x: 1, z: 0 }]
        );
        let off = npy::Array2 {
            rows: 1,
            cols: 2,
            data: vec![0.1, 0.0],
        };
        assert!(matches!(
            layout_points(&off, p(), 0.25),
            Err(Error::BadPoint { index: 0, .. })
        ));
        let nan = npy::Array2 {
            rows: 1,
            cols: 2,
            data: vec![f64::NAN, 0.0],
        };
        assert!(matches!(
            layout_points(&nan, p(), 0.25),
            Err(Error::BadPoint { .. })
        ));
        let wide = npy::Array2 {
            rows: 1,
            cols: 3,
            data: vec![0.0; 3],
        };
        assert!(matches!(
            layout_points(&wide, p(), 0.25),
            Err(Error::NpyShape { .. })
        ));
    }

    #[test]
    fn repeated_and_far_flung_layout_points_name_the_file_and_point() {
        let twice = npy::Array2 {
            rows: 3,
            cols: 2,
            data: vec![0.0, 0.0, 0.25, 0.0, 0.0, 0.0],
        };
        let err = layout_points(&twice, Path::new("x-layout.npy"), 0.25).unwrap_err();
        assert!(
            matches!(err, Error::BadPoint { index: 2, ref reason, .. } if reason.contains("repeats point 0")),
            "{err}"
        );
        assert!(err.to_string().contains("x-layout.npy"));
        let far = npy::Array2 {
            rows: 3,
            cols: 2,
            data: vec![0.0, 0.0, 0.25, 0.0, 200_000.0, -200_000.0],
        };
        let err = layout_points(&far, Path::new("x-layout.npy"), 0.25).unwrap_err();
        assert!(
            matches!(err, Error::BadPoint { index: 2, ref reason, .. } if reason.contains("cells")),
            "{err}"
        );
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, ..Default::default() })]
        /// Grid points written as an ALFRED-style `(K, 2)` float64 layout in metres load back
        /// as the same points in the same order, through the file.
        #[test]
        fn layouts_round_trip_through_npy_files(
            cells in proptest::collection::btree_set((-40i32..40, -40i32..40), 1..60),
            shuffle in proptest::collection::vec(proptest::prelude::any::<usize>(), 60),
        ) {
            let mut pts: Vec<GridPoint> = cells.into_iter().map(|(x, z)| GridPoint { x, z }).collect();
            for (i, s) in shuffle.iter().enumerate().take(pts.len()) {
                let j = s % pts.len();
                pts.swap(i, j);
            }
            let data: Vec<f64> = pts.iter().flat_map(|p| [f64::from(p.x) * 0.25, f64::from(p.z) * 0.25]).collect();
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("Mine-layout.npy");
            std::fs::write(&path, npy::encode_2d(pts.len(), 2, &data)).unwrap();
            let back = load_layout(&path, 0.25).unwrap();
            proptest::prop_assert_eq!(&back, &pts);
            let g = Grid::new(0.25, back).unwrap();
            for (i, p) in pts.iter().enumerate() {
                proptest::prop_assert_eq!(g.index_of(p.x, p.z), Some(i));
            }
        }
    }

    fn arb_object(i: usize) -> impl proptest::strategy::Strategy<Value = SceneObject> {
        use proptest::prelude::*;
        let coord = -5.0f32..5.0;
        (
            0..ObjectType::ALL.len(),
            (coord.clone(), 0.0f32..2.5, coord.clone()),
            (0.01f32..2.0, 0.01f32..2.0, 0.01f32..2.0),
            0.0f32..360.0,
            any::<(bool, bool, Option<bool>)>(),
            prop::option::of(0.0f32..10.0),
        )
            .prop_map(
                move |(t, (x, y, z), (sx, sy, sz), yaw, (rec, pick, vis), dist)| {
                    let object_type = ObjectType::ALL[t];
                    SceneObject {
                        id: format!("{}|{i}", object_type.name()),
                        object_type,
                        asset_id: None,
                        position: Point3::new(x, y, z),
                        rotation: Vector3::new(0.0, yaw, 0.0),
                        aabb: Aabb::new(Point3::new(x, y, z), Vector3::new(sx, sy, sz)),
                        obb: pick.then(|| OrientedBox {
                            obb: Obb::from_yaw(Point3::new(x, y, z), Vector3::new(sx, sy, sz), yaw),
                            source: ObbSource::Simulator,
                        }),
                        parents: Vec::new(),
                        receptacle: rec,
                        pickupable: pick,
                        sim_visible: vis,
                        sim_distance: dist,
                    }
                },
            )
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, ..Default::default() })]
        #[test]
        fn export_then_load_round_trips(
            objs in (arb_object(0), arb_object(1), arb_object(2)),
            parent in proptest::option::of(0usize..3),
        ) {
            let mut objects = vec![objs.0, objs.1, objs.2];
            if let Some(p) = parent {
                objects[(p + 1) % 3].parents = vec![p];
            }
            let text = serde_json::to_string(&objects_to_json(&objects)).unwrap();
            let back = parse_objects(&text, p(), None).unwrap();
            proptest::prop_assert_eq!(back.len(), 3);
            for (a, b) in objects.iter().zip(&back) {
                proptest::prop_assert_eq!(&a.id, &b.id);
                proptest::prop_assert_eq!(a.object_type, b.object_type);
                proptest::prop_assert_eq!(&a.parents, &b.parents);
                proptest::prop_assert_eq!((a.receptacle, a.pickupable, a.sim_visible), (b.receptacle, b.pickupable, b.sim_visible));
                proptest::prop_assert!((a.aabb.center - b.aabb.center).norm() < 1e-5);
                proptest::prop_assert!((a.aabb.size - b.aabb.size).norm() < 1e-5);
                match (&a.obb, &b.obb) {
                    (Some(x), Some(y)) => {
                        proptest::prop_assert!((x.obb.center - y.obb.center).norm() < 1e-4);
                        for c in x.obb.corners() {
                            proptest::prop_assert!(y.obb.contains(&c, 1e-3));
                        }
                    }
                    // Derived boxes of turned furniture are rebuilt on load.
                    (None, None | Some(OrientedBox { source: ObbSource::Solved | ObbSource::AssetDatabase, .. })) => {}
                    (x, y) => proptest::prop_assert!(false, "obb mismatch {:?} vs {:?}", x, y),
                }
            }
        }
    }

    #[test]
    fn discovery_reports_where_it_looked() {
        let dir = tempfile::tempdir().unwrap();
        let err = DataDir::new(dir.path()).unwrap_err();
        assert!(matches!(err, Error::NoData { .. }));
        assert!(err.to_string().contains("OBJNAV_DATA_DIR"));
    }
}

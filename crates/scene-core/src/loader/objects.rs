//! AI2-THOR `metadata["objects"]` dumps: parsing objects (with their receptacle links and
//! oriented boxes) and writing them back.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Point3, Vector3};
use serde_json::Value;

use super::AssetDb;
use super::json::{Ctx, invalid, parse_json, read_text};
use crate::{Aabb, Error, Obb, ObbSource, ObjectType, OrientedBox, Result, SceneObject};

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
    let parents = parent_ids(o, &ctx)?;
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

/// The objectIds of an object's `parentReceptacles` (none when absent or null).
fn parent_ids(o: &Value, ctx: &Ctx<'_>) -> Result<Vec<String>> {
    match o.get("parentReceptacles") {
        Some(Value::Null) | None => Ok(Vec::new()),
        Some(Value::Array(list)) => list
            .iter()
            .map(|p| {
                p.as_str().map(str::to_owned).ok_or_else(|| {
                    invalid(
                        ctx.path,
                        &ctx.object,
                        "parentReceptacles",
                        "expected strings",
                    )
                })
            })
            .collect(),
        Some(_) => Err(invalid(
            ctx.path,
            &ctx.object,
            "parentReceptacles",
            "expected a list of objectIds",
        )),
    }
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
pub(super) fn solve_yawed_size(aabb: &Aabb, yaw_deg: f32) -> Option<Vector3<f32>> {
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

//! Objects of a scene, as AI2-THOR's metadata describes them.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::{Aabb, Obb, ObjectType};

/// Where an object's oriented box came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObbSource {
    /// AI2-THOR's `objectOrientedBoundingBox` (pickupable objects).
    Simulator,
    /// The asset database's unrotated size turned by the object's `rotation.y`.
    AssetDatabase,
    /// The unrotated size solved from the axis-aligned box and `rotation.y` (when the asset is
    /// not in the database).
    Solved,
}

/// An oriented box with its provenance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrientedBox {
    /// The box.
    pub obb: Obb,
    /// Where it came from.
    pub source: ObbSource,
}

/// One object of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneObject {
    /// AI2-THOR's `objectId`, e.g. `Apple|-00.47|+01.15|+00.48`.
    pub id: String,
    /// Its type.
    pub object_type: ObjectType,
    /// `assetId`, when the metadata has one.
    pub asset_id: Option<String>,
    /// The pivot (`position`), not the box centre.
    pub position: Point3<f32>,
    /// Euler rotation in degrees (`rotation`).
    pub rotation: Vector3<f32>,
    /// Axis-aligned box (`axisAlignedBoundingBox`).
    pub aabb: Aabb,
    /// Oriented box where the data allows one (see [`ObbSource`]).
    pub obb: Option<OrientedBox>,
    /// Indices (into [`crate::Scene::objects`]) of the receptacles the object rests in or on.
    pub parents: Vec<usize>,
    /// Whether objects can be placed in or on it.
    pub receptacle: bool,
    /// Whether the agent could pick it up.
    pub pickupable: bool,
    /// AI2-THOR's own `visible` flag at the scene's default start pose, when recorded.
    pub sim_visible: Option<bool>,
    /// AI2-THOR's `distance` from the default start pose to the object, when recorded.
    pub sim_distance: Option<f32>,
}

impl SceneObject {
    /// The tightest box known for the object: the oriented box if any, else the axis-aligned
    /// one (as an unrotated oriented box).
    pub fn best_box(&self) -> Obb {
        match &self.obb {
            Some(o) => o.obb,
            None => Obb {
                center: self.aabb.center,
                rotation: nalgebra::Rotation3::identity(),
                half_extents: self.aabb.size * 0.5,
            },
        }
    }
}

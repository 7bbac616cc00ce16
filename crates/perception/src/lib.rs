//! Perception for objnav: what the agent sees from every state of an iTHOR scene.
//!
//! - [`BoxScene`] and [`Camera`]: ray casting depth (metres along the camera's forward axis)
//!   and instance frames ([`Frame`]) against the scene's boxes and a room shell;
//! - [`Sensor`]: from a pose to an [`ObservationBuf`]: per-object [`Detection`]s (pixel box,
//!   pixel count, mean depth over the box and over the object, distances), AI2-THOR-style
//!   visibility ([`visibility`]), the 7×7 semantic feature map and MJOLNIR's object context
//!   ([`observation`] documents the layouts);
//! - [`PreparedScene`]: every state rendered once, stored in a checksummed binary file, and
//!   looked up as a borrowed [`Observation`] without allocating (the training hot path);
//! - [`vocab::Vocabulary`]: MJOLNIR's 101 graph nodes, mapped to AI2-THOR 5.0 types;
//! - [`noise`]: seeded depth and detector noise (off by default);
//! - [`calibrate`]: agreement with AI2-THOR's own `visible` flags;
//! - [`png`]: depth and instance pictures for people.
//!
//! The semantic feature map is an oracle encoding of the ground-truth instance image standing
//! in for the reference code's ResNet-18 features; it is not learned.
//!
//! ```no_run
//! use perception::{PerceptionConfig, PreparedScene, vocab::Vocabulary};
//! use scene_core::{DataDir, ObjectType, SceneId, Silent, StateId};
//!
//! let data = DataDir::new(ithor_data::shipped()?)?;
//! let scene = data.load_scene("FloorPlan1".parse::<SceneId>()?)?;
//! let vocab = Vocabulary::load(&data)?;
//! let cfg = PerceptionConfig::with_resolution(128);
//! let (prepared, _) = PreparedScene::load_or_build(
//!     std::path::Path::new("prepared"), &scene, &vocab, &cfg, &Silent)?;
//! let obs = prepared.observation(StateId(0));
//! let mut features = vec![0.0; perception::feature_channels(vocab.len()) * perception::CELLS];
//! obs.write_features(&mut features);
//! let goals = prepared.goal_states(ObjectType::Toaster);
//! let distances = prepared.graph().distances_to(goals);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A doctest that runs without data: render one box.
//!
//! ```
//! use perception::{BoxScene, Camera, Frame, is_object};
//! # use nalgebra::{Point3, Vector3};
//! # use scene_core::*;
//! # fn obj(id: &str, t: ObjectType, c: [f32; 3], s: [f32; 3]) -> SceneObject {
//! #     let aabb = Aabb::new(Point3::from(c), Vector3::from(s));
//! #     SceneObject { id: id.into(), object_type: t, asset_id: None, position: aabb.center,
//! #         rotation: Vector3::zeros(), aabb, obb: None, parents: vec![], receptacle: false,
//! #         pickupable: false, sim_visible: None, sim_distance: None }
//! # }
//! let scene = Scene {
//!     name: "Demo".into(), id: None, room_type: RoomType::Kitchen,
//!     objects: vec![
//!         obj("Floor", ObjectType::Floor, [0.0, -0.05, 0.0], [6.0, 0.1, 6.0]),
//!         obj("Fridge", ObjectType::Fridge, [0.0, 1.0, 2.0], [1.0, 2.0, 0.5]),
//!     ],
//!     floor: 0,
//!     grid: Grid::new(0.25, vec![GridPoint { x: 0, z: 0 }])?,
//! };
//! let boxes = BoxScene::new(&scene, 2.5)?;
//! let camera = Camera::look(Point3::new(0.0, 1.5, 0.0), 0.0, 0.0, 90.0, 64, 64);
//! let mut frame = Frame::new(64, 64);
//! boxes.render(&camera, &mut frame);
//! assert_eq!(frame.instance_at(32, 32), 1); // the fridge, straight ahead
//! assert!((frame.depth_at(32, 32) - 1.75).abs() < 1e-4);
//! assert!(!is_object(frame.instance_at(32, 63))); // the floor
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod calibrate;
mod camera;
mod config;
mod error;
mod hash;
pub mod noise;
pub mod observation;
pub mod png;
mod prepared;
mod render;
mod sensor;
#[cfg(test)]
mod testutil;
pub mod visibility;
pub mod vocab;

pub use camera::Camera;
pub use config::{PerceptionConfig, VisibilityRule};
pub use error::{Error, Fingerprint, PrepIssue, Result};
pub use observation::{CELLS, CONTEXT_COLS, Detection, GRID, Observation, feature_channels};
pub use prepared::{
    FORMAT_VERSION, Fingerprints, MAX_NODES, PreparedScene, Provenance, scene_fingerprint,
};
pub use render::{BoxScene, CEILING, FIRST_BACKGROUND, FLOOR, Frame, Hit, MISS, WALL, is_object};
pub use sensor::{ObservationBuf, Scratch, Sensor};
#[cfg(test)]
mod tests;

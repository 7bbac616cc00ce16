//! The scene model of objnav: AI2-THOR's iTHOR rooms as a navigable world.
//!
//! - [`ObjectType`]: the AI2-THOR object types by name; [`Target`]: what an episode looks for,
//!   one type or a [`TargetGroup`] of types (v1's `Lamp` = `DeskLamp` or `FloorLamp`);
//! - [`SceneObject`] and [`Scene`]: objects with axis-aligned and oriented boxes, receptacle
//!   links and the reachable 0.25 m [`Grid`];
//! - [`DataDir`]: loads the 120 real scenes (AI2-THOR metadata dumps and ALFRED layouts), or a
//!   user's own dump;
//! - [`RoomType`], [`SceneId`] and [`Split`]: room types from FloorPlan numbers and the named
//!   train/val/test splits;
//! - [`AgentState`], [`Action`] and [`step`]: the offline grid controller of the reference code
//!   (8 headings, diagonal moves, horizons 0/30);
//! - [`StateGraph`]: dense state indices, the transition table and multi-source BFS for SPL.
//!
//! Coordinates are Unity's: metres, y up, x and z on the floor; rotation 0° faces +z and 90°
//! faces +x. The agent stands at y ≈ 0.9 m with its camera 0.675 m higher ([`NavConfig`]).
//!
//! This crate knows nothing of rendering, rewards or neural networks.
//!
//! ```no_run
//! use scene_core::{DataDir, NavConfig, SceneId};
//! // The data shipped with objnav (crate `ithor-data`), or a folder of your own dumps.
//! let data = DataDir::new(ithor_data::shipped()?)?;
//! let scene = data.load_scene("FloorPlan201".parse::<SceneId>()?)?;
//! let graph = scene.state_graph(&NavConfig::default())?;
//! assert_eq!(graph.len(), scene.grid.len() * 16);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod geometry;
mod graph;
mod loader;
mod nav;
pub mod npy;
mod object;
mod object_type;
pub mod progress;
mod room;
mod scene;
#[cfg(feature = "test-support")]
pub mod strategies;
mod target;
pub mod temp;

pub use error::{Error, Result};
pub use geometry::{Aabb, Obb};
pub use graph::{Distances, StateGraph, StateId, geodesic_metres};
pub use loader::{
    AssetDb, DataDir, MAX_FLOOR_OFFSET, MAX_FLOOR_SIDE, MAX_OBJECT_SIZE, MIN_FLOOR_SIDE,
    OBJECT_MARGIN, layout_points, load_layout, load_objects, objects_to_json, parse_objects,
};
pub use nav::{
    Action, AgentState, DiagonalRule, Grid, GridPoint, MAX_GRID_CELLS, NUM_ACTIONS, NUM_MOVES,
    NavConfig, Pose, Rotation, Transition, step,
};
pub use object::{ObbSource, OrientedBox, SceneObject};
pub use object_type::{NUM_OBJECT_TYPES, ObjectType, UnknownObjectType};
pub use progress::{Progress, Silent};
pub use room::{RoomType, SceneId, Split, SplitPart};
pub use scene::{Scene, SceneSummary};
pub use target::{NUM_TARGET_GROUPS, NUM_TARGETS, Target, TargetGroup, UnknownTarget};

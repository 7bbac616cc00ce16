//! Agent states, actions and the transition rule of the offline grid controller
//! (docs/PROTOCOL.md §1.3).
//!
//! Coordinates follow Unity: y up, x and z span the floor. Rotation 0° faces +z, 90° faces +x
//! (clockwise seen from above). Horizon is the camera pitch in degrees, positive looking down.
mod config;
mod grid;
#[cfg(test)]
mod tests;

use std::fmt;
use std::str::FromStr;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

pub use config::{DiagonalRule, NavConfig};
pub use grid::{Grid, GridPoint, MAX_GRID_CELLS};

/// The six discrete actions, with the reference code's indices (`DONE_ACTION_INT = 5`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Action {
    /// Move 0.25 m along the heading (both axes at diagonal headings).
    MoveAhead = 0,
    /// Turn 45° to the left (−45°).
    RotateLeft = 1,
    /// Turn 45° to the right (+45°).
    RotateRight = 2,
    /// Tilt the camera up by one horizon step.
    LookUp = 3,
    /// Tilt the camera down by one horizon step.
    LookDown = 4,
    /// Declare that the target is in view; ends the episode.
    Done = 5,
}

/// Number of actions.
pub const NUM_ACTIONS: usize = 6;

/// Number of actions that move the agent in the state graph (all but [`Action::Done`]).
pub const NUM_MOVES: usize = 5;

impl Action {
    /// All actions by index.
    pub const ALL: [Action; NUM_ACTIONS] = [
        Action::MoveAhead,
        Action::RotateLeft,
        Action::RotateRight,
        Action::LookUp,
        Action::LookDown,
        Action::Done,
    ];

    /// The reference code's action index.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The action with this index.
    pub fn from_index(i: usize) -> Option<Action> {
        Action::ALL.get(i).copied()
    }

    /// AI2-THOR's name of the action.
    pub const fn name(self) -> &'static str {
        match self {
            Action::MoveAhead => "MoveAhead",
            Action::RotateLeft => "RotateLeft",
            Action::RotateRight => "RotateRight",
            Action::LookUp => "LookUp",
            Action::LookDown => "LookDown",
            Action::Done => "Done",
        }
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Action {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Action::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| Error::InvalidName {
                what: "action",
                name: s.to_owned(),
                expected: "MoveAhead, RotateLeft, RotateRight, LookUp, LookDown or Done",
            })
    }
}

/// A heading in steps of 45°: 0 is 0° (+z), 2 is 90° (+x), up to 7 (315°).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize,
)]
#[serde(try_from = "u32", into = "u32")]
pub struct Rotation(u8);

impl Rotation {
    /// Number of headings.
    pub const COUNT: usize = 8;

    /// The heading `steps` × 45° (taken modulo 8).
    pub const fn from_steps(steps: u32) -> Self {
        Rotation((steps % 8) as u8)
    }

    /// The heading of `degrees`, which must be a multiple of 45 (any sign).
    ///
    /// # Errors
    /// [`Error::Config`] when `degrees` is not a multiple of 45.
    pub fn from_degrees(degrees: i32) -> Result<Self> {
        if degrees % 45 != 0 {
            return Err(Error::Config(format!(
                "rotation {degrees}° is not a multiple of 45°"
            )));
        }
        Ok(Rotation(degrees.div_euclid(45).rem_euclid(8) as u8))
    }

    /// Steps of 45°, in `0..8`.
    pub const fn steps(self) -> usize {
        self.0 as usize
    }

    /// Degrees, in `{0, 45, ..., 315}`.
    pub const fn degrees(self) -> u32 {
        self.0 as u32 * 45
    }

    /// Turned left (−45°).
    pub const fn left(self) -> Self {
        Rotation((self.0 + 7) % 8)
    }

    /// Turned right (+45°).
    pub const fn right(self) -> Self {
        Rotation((self.0 + 1) % 8)
    }

    /// Grid displacement `(dx, dz)` of a MoveAhead at this heading.
    pub const fn step(self) -> (i32, i32) {
        match self.0 {
            0 => (0, 1),
            1 => (1, 1),
            2 => (1, 0),
            3 => (1, -1),
            4 => (0, -1),
            5 => (-1, -1),
            6 => (-1, 0),
            _ => (-1, 1),
        }
    }

    /// Whether the heading is diagonal (45°, 135°, ...).
    pub const fn is_diagonal(self) -> bool {
        self.0 % 2 == 1
    }
}

impl TryFrom<u32> for Rotation {
    type Error = Error;
    fn try_from(degrees: u32) -> Result<Self> {
        Rotation::from_degrees(
            i32::try_from(degrees)
                .map_err(|_| Error::Config(format!("rotation {degrees}° is out of range")))?,
        )
    }
}

impl From<Rotation> for u32 {
    fn from(r: Rotation) -> u32 {
        r.degrees()
    }
}

/// An agent state of the offline controller: grid cell, heading and camera horizon.
///
/// The grid cell is in units of the grid step (0.25 m): world x = `x` × step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct AgentState {
    /// Grid column (world x / step).
    pub x: i32,
    /// Grid row (world z / step).
    pub z: i32,
    /// Heading.
    pub rotation: Rotation,
    /// Camera horizon in degrees (0 level, positive down).
    pub horizon: i32,
}

impl AgentState {
    /// The reference code's string key, `"{x:.2f}|{z:.2f}|{rot}|{hor}"` in metres.
    pub fn key(&self, step: f32) -> String {
        format!(
            "{:.2}|{:.2}|{}|{}",
            self.x as f32 * step,
            self.z as f32 * step,
            self.rotation.degrees(),
            self.horizon
        )
    }
}

/// A continuous camera pose in the world, derived from an [`AgentState`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// The agent's position (its pivot, at agent height).
    pub position: Point3<f32>,
    /// Heading in degrees (0 = +z, 90 = +x).
    pub yaw_deg: f32,
    /// Camera horizon in degrees (positive looks down).
    pub horizon_deg: f32,
    /// Height of the camera above the agent's position.
    pub eye_offset: f32,
}

impl Pose {
    /// The camera's position.
    pub fn eye(&self) -> Point3<f32> {
        self.position + nalgebra::Vector3::new(0.0, self.eye_offset, 0.0)
    }
}

/// The result of applying an action to a state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    /// The state after the action (unchanged when it failed).
    pub state: AgentState,
    /// Whether the action succeeded (AI2-THOR's `lastActionSuccess`). Done always succeeds.
    pub success: bool,
}

/// Applies `action` to `state` on `grid` (docs/PROTOCOL.md §1.3).
///
/// Rotations always succeed; LookUp at the first horizon and LookDown at the last fail;
/// MoveAhead fails into an unreachable cell or where the diagonal rule forbids it. A failed
/// action leaves the state unchanged. Done changes nothing.
///
/// ```
/// use scene_core::{Action, AgentState, Grid, GridPoint, NavConfig, Rotation, step};
/// let grid = Grid::new(0.25, vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 0, z: 1 }]).unwrap();
/// let cfg = NavConfig::default();
/// let s = AgentState { x: 0, z: 0, rotation: Rotation::from_steps(0), horizon: 0 };
/// let t = step(&grid, &cfg, &s, Action::MoveAhead);
/// assert!(t.success);
/// assert_eq!((t.state.x, t.state.z), (0, 1));
/// assert!(!step(&grid, &cfg, &t.state, Action::MoveAhead).success);
/// assert!(!step(&grid, &cfg, &s, Action::LookUp).success);
/// ```
pub fn step(grid: &Grid, cfg: &NavConfig, state: &AgentState, action: Action) -> Transition {
    let fail = Transition {
        state: *state,
        success: false,
    };
    let ok = |s: AgentState| Transition {
        state: s,
        success: true,
    };
    match action {
        Action::Done => Transition {
            state: *state,
            success: true,
        },
        Action::RotateLeft => ok(AgentState {
            rotation: state.rotation.left(),
            ..*state
        }),
        Action::RotateRight => ok(AgentState {
            rotation: state.rotation.right(),
            ..*state
        }),
        Action::LookUp | Action::LookDown => {
            let Some(i) = cfg.horizon_index(state.horizon) else {
                return fail;
            };
            let j = if action == Action::LookUp {
                i.checked_sub(1)
            } else {
                Some(i + 1).filter(|j| *j < cfg.horizons.len())
            };
            match j {
                Some(j) => ok(AgentState {
                    horizon: cfg.horizons[j],
                    ..*state
                }),
                None => fail,
            }
        }
        Action::MoveAhead => {
            match grid.move_target(state.x, state.z, state.rotation, cfg.diagonal) {
                Some((x, z)) => ok(AgentState { x, z, ..*state }),
                None => fail,
            }
        }
    }
}

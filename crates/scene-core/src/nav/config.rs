//! Navigation settings: grid step, horizons, the diagonal-move rule and the agent's height.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::{AgentState, Pose};
use crate::{Error, Result};

/// What a diagonal MoveAhead needs besides a reachable target cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DiagonalRule {
    /// Only the target cell must be reachable (the move may squeeze between two blocked
    /// cells).
    Free,
    /// At least one of the two orthogonal neighbours on the way must be reachable: the agent
    /// may swing around one blocked corner, but not pass between two. The default.
    #[default]
    OneSide,
    /// Both orthogonal neighbours must be reachable (no corner cutting at all).
    BothSides,
}

/// Navigation settings: grid step, horizons, the diagonal rule and the agent's height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavConfig {
    /// Grid step in metres (0.25).
    pub grid_size: f32,
    /// Allowed horizons in degrees, ascending (default `[0, 30]`). LookUp moves to the previous
    /// one, LookDown to the next; at either end the action fails.
    pub horizons: Vec<i32>,
    /// The rule for diagonal moves past blocked cells.
    pub diagonal: DiagonalRule,
    /// Height of the agent's position above the floor (AI2-THOR: about 0.9 m).
    pub agent_y: f32,
    /// Height of the camera above the agent's position (AI2-THOR: about 0.675 m).
    pub eye_offset: f32,
}

impl Default for NavConfig {
    fn default() -> Self {
        NavConfig {
            grid_size: 0.25,
            horizons: vec![0, 30],
            diagonal: DiagonalRule::OneSide,
            agent_y: 0.9,
            eye_offset: 0.675,
        }
    }
}

impl NavConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::Config`] for a non-positive grid step, an empty, unsorted or repeated horizon
    /// list, or non-finite heights.
    pub fn validate(&self) -> Result<()> {
        if !(self.grid_size.is_finite() && self.grid_size > 0.0) {
            return Err(Error::Config(format!(
                "grid_size must be positive, got {}",
                self.grid_size
            )));
        }
        if self.horizons.is_empty() {
            return Err(Error::Config("horizons must not be empty".into()));
        }
        if self.horizons.windows(2).any(|w| w[0] >= w[1]) {
            return Err(Error::Config(format!(
                "horizons must be strictly ascending, got {:?}",
                self.horizons
            )));
        }
        if self.horizons.iter().any(|h| h.abs() > 90) {
            return Err(Error::Config(format!(
                "horizons must lie in [-90, 90], got {:?}",
                self.horizons
            )));
        }
        if !(self.agent_y.is_finite() && self.eye_offset.is_finite()) {
            return Err(Error::Config(
                "agent_y and eye_offset must be finite".into(),
            ));
        }
        Ok(())
    }

    /// Index of `horizon` in [`NavConfig::horizons`].
    pub fn horizon_index(&self, horizon: i32) -> Option<usize> {
        self.horizons.iter().position(|h| *h == horizon)
    }

    /// The continuous pose of a state.
    pub fn pose(&self, s: &AgentState) -> Pose {
        Pose {
            position: Point3::new(
                s.x as f32 * self.grid_size,
                self.agent_y,
                s.z as f32 * self.grid_size,
            ),
            yaw_deg: s.rotation.degrees() as f32,
            horizon_deg: s.horizon as f32,
            eye_offset: self.eye_offset,
        }
    }
}

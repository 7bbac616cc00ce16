//! What a reward sees of one step: plain data, filled by the trainer from the simulator and
//! the perception crate.

use scene_core::{Action, AgentState, ObjectType, RoomType, Target};
use serde::{Deserialize, Serialize};

/// One object instance in frame after the step.
///
/// The renderer emits one sighting per instance in frame, sorted by object index; rewards
/// rely on that order only where the reference code did (its "first box of a type").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sighting {
    /// The instance's index within its scene ([`scene_core::Scene::objects`]); indices from
    /// [`crate::MAX_OBJECT_INDEX`] on are ignored by the per-object rewards.
    pub object: u32,
    /// Its type.
    pub object_type: ObjectType,
    /// AI2-THOR visibility: in frame, unobstructed and within about 1.5 m.
    pub visible: bool,
    /// Bounding-box area as a fraction of the frame, in `(0, 1]`.
    pub box_area: f32,
    /// Mean depth inside the bounding box, metres. A value that is not positive and finite
    /// (perception reports 0 when noise left no valid depth pixel in the box) means "unknown":
    /// the depth-based rewards then ignore the sighting.
    pub mean_box_depth: f32,
}

/// The reference code's state key `(x, z, rotation, horizon)`, for its visited-state gate.
///
/// `x` and `z` are grid cells (world metres / 0.25), `rotation` is in steps of 45° (`0..8`)
/// and `horizon` in degrees. Two states are the same iff all four fields are equal, as in the
/// reference, which ignores `y`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct StateKey {
    /// Grid column.
    pub x: i32,
    /// Grid row.
    pub z: i32,
    /// Heading in steps of 45°.
    pub rotation: u8,
    /// Camera horizon, degrees.
    pub horizon: i32,
}

impl From<AgentState> for StateKey {
    fn from(s: AgentState) -> Self {
        StateKey {
            x: s.x,
            z: s.z,
            // Rotation::steps is in 0..8.
            rotation: s.rotation.steps() as u8,
            horizon: s.horizon,
        }
    }
}

/// Privileged simulator knowledge, for the `geodesic` reward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Privileged {
    /// Geodesic (shortest-path) distance from the agent to the nearest goal state after the
    /// step, metres; infinite when no goal is reachable.
    pub geodesic: f32,
    /// Distance the agent moved during the step, metres (0 for turns, looks, Done and failed
    /// moves).
    pub moved: f32,
}

/// Everything a reward may look at for one step.
///
/// The fields are public so the trainer can fill a context without a constructor; the
/// builder methods are a shorthand for tests and examples.
///
/// ```
/// use reward_shaping::{Sighting, StepContext};
/// use scene_core::{Action, ObjectType, RoomType};
/// let seen = [Sighting {
///     object: 4,
///     object_type: ObjectType::CounterTop,
///     visible: true,
///     box_area: 0.2,
///     mean_box_depth: 1.3,
/// }];
/// let ctx = StepContext::new(Action::MoveAhead, ObjectType::Toaster, RoomType::Kitchen, &seen);
/// assert!(!ctx.is_done() && !ctx.succeeded());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepContext<'a> {
    /// The action taken.
    pub action: Action,
    /// Whether the step succeeded: a Done while an instance of the target is visible. Only
    /// meaningful with [`Action::Done`]; see [`StepContext::succeeded`].
    pub success: bool,
    /// Whether the episode ends after this step, for any reason (a Done or the step limit).
    /// Only potential-based shaping reads it, to take the potential of the final state as 0.
    pub terminal: bool,
    /// The episode's target: one type, or a group whose instances of any member type count as
    /// the target's (their boxes and depths are the target's).
    pub target: Target,
    /// The room type of the scene.
    pub room: RoomType,
    /// A number that identifies the scene (the FloorPlan number for iTHOR scenes, any stable
    /// number otherwise). Only the `reference-code` mode reads it: its per-object lists
    /// outlive episodes, like the reference's lists of object IDs, and must not carry over
    /// into another scene.
    pub scene: u32,
    /// The object instances in frame after the step, sorted by object index.
    pub sightings: &'a [Sighting],
    /// Simulator knowledge, when the trainer provides it (`geodesic` needs it).
    pub privileged: Option<Privileged>,
    /// The agent's state after the step (the `reference-code` visited-state gate needs it).
    pub state: Option<StateKey>,
}

impl<'a> StepContext<'a> {
    /// A context for `action` with no success, not terminal unless `action` is Done, scene 0,
    /// and no privileged knowledge or state.
    pub fn new(
        action: Action,
        target: impl Into<Target>,
        room: RoomType,
        sightings: &'a [Sighting],
    ) -> Self {
        StepContext {
            action,
            success: false,
            terminal: action == Action::Done,
            target: target.into(),
            room,
            scene: 0,
            sightings,
            privileged: None,
            state: None,
        }
    }

    /// Sets [`StepContext::success`].
    #[must_use]
    pub fn with_success(mut self, success: bool) -> Self {
        self.success = success;
        self
    }

    /// Sets [`StepContext::terminal`].
    #[must_use]
    pub fn with_terminal(mut self, terminal: bool) -> Self {
        self.terminal = terminal;
        self
    }

    /// Sets [`StepContext::scene`].
    #[must_use]
    pub fn with_scene(mut self, scene: u32) -> Self {
        self.scene = scene;
        self
    }

    /// Sets [`StepContext::privileged`].
    #[must_use]
    pub fn with_privileged(mut self, geodesic: f32, moved: f32) -> Self {
        self.privileged = Some(Privileged { geodesic, moved });
        self
    }

    /// Sets [`StepContext::state`].
    #[must_use]
    pub fn with_state(mut self, state: impl Into<StateKey>) -> Self {
        self.state = Some(state.into());
        self
    }

    /// Whether the action was Done.
    #[inline]
    pub fn is_done(&self) -> bool {
        self.action == Action::Done
    }

    /// Whether this step is a successful Done (`success` on any other action is ignored).
    #[inline]
    pub fn succeeded(&self) -> bool {
        debug_assert!(
            !self.success || self.is_done(),
            "success is only defined for Done"
        );
        self.success && self.is_done()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scene_core::Rotation;

    #[test]
    fn state_keys_from_agent_states() {
        let s = AgentState {
            x: -6,
            z: 18,
            rotation: Rotation::from_steps(7),
            horizon: 30,
        };
        assert_eq!(
            StateKey::from(s),
            StateKey {
                x: -6,
                z: 18,
                rotation: 7,
                horizon: 30
            }
        );
    }

    #[test]
    fn builder_and_done() {
        let ctx = StepContext::new(Action::Done, ObjectType::Mug, RoomType::Kitchen, &[])
            .with_success(true)
            .with_scene(12)
            .with_privileged(1.5, 0.0);
        assert!(ctx.is_done() && ctx.succeeded() && ctx.terminal);
        assert_eq!(ctx.scene, 12);
        assert_eq!(
            ctx.privileged,
            Some(Privileged {
                geodesic: 1.5,
                moved: 0.0
            })
        );
        let ctx = StepContext::new(Action::RotateLeft, ObjectType::Mug, RoomType::Kitchen, &[]);
        assert!(!ctx.is_done() && !ctx.terminal && !ctx.succeeded());
        assert!(ctx.with_terminal(true).terminal);
    }
}

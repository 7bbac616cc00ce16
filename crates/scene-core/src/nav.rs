//! Agent states, actions and the transition rule of the offline grid controller
//! (protocol §1.3).
//!
//! Coordinates follow Unity: y up, x and z span the floor. Rotation 0° faces +z, 90° faces +x
//! (clockwise seen from above). Horizon is the camera pitch in degrees, positive looking down.

use std::fmt;
use std::str::FromStr;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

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

/// A cell of the reachable grid, in grid units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct GridPoint {
    /// Column (world x / step).
    pub x: i32,
    /// Row (world z / step).
    pub z: i32,
}

/// The reachable points of a scene on a regular grid, with O(1) lookup.
///
/// Deserializing checks the data as [`Grid::new`] does (and that the stored lookup table is
/// the one the points give), so a hand-edited file cannot break the lookup's invariants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GridData")]
pub struct Grid {
    step: f32,
    points: Vec<GridPoint>,
    min_x: i32,
    min_z: i32,
    width: usize,
    depth: usize,
    /// Dense `(z - min_z) * width + (x - min_x)` → point index, `u32::MAX` where unreachable.
    cells: Vec<u32>,
}

const NO_POINT: u32 = u32::MAX;

/// The most cells (reachable or not) the bounding rectangle of a [`Grid`] may span: 4096 × 4096,
/// a square kilometre at 0.25 m, so a stray point cannot make the lookup table huge.
pub const MAX_GRID_CELLS: usize = 1 << 24;

/// The serialized form of a [`Grid`], checked on the way in.
#[derive(Deserialize)]
struct GridData {
    step: f32,
    points: Vec<GridPoint>,
    min_x: i32,
    min_z: i32,
    width: usize,
    depth: usize,
    cells: Vec<u32>,
}

impl TryFrom<GridData> for Grid {
    type Error = Error;
    fn try_from(d: GridData) -> Result<Self> {
        let g = Grid::new(d.step, d.points)?;
        if (g.min_x, g.min_z, g.width, g.depth) != (d.min_x, d.min_z, d.width, d.depth)
            || g.cells != d.cells
        {
            return Err(Error::Config(
                "the grid's lookup table does not match its points".into(),
            ));
        }
        Ok(g)
    }
}

impl Grid {
    /// A grid from reachable points (kept in the given order: point indices are positions in
    /// `points`).
    ///
    /// # Errors
    /// [`Error::Config`] when `points` is empty, a point repeats, `step` is not positive, or
    /// the points' bounding rectangle spans more than [`MAX_GRID_CELLS`] cells.
    pub fn new(step: f32, points: Vec<GridPoint>) -> Result<Self> {
        if !(step.is_finite() && step > 0.0) {
            return Err(Error::Config(format!(
                "grid step must be positive, got {step}"
            )));
        }
        let Some(first) = points.first() else {
            return Err(Error::Config("a grid needs at least one point".into()));
        };
        let (mut min_x, mut max_x, mut min_z, mut max_z) = (first.x, first.x, first.z, first.z);
        for p in &points {
            min_x = min_x.min(p.x);
            max_x = max_x.max(p.x);
            min_z = min_z.min(p.z);
            max_z = max_z.max(p.z);
        }
        // In i64: the extent of two far-apart i32 points overflows i32.
        let width = (i64::from(max_x) - i64::from(min_x) + 1) as u64;
        let depth = (i64::from(max_z) - i64::from(min_z) + 1) as u64;
        if width.saturating_mul(depth) > MAX_GRID_CELLS as u64 {
            return Err(Error::Config(format!(
                "grid points span {width} × {depth} cells, more than {MAX_GRID_CELLS} (a point \
                 far from the others?)"
            )));
        }
        let (width, depth) = (width as usize, depth as usize);
        let mut cells = vec![NO_POINT; width * depth];
        for (i, p) in points.iter().enumerate() {
            let c = (p.z - min_z) as usize * width + (p.x - min_x) as usize;
            if cells[c] != NO_POINT {
                return Err(Error::Config(format!(
                    "grid point ({}, {}) appears twice",
                    p.x, p.z
                )));
            }
            cells[c] = u32::try_from(i).expect("fewer than 2^32 points");
        }
        Ok(Grid {
            step,
            points,
            min_x,
            min_z,
            width,
            depth,
            cells,
        })
    }

    /// Grid step in metres.
    pub fn step(&self) -> f32 {
        self.step
    }

    /// The reachable points.
    pub fn points(&self) -> &[GridPoint] {
        &self.points
    }

    /// Number of reachable points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false: a grid has at least one point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Index of the point at grid cell `(x, z)`, if reachable.
    #[inline]
    pub fn index_of(&self, x: i32, z: i32) -> Option<usize> {
        let cx = x.checked_sub(self.min_x)?;
        let cz = z.checked_sub(self.min_z)?;
        if cx < 0 || cz < 0 || cx as usize >= self.width || cz as usize >= self.depth {
            return None;
        }
        let v = self.cells[cz as usize * self.width + cx as usize];
        (v != NO_POINT).then_some(v as usize)
    }

    /// Whether grid cell `(x, z)` is reachable.
    #[inline]
    pub fn contains(&self, x: i32, z: i32) -> bool {
        self.index_of(x, z).is_some()
    }

    /// World coordinates (x, z) in metres of a point.
    pub fn world(&self, p: GridPoint) -> (f32, f32) {
        (p.x as f32 * self.step, p.z as f32 * self.step)
    }

    /// The bounding rectangle of the points in grid units: `(min_x, min_z, max_x, max_z)`.
    pub fn bounds(&self) -> (i32, i32, i32, i32) {
        (
            self.min_x,
            self.min_z,
            self.min_x + self.width as i32 - 1,
            self.min_z + self.depth as i32 - 1,
        )
    }

    /// Where a MoveAhead from `(x, z)` at `rotation` ends under `rule`, or `None` when it
    /// fails (target unreachable, or the diagonal rule forbids it).
    pub fn move_target(
        &self,
        x: i32,
        z: i32,
        rotation: Rotation,
        rule: DiagonalRule,
    ) -> Option<(i32, i32)> {
        let (dx, dz) = rotation.step();
        let (tx, tz) = (x + dx, z + dz);
        if !self.contains(tx, tz) {
            return None;
        }
        if rotation.is_diagonal() {
            let a = self.contains(x + dx, z);
            let b = self.contains(x, z + dz);
            let ok = match rule {
                DiagonalRule::Free => true,
                DiagonalRule::OneSide => a || b,
                DiagonalRule::BothSides => a && b,
            };
            if !ok {
                return None;
            }
        }
        Some((tx, tz))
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

/// Applies `action` to `state` on `grid` (protocol §1.3).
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

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn square(n: i32) -> Grid {
        let pts = (0..n)
            .flat_map(|x| (0..n).map(move |z| GridPoint { x, z }))
            .collect();
        Grid::new(0.25, pts).unwrap()
    }

    fn st(x: i32, z: i32, r: u32, h: i32) -> AgentState {
        AgentState {
            x,
            z,
            rotation: Rotation::from_steps(r),
            horizon: h,
        }
    }

    #[test]
    fn headings_follow_unity() {
        let expect = [
            (0, 1),
            (1, 1),
            (1, 0),
            (1, -1),
            (0, -1),
            (-1, -1),
            (-1, 0),
            (-1, 1),
        ];
        for (i, e) in expect.iter().enumerate() {
            assert_eq!(Rotation::from_steps(i as u32).step(), *e);
        }
        assert_eq!(Rotation::from_degrees(-45).unwrap().degrees(), 315);
        assert_eq!(Rotation::from_degrees(450).unwrap().degrees(), 90);
        assert!(Rotation::from_degrees(30).is_err());
    }

    #[test]
    fn keys_match_the_reference_format() {
        assert_eq!(st(-6, 18, 4, 0).key(0.25), "-1.50|4.50|180|0");
        assert_eq!(st(0, 1, 1, 30).key(0.25), "0.00|0.25|45|30");
    }

    #[test]
    fn diagonal_rules_past_a_blocked_corner() {
        // (0,0) → (1,1) with (1,0) blocked and (0,1) open, then with both blocked.
        let one = Grid::new(
            0.25,
            vec![
                GridPoint { x: 0, z: 0 },
                GridPoint { x: 1, z: 1 },
                GridPoint { x: 0, z: 1 },
            ],
        )
        .unwrap();
        let none = Grid::new(
            0.25,
            vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 1, z: 1 }],
        )
        .unwrap();
        let r = Rotation::from_steps(1);
        for (rule, one_ok, none_ok) in [
            (DiagonalRule::Free, true, true),
            (DiagonalRule::OneSide, true, false),
            (DiagonalRule::BothSides, false, false),
        ] {
            assert_eq!(one.move_target(0, 0, r, rule).is_some(), one_ok, "{rule:?}");
            assert_eq!(
                none.move_target(0, 0, r, rule).is_some(),
                none_ok,
                "{rule:?}"
            );
        }
    }

    #[test]
    fn horizon_limits() {
        let g = square(2);
        let cfg = NavConfig::default();
        assert!(!step(&g, &cfg, &st(0, 0, 0, 0), Action::LookUp).success);
        assert!(!step(&g, &cfg, &st(0, 0, 0, 30), Action::LookDown).success);
        assert_eq!(
            step(&g, &cfg, &st(0, 0, 0, 0), Action::LookDown)
                .state
                .horizon,
            30
        );
        let cfg3 = NavConfig {
            horizons: vec![-30, 0, 30, 60],
            ..NavConfig::default()
        };
        assert_eq!(
            step(&g, &cfg3, &st(0, 0, 0, 0), Action::LookUp)
                .state
                .horizon,
            -30
        );
    }

    #[test]
    fn config_validation() {
        assert!(NavConfig::default().validate().is_ok());
        for bad in [vec![], vec![30, 0], vec![0, 0]] {
            let c = NavConfig {
                horizons: bad,
                ..NavConfig::default()
            };
            assert!(c.validate().is_err());
        }
        let c = NavConfig {
            grid_size: 0.0,
            ..NavConfig::default()
        };
        assert!(c.validate().is_err());
        assert!(Grid::new(0.25, vec![]).is_err());
        assert!(
            Grid::new(
                0.25,
                vec![GridPoint { x: 1, z: 1 }, GridPoint { x: 1, z: 1 }]
            )
            .is_err()
        );
    }

    #[test]
    fn far_apart_points_are_refused_instead_of_allocating() {
        let far = vec![
            GridPoint { x: i32::MIN, z: 0 },
            GridPoint { x: i32::MAX, z: 0 },
        ];
        let err = Grid::new(0.25, far).unwrap_err();
        assert!(err.to_string().contains("cells"), "{err}");
        let wide = vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 5000, z: 5000 }];
        assert!(Grid::new(0.25, wide).is_err());
        let ok = vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 4095, z: 4095 }];
        assert_eq!(Grid::new(0.25, ok).unwrap().len(), 2);
    }

    #[test]
    fn grids_deserialize_only_when_consistent() {
        let g = Grid::new(
            0.25,
            vec![GridPoint { x: 2, z: -1 }, GridPoint { x: 0, z: 3 }],
        )
        .unwrap();
        let json = serde_json::to_value(&g).unwrap();
        let back: Grid = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(back, g);
        assert_eq!(back.index_of(0, 3), Some(1));
        // A tampered lookup table, a repeated point, or a bad step are errors, not panics later.
        let mut cells = json.clone();
        cells["cells"][0] = serde_json::json!(7);
        assert!(serde_json::from_value::<Grid>(cells).is_err());
        let mut width = json.clone();
        width["width"] = serde_json::json!(1000);
        assert!(serde_json::from_value::<Grid>(width).is_err());
        let mut twice = json.clone();
        twice["points"][1] = twice["points"][0].clone();
        assert!(serde_json::from_value::<Grid>(twice).is_err());
        let mut step = json;
        step["step"] = serde_json::json!(-1.0);
        assert!(serde_json::from_value::<Grid>(step).is_err());
    }

    fn arb_action() -> impl Strategy<Value = Action> {
        (0usize..NUM_ACTIONS).prop_map(|i| Action::from_index(i).unwrap())
    }

    proptest! {
        #[test]
        fn rotations_compose_back_to_identity(x in 0i32..4, z in 0i32..4, r in 0u32..8, n in 1usize..9) {
            let g = square(4);
            let cfg = NavConfig::default();
            let s0 = st(x, z, r, 0);
            let mut s = s0;
            for _ in 0..n { s = step(&g, &cfg, &s, Action::RotateLeft).state; }
            for _ in 0..n { s = step(&g, &cfg, &s, Action::RotateRight).state; }
            prop_assert_eq!(s, s0);
            for _ in 0..8 { s = step(&g, &cfg, &s, Action::RotateRight).state; }
            prop_assert_eq!(s, s0);
        }

        #[test]
        fn look_up_undoes_look_down(r in 0u32..8) {
            let g = square(2);
            let cfg = NavConfig::default();
            let s0 = st(0, 0, r, 0);
            let down = step(&g, &cfg, &s0, Action::LookDown);
            prop_assert!(down.success);
            prop_assert_eq!(step(&g, &cfg, &down.state, Action::LookUp).state, s0);
        }

        /// With any configured horizon set: LookUp∘LookDown and LookDown∘LookUp are the
        /// identity wherever the first action succeeds, and each fails exactly at its end of
        /// the list.
        #[test]
        fn look_actions_invert_each_other_for_any_horizon_set(
            set in proptest::collection::btree_set(-6i32..=6, 1..6),
            pick in any::<prop::sample::Index>(),
            r in 0u32..8,
        ) {
            let horizons: Vec<i32> = set.into_iter().map(|h| h * 15).collect();
            let cfg = NavConfig { horizons: horizons.clone(), ..NavConfig::default() };
            cfg.validate().unwrap();
            let g = square(2);
            let i = pick.index(horizons.len());
            let s0 = st(1, 0, r, horizons[i]);
            let down = step(&g, &cfg, &s0, Action::LookDown);
            prop_assert_eq!(down.success, i + 1 < horizons.len());
            if down.success {
                prop_assert_eq!(down.state.horizon, horizons[i + 1]);
                prop_assert_eq!(step(&g, &cfg, &down.state, Action::LookUp).state, s0);
            } else {
                prop_assert_eq!(down.state, s0);
            }
            let up = step(&g, &cfg, &s0, Action::LookUp);
            prop_assert_eq!(up.success, i > 0);
            if up.success {
                prop_assert_eq!(up.state.horizon, horizons[i - 1]);
                prop_assert_eq!(step(&g, &cfg, &up.state, Action::LookDown).state, s0);
            } else {
                prop_assert_eq!(up.state, s0);
            }
            // A horizon outside the set can neither look up nor down.
            let odd = st(1, 0, r, 7);
            prop_assert!(!step(&g, &cfg, &odd, Action::LookUp).success);
            prop_assert!(!step(&g, &cfg, &odd, Action::LookDown).success);
        }

        #[test]
        fn failed_actions_leave_the_state(
            cells in proptest::collection::btree_set((0i32..5, 0i32..5), 1..25),
            pick in any::<prop::sample::Index>(),
            r in 0u32..8, h in prop::sample::select(vec![0, 30]), a in arb_action(),
        ) {
            let pts: Vec<GridPoint> = cells.iter().map(|(x, z)| GridPoint { x: *x, z: *z }).collect();
            let p = pts[pick.index(pts.len())];
            let g = Grid::new(0.25, pts).unwrap();
            let cfg = NavConfig::default();
            let s = st(p.x, p.z, r, h);
            let t = step(&g, &cfg, &s, a);
            if !t.success { prop_assert_eq!(t.state, s); }
            // Whatever happens, the agent stays on reachable cells and allowed horizons.
            prop_assert!(g.contains(t.state.x, t.state.z));
            prop_assert!(cfg.horizon_index(t.state.horizon).is_some());
            // A successful move changes exactly the position, by one heading step.
            if a == Action::MoveAhead && t.success {
                let (dx, dz) = s.rotation.step();
                prop_assert_eq!((t.state.x, t.state.z), (s.x + dx, s.z + dz));
            }
        }
    }
}

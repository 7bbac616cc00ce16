//! The state graph of a scene: dense state indices, the transition table and shortest paths.
//!
//! States are numbered `(point × 8 + rotation) × H + horizon_index`, `H` the number of
//! horizons. Shortest paths are unweighted (every action costs 1, rotations and look actions
//! included), as SPL in the reference code counts them (docs/PROTOCOL.md §5).

use std::collections::{BinaryHeap, VecDeque};

use serde::{Deserialize, Serialize};

use crate::nav::{NUM_MOVES, step};
use crate::{Action, AgentState, Grid, GridPoint, NavConfig, Result, Rotation};

/// Dense index of a state in a [`StateGraph`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct StateId(pub u32);

impl StateId {
    /// The index as `usize`.
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

/// All states of a scene and the transitions between them.
///
/// Deserializing checks the tables' sizes and that every edge names a state of the graph, so a
/// hand-edited file cannot make [`StateGraph::next`] or BFS index out of bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GraphData")]
pub struct StateGraph {
    grid: Grid,
    horizons: Vec<i32>,
    /// `next[s][a]` for the five moving actions (Done stays); equal to `s` when `a` fails.
    next: Vec<[u32; NUM_MOVES]>,
    /// Reverse edges in CSR form: predecessors of `s` are `rev[rev_start[s]..rev_start[s+1]]`.
    rev_start: Vec<u32>,
    rev: Vec<u32>,
}

/// The serialized form of a [`StateGraph`], checked on the way in.
#[derive(Deserialize)]
struct GraphData {
    grid: Grid,
    horizons: Vec<i32>,
    next: Vec<[u32; NUM_MOVES]>,
    rev_start: Vec<u32>,
    rev: Vec<u32>,
}

impl TryFrom<GraphData> for StateGraph {
    type Error = crate::Error;
    fn try_from(d: GraphData) -> Result<Self> {
        let bad = |what: &str| crate::Error::Config(format!("invalid state graph: {what}"));
        if d.horizons.is_empty() || d.horizons.windows(2).any(|w| w[0] >= w[1]) {
            return Err(bad("horizons must be strictly ascending and not empty"));
        }
        let n = d.grid.len() * Rotation::COUNT * d.horizons.len();
        if d.next.len() != n || d.rev_start.len() != n + 1 {
            return Err(bad("table sizes do not match points × 8 × horizons"));
        }
        if d.next.iter().flatten().any(|t| *t as usize >= n)
            || d.rev.iter().any(|t| *t as usize >= n)
        {
            return Err(bad("an edge names a state outside the graph"));
        }
        let monotone = d.rev_start.windows(2).all(|w| w[0] <= w[1]);
        if d.rev_start[0] != 0 || !monotone || d.rev_start[n] as usize != d.rev.len() {
            return Err(bad("reverse-edge offsets are inconsistent"));
        }
        Ok(StateGraph {
            grid: d.grid,
            horizons: d.horizons,
            next: d.next,
            rev_start: d.rev_start,
            rev: d.rev,
        })
    }
}

impl StateGraph {
    /// Builds the graph of `grid` under `cfg`.
    ///
    /// # Errors
    /// [`crate::Error::Config`] when `cfg` is invalid.
    pub fn build(grid: &Grid, cfg: &NavConfig) -> Result<Self> {
        cfg.validate()?;
        let h = cfg.horizons.len();
        let n = grid.len() * Rotation::COUNT * h;
        let mut g = StateGraph {
            grid: grid.clone(),
            horizons: cfg.horizons.clone(),
            next: Vec::with_capacity(n),
            rev_start: Vec::new(),
            rev: Vec::new(),
        };
        for i in 0..n {
            let s = g.state(StateId(i as u32));
            let mut row = [0u32; NUM_MOVES];
            for (a, slot) in row.iter_mut().enumerate() {
                let t = step(grid, cfg, &s, Action::ALL[a]);
                *slot = g.id(&t.state).expect("a transition stays in the graph").0;
            }
            g.next.push(row);
        }
        // Reverse CSR (edges that change the state only).
        let mut count = vec![0u32; n + 1];
        for (s, row) in g.next.iter().enumerate() {
            for &t in row {
                if t as usize != s {
                    count[t as usize + 1] += 1;
                }
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut rev = vec![0u32; count[n] as usize];
        for (s, row) in g.next.iter().enumerate() {
            for &t in row {
                if t as usize != s {
                    rev[fill[t as usize] as usize] = s as u32;
                    fill[t as usize] += 1;
                }
            }
        }
        g.rev_start = count;
        g.rev = rev;
        Ok(g)
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.next.len()
    }

    /// Whether the graph has no states (never, for a valid grid).
    pub fn is_empty(&self) -> bool {
        self.next.is_empty()
    }

    /// The horizons of the graph.
    pub fn horizons(&self) -> &[i32] {
        &self.horizons
    }

    /// The reachable points, by point index.
    pub fn points(&self) -> &[GridPoint] {
        self.grid.points()
    }

    /// The grid the graph was built on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The id of the state at point index `point`, rotation and horizon index.
    ///
    /// # Panics
    /// In debug builds, when `point` or `horizon_index` is out of range (release builds then
    /// return an id that is not the state's).
    pub fn id_of(&self, point: usize, rotation: Rotation, horizon_index: usize) -> StateId {
        debug_assert!(point < self.grid.len() && horizon_index < self.horizons.len());
        StateId(
            ((point * Rotation::COUNT + rotation.steps()) * self.horizons.len() + horizon_index)
                as u32,
        )
    }

    /// The id of `s`, or `None` when its cell is unreachable or its horizon not allowed.
    pub fn id(&self, s: &AgentState) -> Option<StateId> {
        let hi = self.horizons.iter().position(|h| *h == s.horizon)?;
        let p = self.grid.index_of(s.x, s.z)?;
        Some(self.id_of(p, s.rotation, hi))
    }

    /// The state with id `id`.
    ///
    /// # Panics
    /// When `id` is out of range.
    pub fn state(&self, id: StateId) -> AgentState {
        let h = self.horizons.len();
        let i = id.index();
        let hi = i % h;
        let r = (i / h) % Rotation::COUNT;
        let p = self.grid.points()[i / h / Rotation::COUNT];
        AgentState {
            x: p.x,
            z: p.z,
            rotation: Rotation::from_steps(r as u32),
            horizon: self.horizons[hi],
        }
    }

    /// Point index of a state (meaningless for an id out of range).
    pub fn point_of(&self, id: StateId) -> usize {
        id.index() / self.horizons.len() / Rotation::COUNT
    }

    /// The state after `action` (the same state when it fails, and for Done).
    ///
    /// # Panics
    /// When `id` is out of range and `action` is not Done.
    #[inline]
    pub fn next(&self, id: StateId, action: Action) -> StateId {
        match action {
            Action::Done => id,
            a => StateId(self.next[id.index()][a.index()]),
        }
    }

    /// Successors for the five moving actions, in action order.
    ///
    /// # Panics
    /// When `id` is out of range.
    pub fn successors(&self, id: StateId) -> [StateId; NUM_MOVES] {
        self.next[id.index()].map(StateId)
    }

    /// Number of edges that change the state.
    pub fn edge_count(&self) -> usize {
        self.rev.len()
    }

    /// Predecessors of `id` (states with an action leading to `id`).
    ///
    /// # Panics
    /// When `id` is out of range.
    pub fn predecessors(&self, id: StateId) -> &[u32] {
        let i = id.index();
        &self.rev[self.rev_start[i] as usize..self.rev_start[i + 1] as usize]
    }

    /// Shortest action counts from every state to the nearest state of `goals` (multi-source
    /// BFS on the reversed graph). Paths longer than 65,534 actions count as unreachable.
    ///
    /// # Panics
    /// When a goal id is out of range.
    pub fn distances_to(&self, goals: impl IntoIterator<Item = StateId>) -> Distances {
        let mut d = vec![Distances::UNREACHABLE; self.len()];
        let mut queue = VecDeque::new();
        for g in goals {
            if d[g.index()] != 0 {
                d[g.index()] = 0;
                queue.push_back(g.0);
            }
        }
        while let Some(s) = queue.pop_front() {
            let ds = d[s as usize];
            // Distances are u16: paths longer than the marker count as unreachable.
            if ds + 1 == Distances::UNREACHABLE {
                continue;
            }
            for &p in self.predecessors(StateId(s)) {
                if d[p as usize] == Distances::UNREACHABLE {
                    d[p as usize] = ds + 1;
                    queue.push_back(p);
                }
            }
        }
        Distances { actions: d }
    }

    /// Grid step in metres.
    pub fn step(&self) -> f32 {
        self.grid.step()
    }
}

/// Shortest-path lengths from every state to a goal set, from [`StateGraph::distances_to`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Distances {
    actions: Vec<u16>,
}

impl Distances {
    /// Marker of states that cannot reach the goal set.
    pub const UNREACHABLE: u16 = u16::MAX;

    /// The fewest actions (without the final Done) from `id` to a goal state.
    ///
    /// # Panics
    /// When `id` is out of range.
    #[inline]
    pub fn actions(&self, id: StateId) -> Option<u32> {
        let d = self.actions[id.index()];
        (d != Self::UNREACHABLE).then_some(u32::from(d))
    }

    /// The length of an optimal episode from `id`: its actions including the final Done, which
    /// equals the node count of the shortest path (`len(nx.shortest_path(...))` of the reference
    /// code). This is the `L` of SPL and of the `L ≥ 5` bucket.
    ///
    /// # Panics
    /// When `id` is out of range.
    #[inline]
    pub fn episode_len(&self, id: StateId) -> Option<u32> {
        self.actions(id).map(|a| a + 1)
    }

    /// Raw action counts by state id ([`Distances::UNREACHABLE`] where unreachable).
    pub fn as_slice(&self) -> &[u16] {
        &self.actions
    }
}

/// Geodesic distances in metres over the reachable points, to the nearest of `goals` (point
/// indices), moving as MoveAhead does (axis steps cost `step`, diagonal ones `step·√2`, under
/// the configured diagonal rule). Turning is free. `f32::INFINITY` where unreachable.
///
/// This is Habitat's notion of path length, for SPL in metres and geodesic shaping.
pub fn geodesic_metres(grid: &Grid, cfg: &NavConfig, goals: &[usize]) -> Vec<f32> {
    #[derive(PartialEq)]
    struct Item(f32, usize);
    impl Eq for Item {}
    impl PartialOrd for Item {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Item {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
        }
    }
    let mut dist = vec![f32::INFINITY; grid.len()];
    let mut heap = BinaryHeap::new();
    for &g in goals {
        if g < dist.len() {
            dist[g] = 0.0;
            heap.push(Item(0.0, g));
        }
    }
    let diag = grid.step() * std::f32::consts::SQRT_2;
    while let Some(Item(d, i)) = heap.pop() {
        if d > dist[i] {
            continue;
        }
        let p = grid.points()[i];
        // Moves are symmetric on the grid (the diagonal rule checks the same two cells both
        // ways), so relaxing out-edges of the goal side is correct.
        for r in 0..Rotation::COUNT as u32 {
            let rot = Rotation::from_steps(r);
            if let Some((x, z)) = grid.move_target(p.x, p.z, rot, cfg.diagonal) {
                let j = grid.index_of(x, z).expect("move targets are reachable");
                let nd = d + if rot.is_diagonal() { diag } else { grid.step() };
                if nd < dist[j] {
                    dist[j] = nd;
                    heap.push(Item(nd, j));
                }
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    use super::*;
    use crate::DiagonalRule;

    fn grid(cells: &[(i32, i32)]) -> Grid {
        Grid::new(
            0.25,
            cells.iter().map(|&(x, z)| GridPoint { x, z }).collect(),
        )
        .unwrap()
    }

    #[test]
    fn sizes_and_round_trip_of_ids() {
        let g = grid(&[(0, 0), (0, 1), (1, 0)]);
        let sg = StateGraph::build(&g, &NavConfig::default()).unwrap();
        assert_eq!(sg.len(), 3 * 16);
        for i in 0..sg.len() {
            let id = StateId(i as u32);
            assert_eq!(sg.id(&sg.state(id)), Some(id));
        }
    }

    #[test]
    fn corridor_distances() {
        // A straight corridor along +z; goal: the far end, facing +z, level.
        let g = grid(&[(0, 0), (0, 1), (0, 2), (0, 3)]);
        let sg = StateGraph::build(&g, &NavConfig::default()).unwrap();
        let goal = sg.id_of(3, Rotation::from_steps(0), 0);
        let d = sg.distances_to([goal]);
        let start = sg.id_of(0, Rotation::from_steps(0), 0);
        assert_eq!(d.actions(start), Some(3));
        assert_eq!(d.episode_len(start), Some(4));
        // Facing backwards costs four turns first.
        let back = sg.id_of(0, Rotation::from_steps(4), 0);
        assert_eq!(d.actions(back), Some(7));
        // Looking down adds one LookUp.
        let down = sg.id_of(0, Rotation::from_steps(0), 1);
        assert_eq!(d.actions(down), Some(4));
        assert_eq!(d.actions(goal), Some(0));
    }

    #[test]
    fn unreachable_goals() {
        // Two islands: (0,0) and (5,5).
        let g = grid(&[(0, 0), (5, 5)]);
        let sg = StateGraph::build(&g, &NavConfig::default()).unwrap();
        let d = sg.distances_to([sg.id_of(1, Rotation::from_steps(0), 0)]);
        assert_eq!(d.actions(sg.id_of(0, Rotation::from_steps(0), 0)), None);
        let none = sg.distances_to([]);
        assert!(none.as_slice().iter().all(|x| *x == Distances::UNREACHABLE));
    }

    #[test]
    fn geodesic_in_metres() {
        let g = grid(&[(0, 0), (1, 0), (1, 1), (2, 2)]);
        let cfg = NavConfig::default();
        let d = geodesic_metres(&g, &cfg, &[0]);
        assert_relative_eq!(d[1], 0.25);
        // (0,0)→(1,1) diagonally: (1,0) is open so OneSide allows it.
        assert_relative_eq!(d[2], 0.25 * std::f32::consts::SQRT_2, epsilon = 1e-6);
        // (1,1)→(2,2): both side cells blocked, so OneSide forbids it.
        assert!(d[3].is_infinite());
        let free = NavConfig {
            diagonal: DiagonalRule::Free,
            ..cfg
        };
        assert!(geodesic_metres(&g, &free, &[0])[3].is_finite());
    }

    #[test]
    fn graphs_round_trip_through_serde_and_reject_tampering() {
        let g = grid(&[(0, 0), (0, 1), (1, 1)]);
        let sg = StateGraph::build(&g, &NavConfig::default()).unwrap();
        let json = serde_json::to_value(&sg).unwrap();
        let back: StateGraph = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(back, sg);
        let mut edge = json.clone();
        edge["next"][0][0] = serde_json::json!(10_000);
        let e = serde_json::from_value::<StateGraph>(edge).unwrap_err();
        assert!(e.to_string().contains("outside the graph"), "{e}");
        let mut short = json.clone();
        short["next"].as_array_mut().unwrap().pop();
        assert!(serde_json::from_value::<StateGraph>(short).is_err());
        let mut rev = json.clone();
        rev["rev_start"][1] = serde_json::json!(1_000_000);
        assert!(serde_json::from_value::<StateGraph>(rev).is_err());
        let mut horizons = json;
        horizons["horizons"] = serde_json::json!([30, 0]);
        assert!(serde_json::from_value::<StateGraph>(horizons).is_err());
    }

    /// Brute-force geodesic distances by relaxing every move to a fixed point.
    fn brute_force_metres(g: &Grid, cfg: &NavConfig, goal: usize) -> Vec<f32> {
        let mut d = vec![f32::INFINITY; g.len()];
        d[goal] = 0.0;
        loop {
            let mut changed = false;
            for (i, p) in g.points().iter().enumerate() {
                for r in 0..8 {
                    let rot = Rotation::from_steps(r);
                    if let Some((x, z)) = g.move_target(p.x, p.z, rot, cfg.diagonal) {
                        let j = g.index_of(x, z).unwrap();
                        let w = if rot.is_diagonal() {
                            0.25 * std::f32::consts::SQRT_2
                        } else {
                            0.25
                        };
                        // Distance *to* the goal: i reaches the goal through j.
                        if d[j] + w < d[i] - 1e-6 {
                            d[i] = d[j] + w;
                            changed = true;
                        }
                    }
                }
            }
            if !changed {
                return d;
            }
        }
    }

    /// Brute-force shortest action counts by iterating relaxation to a fixed point.
    fn brute_force(sg: &StateGraph, goals: &[StateId]) -> Vec<u32> {
        let mut d = vec![u32::MAX; sg.len()];
        for g in goals {
            d[g.index()] = 0;
        }
        loop {
            let mut changed = false;
            for s in 0..sg.len() {
                for t in sg.successors(StateId(s as u32)) {
                    if d[t.index()] != u32::MAX && d[t.index()] + 1 < d[s] {
                        d[s] = d[t.index()] + 1;
                        changed = true;
                    }
                }
            }
            if !changed {
                return d;
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
        #[test]
        fn geodesic_metres_agree_with_brute_force(
            cells in proptest::collection::btree_set((0i32..5, 0i32..5), 1..20),
            goal in any::<prop::sample::Index>(),
            rule in prop::sample::select(vec![DiagonalRule::Free, DiagonalRule::OneSide, DiagonalRule::BothSides]),
        ) {
            let pts: Vec<(i32, i32)> = cells.into_iter().collect();
            let g = grid(&pts);
            let cfg = NavConfig { diagonal: rule, ..NavConfig::default() };
            let goal = goal.index(g.len());
            let d = geodesic_metres(&g, &cfg, &[goal]);
            let bf = brute_force_metres(&g, &cfg, goal);
            for (a, b) in d.iter().zip(&bf) {
                // Both infinite (unreachable), or equal up to rounding.
                let same = (a.is_infinite() && b.is_infinite()) || (a - b).abs() < 1e-4;
                prop_assert!(same, "{} vs {}", a, b);
            }
        }

        #[test]
        fn bfs_agrees_with_brute_force_and_is_consistent(
            cells in proptest::collection::btree_set((0i32..5, 0i32..5), 1..20),
            goal_picks in proptest::collection::vec(any::<prop::sample::Index>(), 0..4),
            rule in prop::sample::select(vec![DiagonalRule::Free, DiagonalRule::OneSide, DiagonalRule::BothSides]),
        ) {
            let pts: Vec<(i32, i32)> = cells.into_iter().collect();
            let g = grid(&pts);
            let cfg = NavConfig { diagonal: rule, ..NavConfig::default() };
            let sg = StateGraph::build(&g, &cfg).unwrap();
            let goals: Vec<StateId> = goal_picks.iter().map(|i| StateId(i.index(sg.len()) as u32)).collect();
            let d = sg.distances_to(goals.iter().copied());
            let bf = brute_force(&sg, &goals);
            for (s, want) in bf.iter().enumerate() {
                let id = StateId(s as u32);
                let got = d.actions(id).unwrap_or(u32::MAX);
                prop_assert_eq!(got, *want);
                // Zero exactly on the goal set.
                prop_assert_eq!(got == 0, goals.contains(&id));
                // Triangle property along every edge: d(s) <= 1 + d(t).
                for t in sg.successors(id) {
                    if let Some(dt) = d.actions(t) {
                        prop_assert!(got <= dt + 1);
                    }
                }
            }
        }
    }
}

//! Episodes: the training sampler of the reference (docs/PROTOCOL.md §1.5), fixed evaluation sets, and
//! the JSON episode file that `objnav eval` reads.
//!
//! # Episode file format
//!
//! ```json
//! {
//!   "format": "objnav-episodes", "version": 1,
//!   "split": "paper", "part": "test", "seed": 10,
//!   "episodes": [
//!     {"scene": "FloorPlan21", "start": {"x": -1.5, "z": 2.0, "rotation": 90, "horizon": 0},
//!      "target": "Toaster"}
//!   ]
//! }
//! ```
//!
//! `start.x` and `start.z` are metres on the 0.25 m grid, `rotation` a multiple of 45°,
//! `horizon` one of the configured horizons; `target` an AI2-THOR object type or a target
//! group's name (`Lamp`: any `DeskLamp` or `FloorLamp`, see [`scene_core::Target`]). A bare JSON list
//! of episodes is accepted too, so a user can write one by hand.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use rand::{Rng, RngExt, SeedableRng, seq::SliceRandom};
use rand_chacha::ChaCha8Rng;
use scene_core::{
    AgentState, Distances, ObjectType, RoomType, Rotation, SceneId, Split, SplitPart, StateGraph,
    StateId, Target, TargetGroup,
};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Grid step of the episode file's metre coordinates.
const STEP: f32 = 0.25;

/// A start pose in the episode file: metres and degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StartPose {
    /// World x, metres.
    pub x: f32,
    /// World z, metres.
    pub z: f32,
    /// Heading, degrees (multiple of 45).
    pub rotation: i32,
    /// Camera horizon, degrees.
    pub horizon: i32,
}

impl StartPose {
    /// The pose of a grid state.
    pub fn of(s: &AgentState) -> StartPose {
        StartPose {
            x: s.x as f32 * STEP,
            z: s.z as f32 * STEP,
            rotation: s.rotation.degrees() as i32,
            horizon: s.horizon,
        }
    }

    /// The grid state of the pose.
    ///
    /// # Errors
    /// [`Error::Episodes`] when the position is off the grid or the rotation not a multiple of
    /// 45°.
    pub fn state(&self) -> Result<AgentState> {
        let snap = |v: f32, what: &str| -> Result<i32> {
            let g = (v / STEP).round();
            if !v.is_finite() || (g * STEP - v).abs() > 0.01 {
                return Err(Error::Episodes(format!(
                    "start {what} = {v} is not on the {STEP} m grid"
                )));
            }
            Ok(g as i32)
        };
        Ok(AgentState {
            x: snap(self.x, "x")?,
            z: snap(self.z, "z")?,
            rotation: Rotation::from_degrees(self.rotation)
                .map_err(|e| Error::Episodes(e.to_string()))?,
            horizon: self.horizon,
        })
    }
}

/// One navigation episode: a scene, a start state and a target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// The scene.
    pub scene: SceneId,
    /// Start pose.
    pub start: StartPose,
    /// The target: one object type, or a group of types (any instance of any of them).
    pub target: Target,
}

/// A stored set of episodes with its provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSet {
    /// Always `objnav-episodes`.
    pub format: String,
    /// Format version (1).
    pub version: u32,
    /// Split the scenes come from, when generated.
    #[serde(default)]
    pub split: Option<Split>,
    /// Part of the split, when generated.
    #[serde(default)]
    pub part: Option<SplitPart>,
    /// Generator seed, when generated.
    #[serde(default)]
    pub seed: Option<u64>,
    /// The episodes.
    pub episodes: Vec<Episode>,
}

impl EpisodeSet {
    /// The format tag.
    pub const FORMAT: &'static str = "objnav-episodes";

    /// Reads an episode file (the full form or a bare list).
    ///
    /// # Errors
    /// [`Error::Io`] or [`Error::Episodes`] naming the file and what is wrong.
    pub fn load(path: &Path) -> Result<EpisodeSet> {
        let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
        Self::parse(&text, path)
    }

    /// Parses the text of an episode file; `path` names it in errors. See [`EpisodeSet::load`].
    ///
    /// # Errors
    /// As [`EpisodeSet::load`].
    pub fn parse(text: &str, path: &Path) -> Result<EpisodeSet> {
        let bad = |e: serde_json::Error| Error::Episodes(format!("{}: {e}", path.display()));
        let value: serde_json::Value = serde_json::from_str(text).map_err(bad)?;
        let set = if value.is_array() {
            EpisodeSet {
                format: Self::FORMAT.into(),
                version: 1,
                split: None,
                part: None,
                seed: None,
                episodes: serde_json::from_value(value).map_err(bad)?,
            }
        } else {
            let set: EpisodeSet = serde_json::from_value(value).map_err(bad)?;
            if set.format != Self::FORMAT || set.version != 1 {
                return Err(Error::Episodes(format!(
                    "{}: format {:?} version {} is not {} version 1",
                    path.display(),
                    set.format,
                    set.version,
                    Self::FORMAT
                )));
            }
            set
        };
        for (i, e) in set.episodes.iter().enumerate() {
            e.start.state().map_err(|err| {
                Error::Episodes(format!("{}: episode {i}: {err}", path.display()))
            })?;
        }
        Ok(set)
    }

    /// Writes the set as pretty JSON (atomically: a temporary file, then a rename).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be written.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).expect("episodes serialise");
        crate::io::write_atomic(path, text.as_bytes())
    }
}

/// What the task needs of one scene: its state graph and, for every object that is visible
/// from at least one state, the states where it is; goals per target (a group's goal states
/// are the union of its types').
#[derive(Debug, Clone)]
pub struct SceneTask {
    /// The scene.
    pub id: SceneId,
    /// Its state graph.
    pub graph: Arc<StateGraph>,
    /// One entry per object instance visible from somewhere: (object index, type).
    pub visible_instances: Vec<(u32, ObjectType)>,
    goals: BTreeMap<Target, Vec<StateId>>,
}

impl SceneTask {
    /// Builds the task view from per-object visibility: `(object index, type, states where the
    /// object is visible)`; objects never visible may be included with an empty list.
    pub fn new(
        id: SceneId,
        graph: Arc<StateGraph>,
        visibility: impl IntoIterator<Item = (u32, ObjectType, Vec<StateId>)>,
    ) -> SceneTask {
        let mut goals: BTreeMap<Target, Vec<StateId>> = BTreeMap::new();
        let mut visible_instances = Vec::new();
        for (object, t, states) in visibility {
            if states.is_empty() {
                continue;
            }
            visible_instances.push((object, t));
            for g in TargetGroup::ALL.iter().filter(|g| g.types().contains(&t)) {
                goals
                    .entry(Target::Group(*g))
                    .or_default()
                    .extend(states.iter().copied());
            }
            goals.entry(Target::Type(t)).or_default().extend(states);
        }
        for v in goals.values_mut() {
            v.sort_unstable();
            v.dedup();
        }
        visible_instances.sort_unstable();
        SceneTask {
            id,
            graph,
            visible_instances,
            goals,
        }
    }

    /// The room type.
    pub fn room(&self) -> RoomType {
        self.id.room_type()
    }

    /// States where some instance of `target` (of any of its types) is visible, sorted (empty
    /// when none is).
    pub fn goal_states(&self, target: impl Into<Target>) -> &[StateId] {
        self.goals.get(&target.into()).map_or(&[], Vec::as_slice)
    }

    /// Shortest paths from every state to the goal states of `target`: to the nearest state
    /// that sees an instance of any of its types.
    pub fn distances(&self, target: impl Into<Target>) -> Distances {
        self.graph
            .distances_to(self.goal_states(target).iter().copied())
    }

    /// Whether some instance of `target` (of any of its types) is visible from some state.
    pub fn has_target(&self, target: impl Into<Target>) -> bool {
        self.goals.contains_key(&target.into())
    }
}

/// Targets per room type.
pub trait Targets {
    /// The targets of `room`.
    fn targets(&self, room: RoomType) -> &[Target];
}

impl<F> Targets for F
where
    F: Fn(RoomType) -> &'static [Target],
{
    fn targets(&self, room: RoomType) -> &[Target] {
        self(room)
    }
}

/// The reference's training-episode sampler, one per worker (docs/PROTOCOL.md §1.5).
///
/// Room types are shuffled once (seeded) and then cycled; the scene is uniform over the room's
/// scenes; the start is uniform over (point, rotation) at the first horizon (0° by default);
/// the target is drawn uniformly over the object *instances* of the room's targets that are
/// visible from somewhere, so targets are weighted by their instance count (a group's by the
/// instances of all its types).
#[derive(Debug, Clone)]
pub struct TrainSampler {
    rooms: Vec<RoomType>,
    next_room: usize,
    by_room: BTreeMap<RoomType, Vec<usize>>,
    rng: ChaCha8Rng,
}

impl TrainSampler {
    /// A sampler over `tasks` (the training scenes), seeded with `seed` (the reference uses
    /// `seed + worker rank`).
    ///
    /// # Errors
    /// [`Error::Episodes`] when no task has a target of its room type.
    pub fn new(tasks: &[SceneTask], targets: &dyn Targets, seed: u64) -> Result<TrainSampler> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut by_room: BTreeMap<RoomType, Vec<usize>> = BTreeMap::new();
        for (i, t) in tasks.iter().enumerate() {
            if targets.targets(t.room()).iter().any(|x| t.has_target(*x)) {
                by_room.entry(t.room()).or_default().push(i);
            }
        }
        if by_room.is_empty() {
            return Err(Error::Episodes(
                "no training scene contains a visible target of its room type".into(),
            ));
        }
        let mut rooms: Vec<RoomType> = by_room.keys().copied().collect();
        rooms.shuffle(&mut rng);
        Ok(TrainSampler {
            rooms,
            next_room: 0,
            by_room,
            rng,
        })
    }

    /// The next episode: `(task index, start state, target)`.
    pub fn sample(
        &mut self,
        tasks: &[SceneTask],
        targets: &dyn Targets,
    ) -> (usize, AgentState, Target) {
        let room = self.rooms[self.next_room % self.rooms.len()];
        self.next_room += 1;
        let scenes = &self.by_room[&room];
        let ti = scenes[self.rng.random_range(0..scenes.len())];
        let task = &tasks[ti];
        let wanted = targets.targets(room);
        let candidates: Vec<Target> = task
            .visible_instances
            .iter()
            .flat_map(|(_, t)| wanted.iter().copied().filter(|w| w.contains(*t)))
            .collect();
        debug_assert!(
            !candidates.is_empty(),
            "scenes without targets were filtered out"
        );
        let target = candidates[self.rng.random_range(0..candidates.len())];
        let start = random_start(&task.graph, &mut self.rng);
        (ti, start, target)
    }
}

/// A uniform (point, rotation) start at the first horizon.
fn random_start(graph: &StateGraph, rng: &mut impl Rng) -> AgentState {
    let p = rng.random_range(0..graph.points().len());
    let r = rng.random_range(0..Rotation::COUNT as u32);
    graph.state(graph.id_of(p, Rotation::from_steps(r), 0))
}

/// How many starts [`generate`] draws for one episode before it gives up on its target.
const START_DRAWS: usize = 10_000;

/// A uniform start at the first horizon from which `target` is reachable, drawn up to `draws`
/// times.
///
/// # Errors
/// [`Error::Episodes`] naming the scene and target when no draw could reach it (the scene's
/// reachable part does not connect to any state that sees the target).
fn reachable_start(
    task: &SceneTask,
    target: Target,
    d: &Distances,
    draws: usize,
    rng: &mut impl Rng,
) -> Result<AgentState> {
    for _ in 0..draws {
        let start = random_start(&task.graph, rng);
        let id = task.graph.id(&start).expect("sampled from the graph");
        if d.actions(id).is_some() {
            return Ok(start);
        }
    }
    Err(Error::Episodes(format!(
        "{}: no start among {draws} draws reaches a {target}; the scene's grid does not \
         connect its points to the states that see one",
        task.id
    )))
}

/// The most episodes per room type [`generate`] makes (four room types: 400,000 episodes, about
/// 100 MB as JSON); a larger count is an error before anything is allocated.
pub const MAX_PER_ROOM: usize = 100_000;

/// Generates a fixed evaluation set: `per_room` episodes for each room type, spread
/// round-robin over the part's scenes; per episode a target drawn uniformly among the room's
/// targets present (an instance of one of its types visible from somewhere) in the scene, and
/// a start uniform over
/// (point, rotation) at the first horizon from which the target is reachable.
///
/// Unlike the reference's generator, starts from which no goal state is reachable are redrawn,
/// so every episode can be solved.
///
/// # Errors
/// [`Error::Episodes`] when `per_room` exceeds [`MAX_PER_ROOM`], when a room type has no
/// usable scene in `tasks`, or when 10,000 draws found no start from which an episode's target
/// is reachable (named with its scene).
pub fn generate(
    tasks: &[SceneTask],
    targets: &dyn Targets,
    split: Split,
    part: SplitPart,
    per_room: usize,
    seed: u64,
) -> Result<EpisodeSet> {
    if per_room > MAX_PER_ROOM {
        return Err(Error::Episodes(format!(
            "{per_room} episodes per room type: at most {MAX_PER_ROOM}"
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut episodes = Vec::with_capacity(per_room * 4);
    for room in RoomType::ALL {
        let usable: Vec<&SceneTask> = tasks
            .iter()
            .filter(|t| {
                t.room() == room
                    && split.part_of(t.id) == part
                    && targets.targets(room).iter().any(|x| t.has_target(*x))
            })
            .collect();
        if usable.is_empty() {
            if per_room > 0 && tasks.iter().any(|t| t.room() == room) {
                return Err(Error::Episodes(format!(
                    "no {part} scene of room type {room} has a visible target"
                )));
            }
            continue;
        }
        let mut distances: BTreeMap<(SceneId, Target), Distances> = BTreeMap::new();
        for i in 0..per_room {
            let task = usable[i % usable.len()];
            let present: Vec<Target> = targets
                .targets(room)
                .iter()
                .copied()
                .filter(|x| task.has_target(*x))
                .collect();
            let target = present[rng.random_range(0..present.len())];
            let d = distances
                .entry((task.id, target))
                .or_insert_with(|| task.distances(target));
            let start = reachable_start(task, target, d, START_DRAWS, &mut rng)?;
            episodes.push(Episode {
                scene: task.id,
                start: StartPose::of(&start),
                target,
            });
        }
    }
    Ok(EpisodeSet {
        format: EpisodeSet::FORMAT.into(),
        version: 1,
        split: Some(split),
        part: Some(part),
        seed: Some(seed),
        episodes,
    })
}

#[cfg(test)]
mod tests {
    use scene_core::{Grid, GridPoint, NavConfig};

    use super::*;

    fn task(n: u32, objects: &[(ObjectType, u32)]) -> SceneTask {
        let pts = (0..4)
            .flat_map(|x| (0..4).map(move |z| GridPoint { x, z }))
            .collect();
        let grid = Grid::new(0.25, pts).unwrap();
        let graph = Arc::new(StateGraph::build(&grid, &NavConfig::default()).unwrap());
        let vis = objects
            .iter()
            .enumerate()
            .map(|(i, (t, point))| {
                let states = (0..8)
                    .map(|r| graph.id_of(*point as usize, Rotation::from_steps(r), 0))
                    .collect();
                (i as u32, *t, states)
            })
            .collect::<Vec<_>>();
        SceneTask::new(SceneId::new(n).unwrap(), graph, vis)
    }

    fn targets(room: RoomType) -> &'static [Target] {
        use ObjectType::*;
        match room {
            RoomType::Kitchen => &[Target::Type(Toaster), Target::Type(Apple)],
            RoomType::LivingRoom => &[Target::Type(Laptop)],
            RoomType::Bedroom => &[Target::Type(Pillow)],
            RoomType::Bathroom => &[Target::Type(Towel)],
        }
    }

    #[test]
    fn sampler_weights_types_by_instances_and_cycles_rooms() {
        let tasks = vec![
            task(
                1,
                &[
                    (ObjectType::Toaster, 0),
                    (ObjectType::Apple, 3),
                    (ObjectType::Apple, 5),
                    (ObjectType::Apple, 9),
                ],
            ),
            task(201, &[(ObjectType::Laptop, 2)]),
        ];
        let mut s = TrainSampler::new(&tasks, &targets, 7).unwrap();
        let mut apples = 0;
        let mut rooms = Vec::new();
        for _ in 0..4000 {
            let (ti, start, target) = s.sample(&tasks, &targets);
            rooms.push(tasks[ti].room());
            assert_eq!(start.horizon, 0);
            if target == Target::Type(ObjectType::Apple) {
                apples += 1;
            }
        }
        // Rooms alternate strictly.
        assert!(rooms.windows(2).all(|w| w[0] != w[1]));
        // 3 of 4 kitchen instances are apples: about 1500 of 2000 kitchen episodes.
        assert!((1350..1650).contains(&apples), "{apples}");
        // Same seed, same stream.
        let mut a = TrainSampler::new(&tasks, &targets, 3).unwrap();
        let mut b = TrainSampler::new(&tasks, &targets, 3).unwrap();
        for _ in 0..50 {
            assert_eq!(a.sample(&tasks, &targets), b.sample(&tasks, &targets));
        }
    }

    /// Two grid points that do not touch: a target seen only from the second one is
    /// reachable from half of the starts.
    fn split_task() -> SceneTask {
        let pts = vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 3, z: 3 }];
        let grid = Grid::new(0.25, pts).unwrap();
        let graph = Arc::new(StateGraph::build(&grid, &NavConfig::default()).unwrap());
        let states = (0..8)
            .map(|r| graph.id_of(1, Rotation::from_steps(r), 0))
            .collect();
        let vis = vec![(0, ObjectType::Toaster, states)];
        SceneTask::new(SceneId::new(1).unwrap(), graph, vis)
    }

    #[test]
    fn starts_are_drawn_where_the_target_is_reachable_or_the_scene_is_named() {
        let t = split_task();
        let d = t.distances(ObjectType::Toaster);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let s = reachable_start(&t, ObjectType::Toaster.into(), &d, 64, &mut rng).unwrap();
            let id = t.graph.id(&s).unwrap();
            assert!(d.actions(id).is_some(), "{s:?} cannot reach the toaster");
        }
        let e = reachable_start(&t, ObjectType::Toaster.into(), &d, 0, &mut rng)
            .unwrap_err()
            .to_string();
        assert!(e.contains("FloorPlan1") && e.contains("Toaster"), "{e}");
    }

    #[test]
    fn sampler_needs_a_target_somewhere() {
        let tasks = vec![task(1, &[(ObjectType::Mug, 0)])];
        assert!(TrainSampler::new(&tasks, &targets, 0).is_err());
    }

    #[test]
    fn generated_sets_are_balanced_solvable_and_round_trip() {
        let tasks = vec![
            task(21, &[(ObjectType::Toaster, 0)]),
            task(22, &[(ObjectType::Apple, 15)]),
            task(1, &[(ObjectType::Apple, 15)]),
        ];
        let set = generate(&tasks, &targets, Split::Paper, SplitPart::Test, 10, 10).unwrap();
        assert_eq!(set.episodes.len(), 10);
        assert!(
            set.episodes.iter().all(|e| e.scene.number() != 1),
            "train scenes are not used"
        );
        assert_eq!(
            set.episodes
                .iter()
                .filter(|e| e.scene.number() == 21)
                .count(),
            5
        );
        for e in &set.episodes {
            let t = tasks.iter().find(|t| t.id == e.scene).unwrap();
            let id = t.graph.id(&e.start.state().unwrap()).unwrap();
            assert!(t.distances(e.target).actions(id).is_some());
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("eps.json");
        set.save(&path).unwrap();
        assert_eq!(EpisodeSet::load(&path).unwrap(), set);
        // The bare-list form loads too.
        std::fs::write(&path, serde_json::to_string(&set.episodes).unwrap()).unwrap();
        assert_eq!(EpisodeSet::load(&path).unwrap().episodes, set.episodes);
        // Same seed, same set.
        assert_eq!(
            generate(&tasks, &targets, Split::Paper, SplitPart::Test, 10, 10).unwrap(),
            set
        );
        // A huge count is an error before anything is allocated.
        for n in [MAX_PER_ROOM + 1, usize::MAX] {
            let e = generate(&tasks, &targets, Split::Paper, SplitPart::Test, n, 10)
                .unwrap_err()
                .to_string();
            assert!(e.contains("at most 100000"), "{e}");
        }
    }

    /// SAVN-style bedrooms: the target `Lamp` stands for desk and floor lamps.
    fn lamp_targets(room: RoomType) -> &'static [Target] {
        match room {
            RoomType::Bedroom => &[
                Target::Group(TargetGroup::Lamp),
                Target::Type(ObjectType::Book),
            ],
            _ => &[],
        }
    }

    #[test]
    fn a_group_target_is_present_reached_and_drawn_through_any_of_its_types() {
        let lamp = Target::Group(TargetGroup::Lamp);
        // A desk lamp seen from point 0, a floor lamp from point 15 (the far corner), a book
        // from point 5.
        let t = task(
            301,
            &[
                (ObjectType::DeskLamp, 0),
                (ObjectType::FloorLamp, 15),
                (ObjectType::Book, 5),
            ],
        );
        assert!(t.has_target(lamp) && t.has_target(ObjectType::FloorLamp));
        let mut union: Vec<StateId> = t
            .goal_states(ObjectType::DeskLamp)
            .iter()
            .chain(t.goal_states(ObjectType::FloorLamp))
            .copied()
            .collect();
        union.sort_unstable();
        assert_eq!(t.goal_states(lamp), union.as_slice());
        // The shortest path goes to the nearer lamp, whichever type it is.
        let (dl, desk, floor) = (
            t.distances(lamp),
            t.distances(ObjectType::DeskLamp),
            t.distances(ObjectType::FloorLamp),
        );
        let mut both_nearer = [false; 2];
        for i in 0..t.graph.len() {
            let s = StateId(i as u32);
            let (a, b) = (desk.actions(s).unwrap(), floor.actions(s).unwrap());
            assert_eq!(dl.actions(s), Some(a.min(b)));
            both_nearer[usize::from(b < a)] = true;
        }
        assert_eq!(both_nearer, [true, true]);
        // Only a floor lamp in the scene: the target is still present.
        // (FloorPlan325 and 326 are test scenes of the paper split.)
        let only_floor = task(325, &[(ObjectType::FloorLamp, 15)]);
        assert!(only_floor.has_target(lamp) && !only_floor.has_target(ObjectType::DeskLamp));
        assert!(!task(326, &[(ObjectType::Book, 5)]).has_target(lamp));

        // Generated sets draw the group like any target; the file names it `Lamp`.
        let tasks = vec![only_floor, task(326, &[(ObjectType::Book, 5)])];
        let set = generate(&tasks, &lamp_targets, Split::Paper, SplitPart::Test, 8, 4).unwrap();
        assert!(set.episodes.iter().any(|e| e.target == lamp));
        assert!(
            set.episodes
                .iter()
                .all(|e| e.scene.number() == 326 || e.target == lamp)
        );
        let json = serde_json::to_string(&set.episodes[0]).unwrap();
        let first_lamp = set.episodes.iter().find(|e| e.target == lamp).unwrap();
        assert!(
            serde_json::to_string(first_lamp)
                .unwrap()
                .contains("\"target\":\"Lamp\"")
        );
        assert_eq!(
            serde_json::from_str::<Episode>(&json).unwrap(),
            set.episodes[0]
        );

        // The sampler weights the group by the instances of all its types: 2 lamps, 1 book.
        let tasks = vec![task(
            301,
            &[
                (ObjectType::DeskLamp, 0),
                (ObjectType::FloorLamp, 15),
                (ObjectType::Book, 5),
                (ObjectType::DeskLamp, 0),
            ],
        )];
        let mut sampler = TrainSampler::new(&tasks, &lamp_targets, 9).unwrap();
        let lamps = (0..3000)
            .filter(|_| sampler.sample(&tasks, &lamp_targets).2 == lamp)
            .count();
        // 3 of 4 instances are lamps: about 2250.
        assert!((2100..2400).contains(&lamps), "{lamps}");
    }

    #[test]
    fn bad_episode_files_name_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("eps.json");
        std::fs::write(&path, r#"[{"scene": "FloorPlan1", "start": {"x": 0.1, "z": 0, "rotation": 0, "horizon": 0}, "target": "Apple"}]"#).unwrap();
        let err = EpisodeSet::load(&path).unwrap_err().to_string();
        assert!(err.contains("episode 0") && err.contains("grid"), "{err}");
        std::fs::write(&path, r#"[{"scene": "FloorPlan1", "start": {"x": 0, "z": 0, "rotation": 0, "horizon": 0}, "target": "Robot"}]"#).unwrap();
        assert!(
            EpisodeSet::load(&path)
                .unwrap_err()
                .to_string()
                .contains("Robot")
        );
        std::fs::write(&path, "{").unwrap();
        assert!(EpisodeSet::load(&path).is_err());
    }
}

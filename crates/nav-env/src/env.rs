//! The navigation environment: the grid world of scene-core, the observations of perception's
//! prepared scenes, the task (find a target, success = Done while an instance of one of its
//! types is visible)
//! and the reward of reward-shaping.
//!
//! Stepping is a table lookup (next state), a slice lookup (observation) and a reward
//! evaluation; it allocates nothing unless the environment records trajectories
//! ([`NavEnv::record_trajectory`], off by default; evaluation turns it on).

use perception::Observation;
use reward_shaping::{
    AnyMemory, AnyReward, Privileged, Reward, RewardTerms, Sighting, StepContext,
};
use std::sync::Arc;

use scene_core::{Action, AgentState, Distances, ObjectType, RoomType, StateId, Target};

use crate::attribution::{partial_candidates, paying_sightings};
use crate::metrics::{EpisodeResult, Trajectory, TrajectoryStep};
use crate::scenes::{GoalPaths, SceneSet};

/// Step limits: training 30 (`--max-episode-length`), evaluation 100, 200 in living rooms
/// (docs/PROTOCOL.md §1.4). Every action counts, Done and failed moves included.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StepLimits {
    /// Training episodes.
    pub train: u32,
    /// Evaluation episodes in kitchens, bedrooms and bathrooms.
    pub eval: u32,
    /// Evaluation episodes in living rooms.
    pub eval_living_room: u32,
}

impl Default for StepLimits {
    fn default() -> Self {
        StepLimits {
            train: 30,
            eval: 100,
            eval_living_room: 200,
        }
    }
}

impl StepLimits {
    /// The evaluation limit for a room type.
    pub fn eval_for(&self, room: RoomType) -> u32 {
        if room == RoomType::LivingRoom {
            self.eval_living_room
        } else {
            self.eval
        }
    }
}

/// What one step returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The reward, by term.
    pub terms: RewardTerms,
    /// Whether the episode ended (a Done, or the step limit).
    pub done: bool,
    /// Whether it ended with a successful Done.
    pub success: bool,
}

/// One navigation episode in progress.
#[derive(Debug, Clone)]
pub struct NavEnv {
    scene: usize,
    room: RoomType,
    scene_number: u32,
    state: StateId,
    target: Target,
    steps: u32,
    max_steps: u32,
    done: bool,
    success: bool,
    goal: Arc<GoalPaths>,
    optimal: Option<u32>,
    optimal_m: Option<f32>,
    travelled_m: f32,
    reward_total: f32,
    terms_total: RewardTerms,
    memory: AnyMemory,
    sightings: Vec<Sighting>,
    /// Whether episodes record their [`Trajectory`].
    recording: bool,
    /// The episode's trajectory so far, when recording.
    trajectory: Option<Trajectory>,
    /// Objects seen visible / in frame so far this episode, when recording (for the partial
    /// reward candidates of [`TrajectoryStep::objects`]).
    seen_visible: Vec<u16>,
    seen_frame: Vec<u16>,
}

impl NavEnv {
    /// An environment whose reward memory fits `reward`; call [`NavEnv::reset`] before use.
    ///
    /// # Panics
    /// When the set is empty.
    pub fn new(set: &SceneSet, reward: &AnyReward) -> NavEnv {
        let g = set.tasks[0].graph.clone();
        NavEnv {
            scene: 0,
            room: set.tasks[0].room(),
            scene_number: set.tasks[0].id.number(),
            state: StateId(0),
            target: Target::Type(ObjectType::Floor),
            steps: 0,
            max_steps: 0,
            done: true,
            success: false,
            goal: Arc::new(GoalPaths {
                actions: g.distances_to([]),
                metres: Vec::new(),
            }),
            optimal: None,
            optimal_m: None,
            travelled_m: 0.0,
            reward_total: 0.0,
            terms_total: RewardTerms::ZERO,
            memory: reward.new_memory(),
            sightings: Vec::with_capacity(64),
            recording: false,
            trajectory: None,
            seen_visible: Vec::new(),
            seen_frame: Vec::new(),
        }
    }

    /// Whether the episodes from the next [`NavEnv::reset`] on record their trajectory (the
    /// start, and per step the action, the state and the reward terms) into
    /// [`EpisodeResult::trajectory`]. Off by default: training pays nothing for it.
    pub fn record_trajectory(&mut self, on: bool) {
        self.recording = on;
        if !on {
            self.trajectory = None;
        }
    }

    /// The trajectory of the episode so far, when recording.
    pub fn trajectory(&self) -> Option<&Trajectory> {
        self.trajectory.as_ref()
    }

    /// Starts an episode in scene `scene` (index into the set) at `start`, looking for
    /// `target` (a type, an object type's `into()`, or a group), ending after `max_steps` actions
    /// at most.
    ///
    /// # Panics
    /// When `start` is not a state of the scene (validate episode files first with
    /// [`SceneSet::check`]).
    pub fn reset(
        &mut self,
        set: &SceneSet,
        reward: &AnyReward,
        scene: usize,
        start: AgentState,
        target: impl Into<Target>,
        max_steps: u32,
    ) {
        let target = target.into();
        let task = &set.tasks[scene];
        self.scene = scene;
        self.room = task.room();
        self.scene_number = task.id.number();
        self.state = task
            .graph
            .id(&start)
            .expect("the start state belongs to the scene");
        self.target = target;
        self.steps = 0;
        self.max_steps = max_steps;
        self.done = false;
        self.success = false;
        // Shortest paths in actions and geodesic metres (for SPL in metres and the privileged
        // rewards), computed once per (scene, target) by the set.
        self.goal = set.goal_paths(scene, target);
        self.optimal = self.goal.actions.episode_len(self.state);
        self.optimal_m = {
            let d = self.goal.metres[task.graph.point_of(self.state)];
            d.is_finite().then_some(d)
        };
        self.travelled_m = 0.0;
        self.reward_total = 0.0;
        self.terms_total = RewardTerms::ZERO;
        reward.reset(&mut self.memory);
        self.trajectory = self.recording.then(|| Trajectory {
            grid_m: task.graph.step(),
            start: task.graph.state(self.state),
            steps: Vec::with_capacity(max_steps.min(1024) as usize),
        });
        self.seen_visible.clear();
        self.seen_frame.clear();
    }

    /// The current observation.
    pub fn observation<'w>(&self, set: &'w SceneSet) -> Observation<'w> {
        set.scenes[self.scene].observation(self.state)
    }

    /// The reward's memory (for the `reference-code` reward, what it carries across
    /// episodes: [`AnyMemory::visited_lists`]).
    pub fn memory(&self) -> &AnyMemory {
        &self.memory
    }

    /// The reward's memory, to restore what a checkpoint saved of it (the visited lists).
    pub fn memory_mut(&mut self) -> &mut AnyMemory {
        &mut self.memory
    }

    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The current state.
    pub fn state(&self) -> StateId {
        self.state
    }

    /// The episode's target.
    pub fn target(&self) -> Target {
        self.target
    }

    /// Shortest paths to the episode's goal states (what the oracle policy follows).
    pub fn distances(&self) -> &Distances {
        &self.goal.actions
    }

    /// The episode's step limit.
    pub fn max_steps(&self) -> u32 {
        self.max_steps
    }

    /// Actions taken so far.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// The episode's optimal length `L` (the node count of a shortest path to a state seeing
    /// the target: optimal actions + Done), `None` when no such state is reachable; what
    /// [`EpisodeResult::optimal`] will say.
    pub fn optimal(&self) -> Option<u32> {
        self.optimal
    }

    /// Scene index in the set.
    pub fn scene(&self) -> usize {
        self.scene
    }

    /// Applies `action` and pays the reward.
    ///
    /// # Panics
    /// When the episode has already ended.
    pub fn step(&mut self, set: &SceneSet, reward: &AnyReward, action: Action) -> StepOutcome {
        assert!(!self.done, "step after the end of the episode");
        let prepared = &set.scenes[self.scene];
        let graph = prepared.graph();
        self.steps += 1;
        let mut moved = 0.0;
        let success = if action == Action::Done {
            // Any instance of any of the target's types.
            self.target
                .types()
                .iter()
                .any(|t| prepared.type_visible(self.state, *t))
        } else {
            let next = graph.next(self.state, action);
            if next != self.state && action == Action::MoveAhead {
                let (a, b) = (graph.state(self.state), graph.state(next));
                let step = graph.step();
                moved = (((a.x - b.x).pow(2) + (a.z - b.z).pow(2)) as f32).sqrt() * step;
            }
            self.state = next;
            false
        };
        self.travelled_m += moved;
        let done = action == Action::Done || self.steps >= self.max_steps;
        let obs = prepared.observation(self.state);
        let res = prepared.resolution();
        self.sightings.clear();
        self.sightings
            .extend(obs.detections.iter().map(|d| Sighting {
                object: u32::from(d.object),
                object_type: d.object_type,
                visible: d.visible,
                box_area: d.box_area_fraction(res, res),
                mean_box_depth: d.box_depth,
            }));
        let privileged = Some(Privileged {
            geodesic: self.goal.metres[graph.point_of(self.state)],
            moved,
        });
        let ctx = StepContext {
            action,
            success,
            terminal: done,
            target: self.target,
            room: self.room,
            scene: self.scene_number,
            sightings: &self.sightings,
            privileged,
            state: Some(graph.state(self.state).into()),
        };
        // Recording keeps the reward's memory before the step, to ask it afterwards which
        // sightings paid the partial terms.
        let before = self.trajectory.as_ref().map(|_| self.memory.clone());
        let terms = reward.step(&mut self.memory, &ctx);
        if let (Some(t), Some(before)) = (self.trajectory.as_mut(), before) {
            let mut objects = partial_candidates(
                &self.sightings,
                self.target,
                &terms,
                &mut self.seen_visible,
                &mut self.seen_frame,
            );
            if !objects.is_empty() {
                let paid = paying_sightings(reward, &before, &ctx, &terms);
                if !paid.is_empty() {
                    objects = paid;
                }
            }
            t.steps.push(TrajectoryStep {
                action,
                state: graph.state(self.state),
                step_penalty: terms.step_penalty,
                success: terms.success,
                partial_target: terms.partial_target,
                partial_parents: terms.partial_parents,
                shaping: terms.shaping,
                objects,
            });
        }
        self.reward_total += terms.total();
        self.terms_total += terms;
        self.done = done;
        self.success = success;
        StepOutcome {
            terms,
            done,
            success,
        }
    }

    /// The sum of the reward terms so far.
    pub fn terms_total(&self) -> RewardTerms {
        self.terms_total
    }

    /// The result of the episode so far (call after it ended).
    pub fn result(&self, set: &SceneSet) -> EpisodeResult {
        EpisodeResult {
            scene: set.tasks[self.scene].id.to_string(),
            room: self.room,
            target: self.target,
            success: self.success,
            length: self.steps,
            optimal: self.optimal,
            travelled_m: self.travelled_m,
            optimal_m: self.optimal_m,
            reward: self.reward_total,
            trajectory: self.trajectory.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use scene_core::Rotation;

    use super::*;
    use crate::metrics::PathMetric;

    use crate::testutil::{binary, world};

    #[test]
    fn following_the_bfs_path_succeeds_with_spl_one() {
        let w = world();
        let r = binary();
        let task = &w.tasks()[0];
        let target = ObjectType::Toaster;
        assert!(task.has_target(target));
        let d = task.distances(target);
        // The start farthest from the goal among reachable states at horizon 0.
        let g = &task.graph;
        let start = (0..g.len())
            .map(|i| StateId(i as u32))
            .filter(|s| g.state(*s).horizon == 0)
            .max_by_key(|s| d.actions(*s).unwrap_or(0))
            .unwrap();
        let mut env = NavEnv::new(w, &r);
        env.reset(w, &r, 0, g.state(start), target, 200);
        let optimal = d.episode_len(start).unwrap();
        while d.actions(env.state()).unwrap() > 0 {
            let here = d.actions(env.state()).unwrap();
            let a = Action::ALL[..5]
                .iter()
                .copied()
                .find(|a| d.actions(g.next(env.state(), *a)) == Some(here - 1))
                .unwrap();
            let out = env.step(w, &r, a);
            assert!(!out.done);
            approx::assert_relative_eq!(out.terms.total(), -0.01);
        }
        let out = env.step(w, &r, Action::Done);
        assert!(out.done && out.success);
        approx::assert_relative_eq!(out.terms.total(), 5.0);
        let res = env.result(w);
        assert_eq!(res.length, optimal);
        approx::assert_relative_eq!(res.spl(PathMetric::Actions), 1.0);
        assert!(res.optimal_m.is_some());
        assert!(res.travelled_m >= res.optimal_m.unwrap() - 1e-4);
    }

    #[test]
    fn a_wrong_done_fails_and_the_cap_ends_episodes() {
        let w = world();
        let r = binary();
        let task = &w.tasks()[0];
        let target = ObjectType::Toaster;
        let g = &task.graph;
        let away = (0..g.len())
            .map(|i| StateId(i as u32))
            .find(|s| !w.scene(0).type_visible(*s, target))
            .unwrap();
        let mut env = NavEnv::new(w, &r);
        env.reset(w, &r, 0, g.state(away), target, 100);
        let out = env.step(w, &r, Action::Done);
        assert!(out.done && !out.success);
        approx::assert_relative_eq!(out.terms.total(), -0.01);
        // Three turns with a cap of 3.
        env.reset(w, &r, 0, g.state(away), target, 3);
        assert!(!env.step(w, &r, Action::RotateLeft).done);
        assert!(!env.step(w, &r, Action::RotateLeft).done);
        let last = env.step(w, &r, Action::RotateLeft);
        assert!(last.done && !last.success);
        assert_eq!(env.result(w).length, 3);
        let _ = Rotation::COUNT;
    }

    #[test]
    fn play_records_trajectories_that_match_the_results() {
        let (w, r) = (world(), binary());
        let list = crate::testutil::episodes(6, 11);
        let mut policy = crate::RandomPolicy::new(3);
        let opts = crate::PlayOptions {
            envs: 4,
            ..crate::PlayOptions::default()
        };
        let results = crate::play(&mut policy, w, &r, &list, &opts, &scene_core::Silent).unwrap();
        let g = &w.tasks()[0].graph;
        for (e, res) in list.iter().zip(&results) {
            let t = res.trajectory.as_ref().expect("play records trajectories");
            assert_eq!(t.start, e.start.state().unwrap());
            assert_eq!(t.steps.len(), res.length as usize);
            approx::assert_relative_eq!(t.grid_m, 0.25);
            // Replaying the recorded actions from the start gives the recorded states.
            let mut s = g.id(&t.start).unwrap();
            for st in &t.steps {
                if st.action != Action::Done {
                    s = g.next(s, st.action);
                }
                assert_eq!(g.state(s), st.state);
            }
            assert_eq!(
                t.steps.last().unwrap().action == Action::Done && res.success,
                res.success
            );
            assert_eq!(t.end(), t.steps.last().unwrap().state);
            let sum: f32 = t.steps.iter().map(|s| s.terms().total()).sum();
            approx::assert_relative_eq!(sum, res.reward, epsilon = 1e-4);
            // The file form round-trips.
            let back: EpisodeResult =
                serde_json::from_str(&serde_json::to_string(res).unwrap()).unwrap();
            assert_eq!(&back, res);
        }
        // Training environments record nothing.
        let mut env = NavEnv::new(w, &r);
        env.reset(w, &r, 0, g.state(StateId(0)), ObjectType::Toaster, 5);
        env.step(w, &r, Action::RotateLeft);
        assert!(env.trajectory().is_none());
        assert!(env.result(w).trajectory.is_none());
    }

    /// A hand-made bedroom (named FloorPlan301): a 10 m room with a desk lamp 1.2 m north of the
    /// grid's centre and a floor lamp 1.2 m south of it, grid points within 0.5 m of the
    /// centre, prepared at 16 px.
    fn lamp_room() -> SceneSet {
        use nalgebra::{Point3, Vector3};
        use perception::vocab::Vocabulary;
        use perception::{PerceptionConfig, PreparedScene};
        use scene_core::{Aabb, Grid, GridPoint, Scene, SceneObject};
        let object = |id: &str, t: ObjectType, c: (f32, f32, f32), s: (f32, f32, f32)| {
            let aabb = Aabb::new(Point3::new(c.0, c.1, c.2), Vector3::new(s.0, s.1, s.2));
            SceneObject {
                id: id.into(),
                object_type: t,
                asset_id: None,
                position: aabb.center,
                rotation: Vector3::zeros(),
                aabb,
                obb: None,
                parents: Vec::new(),
                receptacle: false,
                pickupable: false,
                sim_visible: None,
                sim_distance: None,
            }
        };
        let objects = vec![
            object(
                "Floor|0",
                ObjectType::Floor,
                (0.0, -0.05, 0.0),
                (10.0, 0.1, 10.0),
            ),
            object(
                "DeskLamp|1",
                ObjectType::DeskLamp,
                (0.0, 1.0, 1.2),
                (0.4, 0.6, 0.4),
            ),
            object(
                "FloorLamp|2",
                ObjectType::FloorLamp,
                (0.0, 1.0, -1.2),
                (0.4, 0.6, 0.4),
            ),
        ];
        let points = (-2..=2)
            .flat_map(|x| (-2..=2).map(move |z| GridPoint { x, z }))
            .collect();
        let id: scene_core::SceneId = "FloorPlan301".parse().unwrap();
        let scene = Scene {
            name: id.to_string(),
            id: Some(id),
            room_type: id.room_type(),
            objects,
            floor: 0,
            grid: Grid::new(0.25, points).unwrap(),
        };
        let vocab = Vocabulary::from_names(["DeskLamp", "FloorLamp"]).unwrap();
        let cfg = PerceptionConfig::with_resolution(16);
        let p = PreparedScene::build(&scene, &vocab, &cfg).unwrap();
        SceneSet::new(vec![Arc::new(p)]).unwrap()
    }

    #[test]
    fn a_lamp_episode_succeeds_on_a_floor_lamp_and_its_path_is_the_nearer_lamps() {
        use scene_core::TargetGroup;
        let w = lamp_room();
        let r = binary();
        let lamp = Target::Group(TargetGroup::Lamp);
        let p = w.scene(0);
        let g = p.graph();
        let (desk, floor) = (ObjectType::DeskLamp, ObjectType::FloorLamp);
        // Optimal lengths: the nearer of the two types, from every state.
        let (dl, dd, df) = (
            w.goal_paths(0, lamp),
            w.goal_paths(0, desk),
            w.goal_paths(0, floor),
        );
        let mut nearer = [false; 2];
        for i in 0..g.len() {
            let s = StateId(i as u32);
            let (a, b) = (dd.actions.episode_len(s), df.actions.episode_len(s));
            let want = match (a, b) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            assert_eq!(dl.actions.episode_len(s), want, "state {i}");
            if let (Some(a), Some(b)) = (a, b) {
                nearer[usize::from(b < a)] = true;
            }
            let m = dl.metres[g.point_of(s)];
            let want_m = dd.metres[g.point_of(s)].min(df.metres[g.point_of(s)]);
            // Both infinite where no lamp is reachable, else equal within rounding.
            let same = if want_m.is_finite() {
                (m - want_m).abs() < 1e-5
            } else {
                m.is_infinite()
            };
            assert!(same, "state {i}: {m} {want_m}");
        }
        assert_eq!(
            nearer,
            [true, true],
            "each lamp is the nearer one somewhere"
        );
        // A state that sees the floor lamp and not the desk lamp: Done succeeds for Lamp and
        // FloorLamp, fails for DeskLamp.
        let only_floor = (0..g.len())
            .map(|i| StateId(i as u32))
            .find(|s| p.type_visible(*s, floor) && !p.type_visible(*s, desk))
            .expect("the floor lamp is seen alone from some state");
        for (target, success) in [(lamp, true), (floor.into(), true), (desk.into(), false)] {
            let mut env = NavEnv::new(&w, &r);
            env.reset(&w, &r, 0, g.state(only_floor), target, 10);
            assert_eq!(env.target(), target);
            let out = env.step(&w, &r, Action::Done);
            assert!(out.done);
            assert_eq!(out.success, success, "{target}");
            let result = env.result(&w);
            assert_eq!(result.target, target);
            assert_eq!(result.success, success);
        }
        // Following the BFS path to the nearest lamp from a state that sees neither succeeds
        // in the optimal number of actions.
        let start = (0..g.len())
            .map(|i| StateId(i as u32))
            .filter(|s| dl.actions.actions(*s).is_some_and(|a| a > 0))
            .max_by_key(|s| dl.actions.actions(*s))
            .unwrap();
        let mut env = NavEnv::new(&w, &r);
        env.reset(&w, &r, 0, g.state(start), lamp, 50);
        let mut state = start;
        while dl.actions.actions(state) != Some(0) {
            let next = Action::ALL
                .iter()
                .copied()
                .filter(|a| *a != Action::Done)
                .find(|a| {
                    let n = g.next(state, *a);
                    dl.actions.actions(n) < dl.actions.actions(state)
                        && dl.actions.actions(n).is_some()
                })
                .expect("a step down the BFS");
            env.step(&w, &r, next);
            state = env.state();
        }
        assert!(env.step(&w, &r, Action::Done).success);
        let result = env.result(&w);
        assert_eq!(Some(result.length), result.optimal);
    }

    #[test]
    fn episodes_are_checked_against_the_world() {
        let w = world();
        let good = crate::episodes::Episode {
            scene: "FloorPlan1".parse().unwrap(),
            start: crate::episodes::StartPose::of(&w.tasks()[0].graph.state(StateId(0))),
            target: ObjectType::Apple.into(),
        };
        assert!(w.check(std::slice::from_ref(&good)).is_ok());
        let mut far = good.clone();
        far.start.x += 100.0;
        assert!(
            w.check(&[far])
                .unwrap_err()
                .to_string()
                .contains("not a state")
        );
        let mut other = good;
        other.scene = "FloorPlan2".parse().unwrap();
        assert!(
            w.check(&[other])
                .unwrap_err()
                .to_string()
                .contains("not loaded")
        );
    }
}

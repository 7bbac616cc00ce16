//! Evaluation metrics exactly as the reference computes them (docs/PROTOCOL.md §5): success rate, SPL
//! with path lengths in actions (and optionally metres), the `L ≥ 1` / `L ≥ 5` buckets, per
//! room type, and mean and standard deviation over runs.

use std::collections::BTreeMap;

use reward_shaping::RewardTerms;
use scene_core::{Action, AgentState, RoomType, Target};
use serde::{Deserialize, Serialize};

/// How SPL measures path length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PathMetric {
    /// Actions on the state graph, rotations and looks included, the optimal length being the
    /// node count of the BFS path (= optimal actions + Done). The reference's convention.
    #[default]
    Actions,
    /// Metres travelled on the floor (Habitat's): turning is free.
    Metres,
}

/// What one evaluation episode produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Scene name.
    pub scene: String,
    /// Room type.
    pub room: RoomType,
    /// The target.
    pub target: Target,
    /// Whether the episode ended with a successful Done.
    pub success: bool,
    /// Actions taken, Done and failed moves included.
    pub length: u32,
    /// Optimal episode length `L` (node count of the shortest path to a state where the target
    /// is visible, i.e. optimal actions + Done); `None` when no such state is reachable.
    pub optimal: Option<u32>,
    /// Metres travelled.
    pub travelled_m: f32,
    /// Geodesic metres from the start to the nearest point from which the target is visible.
    pub optimal_m: Option<f32>,
    /// Sum of rewards.
    pub reward: f32,
    /// The start and every step, when the environment recorded them
    /// ([`crate::NavEnv::record_trajectory`]; evaluation does). Absent from older result
    /// files and from training episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<Trajectory>,
}

/// An episode's path, enough to draw it without playing it again: the start state and, per
/// action, the state it led to and the reward it paid.
///
/// States are [`AgentState`]s: `x` and `z` in grid cells (world metres = cells × `grid_m`),
/// `rotation` and `horizon` in degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// The grid step in metres (0.25).
    pub grid_m: f32,
    /// The start state.
    pub start: AgentState,
    /// One entry per action, in order (as many as [`EpisodeResult::length`]).
    pub steps: Vec<TrajectoryStep>,
}

impl Trajectory {
    /// The state after the last step (the start for an empty trajectory).
    pub fn end(&self) -> AgentState {
        self.steps.last().map_or(self.start, |s| s.state)
    }
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

/// One action of a [`Trajectory`]. Reward terms that are zero are left out of the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryStep {
    /// The action taken.
    pub action: Action,
    /// The state it led to (unchanged by a failed move, a turn past a limit, or Done).
    #[serde(flatten)]
    pub state: AgentState,
    /// [`RewardTerms::step_penalty`].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub step_penalty: f32,
    /// [`RewardTerms::success`].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub success: f32,
    /// [`RewardTerms::partial_target`].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub partial_target: f32,
    /// [`RewardTerms::partial_parents`].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub partial_parents: f32,
    /// [`RewardTerms::shaping`].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub shaping: f32,
    /// At a step that paid a partial reward, the objects that paid it (indices into the
    /// scene's objects): the sightings without which the reward would have paid different
    /// partial terms (asked of the reward, leaving one sighting out at a time). When no single
    /// sighting makes a difference, the candidates: objects of the target type for
    /// `partial_target`, of other types for `partial_parents`, that became visible for the first
    /// time in the episode at this step; failing that, that came into frame for the first time;
    /// failing that, all visible ones.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub objects: Vec<u16>,
}

impl TrajectoryStep {
    /// The step's reward by term.
    pub fn terms(&self) -> RewardTerms {
        RewardTerms {
            step_penalty: self.step_penalty,
            success: self.success,
            partial_target: self.partial_target,
            partial_parents: self.partial_parents,
            shaping: self.shaping,
        }
    }
}

impl EpisodeResult {
    /// SPL of this episode under `metric`: `S · L / max(P, L)`; 0 on failure or an unreachable
    /// goal.
    pub fn spl(&self, metric: PathMetric) -> f64 {
        if !self.success {
            return 0.0;
        }
        match metric {
            PathMetric::Actions => match self.optimal {
                Some(l) => f64::from(l) / f64::from(self.length.max(l)),
                None => 0.0,
            },
            PathMetric::Metres => match self.optimal_m {
                Some(l) => {
                    let p = self.travelled_m.max(l);
                    if p <= 0.0 {
                        1.0
                    } else {
                        f64::from(l) / f64::from(p)
                    }
                }
                None => 0.0,
            },
        }
    }

    /// Whether the episode falls in the `L ≥ k` bucket (an unreachable goal counts as
    /// infinitely long, as in the reference).
    pub fn in_bucket(&self, k: u32) -> bool {
        self.optimal.is_none_or(|l| l >= k)
    }
}

/// Success rate and SPL over a set of episodes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Rates {
    /// Number of episodes.
    pub episodes: usize,
    /// Success rate in [0, 1].
    pub success: f64,
    /// Mean SPL in [0, 1].
    pub spl: f64,
}

impl Rates {
    fn of<'a>(results: impl Iterator<Item = &'a EpisodeResult>, metric: PathMetric) -> Rates {
        let (mut n, mut s, mut spl) = (0usize, 0usize, 0.0f64);
        for r in results {
            n += 1;
            s += usize::from(r.success);
            spl += r.spl(metric);
        }
        if n == 0 {
            return Rates::default();
        }
        Rates {
            episodes: n,
            success: s as f64 / n as f64,
            spl: spl / n as f64,
        }
    }
}

/// The reference's table: all episodes (`L ≥ 1`) and `L ≥ 5`, pooled and per room type.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Summary {
    /// The SPL path metric used.
    pub metric: PathMetric,
    /// All episodes (`L ≥ 1`).
    pub all: Rates,
    /// Episodes with `L ≥ 5`.
    pub long: Rates,
    /// Per room type: (`L ≥ 1`, `L ≥ 5`).
    pub per_room: BTreeMap<RoomType, (Rates, Rates)>,
}

impl Summary {
    /// Pools `results` (means over all episodes, no per-room averaging, as the reference).
    pub fn of(results: &[EpisodeResult], metric: PathMetric) -> Summary {
        let mut per_room = BTreeMap::new();
        for room in RoomType::ALL {
            let rs: Vec<&EpisodeResult> = results.iter().filter(|r| r.room == room).collect();
            if !rs.is_empty() {
                per_room.insert(
                    room,
                    (
                        Rates::of(rs.iter().copied(), metric),
                        Rates::of(rs.iter().copied().filter(|r| r.in_bucket(5)), metric),
                    ),
                );
            }
        }
        Summary {
            metric,
            all: Rates::of(results.iter(), metric),
            long: Rates::of(results.iter().filter(|r| r.in_bucket(5)), metric),
            per_room,
        }
    }
}

/// Mean and standard deviation of a statistic over runs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MeanStd {
    /// Mean over runs.
    pub mean: f64,
    /// Population standard deviation over runs (`statistics.pstdev`, as the reference's
    /// `full_eval.py`); 0 for a single run.
    pub std: f64,
    /// Number of runs.
    pub runs: usize,
}

impl MeanStd {
    /// Mean and population standard deviation of `xs`.
    pub fn of(xs: &[f64]) -> MeanStd {
        if xs.is_empty() {
            return MeanStd::default();
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        MeanStd {
            mean,
            std: var.sqrt(),
            runs: xs.len(),
        }
    }
}

/// The four headline numbers over several runs (SR and SPL, `L ≥ 1` and `L ≥ 5`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RunStats {
    /// Success rate, all episodes.
    pub success: MeanStd,
    /// SPL, all episodes.
    pub spl: MeanStd,
    /// Success rate, `L ≥ 5`.
    pub success_long: MeanStd,
    /// SPL, `L ≥ 5`.
    pub spl_long: MeanStd,
}

impl RunStats {
    /// Statistics over the summaries of several runs.
    pub fn of(runs: &[Summary]) -> RunStats {
        let pick =
            |f: &dyn Fn(&Summary) -> f64| MeanStd::of(&runs.iter().map(f).collect::<Vec<_>>());
        RunStats {
            success: pick(&|s| s.all.success),
            spl: pick(&|s| s.all.spl),
            success_long: pick(&|s| s.long.success),
            spl_long: pick(&|s| s.long.spl),
        }
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;

    use super::*;

    fn ep(success: bool, length: u32, optimal: Option<u32>, room: RoomType) -> EpisodeResult {
        EpisodeResult {
            scene: "FloorPlan21".into(),
            room,
            target: scene_core::ObjectType::Toaster.into(),
            success,
            length,
            optimal,
            travelled_m: 0.0,
            optimal_m: None,
            reward: 0.0,
            trajectory: None,
        }
    }

    #[test]
    fn spl_of_scripted_episodes() {
        // Optimal 4 nodes (3 moves + Done), took 8 actions: 0.5.
        assert_relative_eq!(
            ep(true, 8, Some(4), RoomType::Kitchen).spl(PathMetric::Actions),
            0.5
        );
        assert_relative_eq!(
            ep(false, 4, Some(4), RoomType::Kitchen).spl(PathMetric::Actions),
            0.0
        );
        assert_relative_eq!(
            ep(true, 4, None, RoomType::Kitchen).spl(PathMetric::Actions),
            0.0
        );
        // A length below the optimum cannot happen, but SPL stays in [0, 1].
        assert_relative_eq!(
            ep(true, 2, Some(4), RoomType::Kitchen).spl(PathMetric::Actions),
            1.0
        );
        let mut m = ep(true, 5, Some(3), RoomType::Kitchen);
        m.optimal_m = Some(1.0);
        m.travelled_m = 2.5;
        assert_relative_eq!(m.spl(PathMetric::Metres), 0.4);
        m.optimal_m = Some(0.0);
        m.travelled_m = 0.0;
        assert_relative_eq!(m.spl(PathMetric::Metres), 1.0);
    }

    #[test]
    fn buckets_and_pooling() {
        let rs = vec![
            ep(true, 4, Some(2), RoomType::Kitchen),  // L<5: SPL 0.5
            ep(true, 10, Some(5), RoomType::Kitchen), // L≥5: SPL 0.5
            ep(false, 30, Some(9), RoomType::Bedroom),
            ep(false, 30, None, RoomType::Bedroom), // unreachable counts as long
        ];
        let s = Summary::of(&rs, PathMetric::Actions);
        assert_eq!(s.all.episodes, 4);
        assert_relative_eq!(s.all.success, 0.5);
        assert_relative_eq!(s.all.spl, 0.25);
        assert_eq!(s.long.episodes, 3);
        assert_relative_eq!(s.long.success, 1.0 / 3.0);
        assert_relative_eq!(s.long.spl, 0.5 / 3.0);
        let (k_all, k_long) = s.per_room[&RoomType::Kitchen];
        assert_relative_eq!(k_all.success, 1.0);
        assert_eq!(k_long.episodes, 1);
        assert!(!s.per_room.contains_key(&RoomType::Bathroom));
        assert_eq!(Summary::of(&[], PathMetric::Actions).all.episodes, 0);
    }

    #[test]
    fn results_without_a_trajectory_still_load_and_zero_terms_are_left_out() {
        let old = r#"{"scene":"FloorPlan21","room":"kitchen","target":"Toaster","success":true,
            "length":4,"optimal":4,"travelled_m":0.5,"optimal_m":0.5,"reward":5.0}"#;
        let r: EpisodeResult = serde_json::from_str(old).unwrap();
        assert!(r.trajectory.is_none());
        assert!(!serde_json::to_string(&r).unwrap().contains("trajectory"));
        let step = TrajectoryStep {
            action: Action::MoveAhead,
            state: AgentState {
                x: 3,
                z: -4,
                rotation: scene_core::Rotation::from_degrees(90).unwrap(),
                horizon: 30,
            },
            step_penalty: -0.01,
            success: 0.0,
            partial_target: 0.0,
            partial_parents: 0.5,
            shaping: 0.0,
            objects: vec![7],
        };
        let json = serde_json::to_value(&step).unwrap();
        assert_eq!(
            json,
            serde_json::json!({"action": "MoveAhead", "x": 3, "z": -4, "rotation": 90,
                "horizon": 30, "step_penalty": -0.01f32, "partial_parents": 0.5, "objects": [7]})
        );
        let back: TrajectoryStep = serde_json::from_value(json).unwrap();
        assert_eq!(back, step);
        approx::assert_relative_eq!(back.terms().total(), 0.49);
    }

    #[test]
    fn mean_and_population_std() {
        let m = MeanStd::of(&[0.2, 0.4]);
        assert_relative_eq!(m.mean, 0.3);
        assert_relative_eq!(m.std, 0.1);
        assert_relative_eq!(MeanStd::of(&[0.5]).std, 0.0);
        let runs = vec![
            Summary::of(
                &[ep(true, 4, Some(4), RoomType::Kitchen)],
                PathMetric::Actions,
            ),
            Summary::of(
                &[ep(false, 4, Some(4), RoomType::Kitchen)],
                PathMetric::Actions,
            ),
        ];
        let st = RunStats::of(&runs);
        assert_relative_eq!(st.success.mean, 0.5);
        assert_relative_eq!(st.success.std, 0.5);
        assert_eq!(st.spl.runs, 2);
    }
}

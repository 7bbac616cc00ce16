//! `RewardCore`: one of reward-shaping's rewards on data from the caller's own simulator. The
//! caller describes each step (the action, success, the objects in frame with their box area
//! and mean box depth) and gets the reward's terms back; the reward keeps its episode memory.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use reward_shaping::{
    AnyMemory, AnyReward, PriorConfig, Privileged, RelationPrior, Reward, RewardConfig, Sighting,
    StateKey, StepContext,
};
use scene_core::{Action, ObjectType, RoomType, Split, Target};

use crate::vector::{TERM_NAMES, term_row};
use crate::world::parse;

/// One reward and its memory of the current episode.
#[pyclass(module = "objnav._objnav")]
pub(crate) struct RewardCore {
    reward: AnyReward,
    memory: AnyMemory,
    sightings: Vec<Sighting>,
}

#[pymethods]
impl RewardCore {
    /// The reward `config` (JSON of a `[reward]` table) describes; Pr(t | p) from `prior`
    /// (JSON of a `[prior]` table) read from the data for `split`'s targets.
    #[new]
    #[pyo3(signature = (config, prior=None, split="paper", data_dir=None))]
    fn new(
        config: &str,
        prior: Option<&str>,
        split: &str,
        data_dir: Option<PathBuf>,
    ) -> PyResult<RewardCore> {
        let data_dir_arg = data_dir;
        let config: RewardConfig = serde_json::from_str(config)
            .map_err(|e| PyValueError::new_err(format!("reward: {e}")))?;
        let prior: PriorConfig = match prior {
            Some(p) => {
                serde_json::from_str(p).map_err(|e| PyValueError::new_err(format!("prior: {e}")))?
            }
            None => PriorConfig::default(),
        };
        let split: Split = parse("split", split)?;
        let reward = if config.needs_prior() {
            let data =
                crate::world::data_dir(data_dir_arg.as_deref()).map_err(PyValueError::new_err)?;
            nav_env::build_reward(&config, &prior, &data, split).map_err(|e| e.to_string())
        } else {
            // No prior needed: no data folder either (the shipped data is not unpacked).
            config
                .build(&Arc::new(RelationPrior::empty()))
                .map_err(|e| e.to_string())
        }
        .map_err(|e| PyValueError::new_err(format!("reward: {e}")))?;
        let memory = reward.new_memory();
        Ok(RewardCore {
            reward,
            memory,
            sightings: Vec::new(),
        })
    }

    /// Forgets the episode (what the reward keeps across episodes, it keeps).
    fn reset(&mut self) {
        self.reward.reset(&mut self.memory);
    }

    /// The terms of one step: `sightings` are `(object, type, visible, box_area,
    /// mean_box_depth)` of every object instance in frame after the step.
    #[pyo3(signature = (action, target, room, sightings, *, success=false, terminal=None,
        scene=0, geodesic=None, moved=0.0, state=None))]
    #[expect(clippy::too_many_arguments, reason = "Python keyword arguments")]
    fn step(
        &mut self,
        action: &str,
        target: &str,
        room: &str,
        sightings: Vec<(u32, String, bool, f32, f32)>,
        success: bool,
        terminal: Option<bool>,
        scene: u32,
        geodesic: Option<f32>,
        moved: f32,
        state: Option<(i32, i32, u8, i32)>,
    ) -> PyResult<Vec<(&'static str, f32)>> {
        let action: Action = parse("action", action)?;
        let target: Target = parse("target", target)?;
        let room: RoomType = parse("room", room)?;
        self.sightings.clear();
        for (object, ty, visible, box_area, mean_box_depth) in sightings {
            let object_type: ObjectType = parse("object type", &ty)?;
            if !(box_area > 0.0 && box_area <= 1.0) {
                return Err(PyValueError::new_err(format!(
                    "object {object}: box_area {box_area} is not in (0, 1]"
                )));
            }
            self.sightings.push(Sighting {
                object,
                object_type,
                visible,
                box_area,
                mean_box_depth,
            });
        }
        self.sightings.sort_by_key(|s| s.object);
        if let Some(w) = self
            .sightings
            .windows(2)
            .find(|w| w[0].object == w[1].object)
        {
            return Err(PyValueError::new_err(format!(
                "object {} is in the sightings twice",
                w[0].object
            )));
        }
        if success && action != Action::Done {
            return Err(PyValueError::new_err("success is only possible with Done"));
        }
        let mut ctx = StepContext::new(action, target, room, &self.sightings);
        ctx.success = success;
        ctx.terminal = terminal.unwrap_or(action == Action::Done);
        ctx.scene = scene;
        ctx.privileged = geodesic.map(|geodesic| Privileged { geodesic, moved });
        ctx.state = state.map(|(x, z, rotation, horizon)| StateKey {
            x,
            z,
            rotation,
            horizon,
        });
        let terms = self.reward.step(&mut self.memory, &ctx);
        Ok(TERM_NAMES.into_iter().zip(term_row(&terms)).collect())
    }
}

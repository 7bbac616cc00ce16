//! scene → perception → reward → agent, one step, on a real scene.

use std::sync::Arc;

use agents::burn::prelude::*;
use agents::{ActorCritic, AnyConfig, Encoder, Inputs, ModelKind, Preset, Priors};
use nav_env::NavEnv;
use nav_tests::{data, reward_of, small_world};
use reward_shaping::TargetSet;
use scene_core::{Action, ObjectType, RoomType};

#[test]
fn one_step_through_every_layer() {
    let dir = tempfile::tempdir().unwrap();
    let (cfg, world) = small_world(dir.path());
    let reward = reward_of(&cfg, "depth");
    let task = &world.tasks()[0];
    let target = ObjectType::Toaster;
    assert!(
        TargetSet::Paper
            .targets(RoomType::Kitchen)
            .contains(&target.into())
    );
    let start = task
        .graph
        .state(task.graph.id_of(0, scene_core::Rotation::from_steps(0), 0));
    let mut env = NavEnv::new(&world, &reward);
    env.reset(&world, &reward, 0, start, target, 30);
    let priors = Arc::new(Priors::load(data()).unwrap());
    let device = Device::flex();
    for kind in ModelKind::ALL {
        let model = AnyConfig::preset(kind, Preset::Compact)
            .init(&priors, &device)
            .unwrap();
        let encoder = Encoder::for_config(priors.clone(), &model.config());
        let mut inputs = Inputs::zeros(model.info().layout, 1);
        encoder.write(
            &mut inputs,
            0,
            &env.observation(&world),
            &encoder.target(target).unwrap(),
        );
        let out = model.forward(&inputs, model.initial_state(1));
        assert_eq!(out.logits.dims(), [1, 6], "{kind}");
        let logits = agents::to_vec(out.logits);
        assert!(logits.iter().all(|x| x.is_finite()), "{kind}: {logits:?}");
    }
    let o = env.step(&world, &reward, Action::RotateRight);
    assert!(!o.done);
    assert!(o.terms.total().is_finite());
    // The step penalty is always paid on a non-terminal step of the depth reward.
    approx::assert_relative_eq!(o.terms.step_penalty, -0.01);
}

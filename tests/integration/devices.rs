//! burn's GPU backends against its CPU one (`--features wgpu`; `.ci/run` runs this on mesa's
//! lavapipe, a Vulkan driver in software): the same model, built from the same seed on both
//! devices, computes the same forward pass and takes the same A3C update within float
//! tolerance, and a checkpoint written on one device loads on the other.

use std::time::Instant;

use agents::burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use agents::burn::prelude::{Device, Module as _};
use agents::{
    A3cLossConfig, ActorCritic as _, AnyModel, Inputs, LossTargets, ModelKind, Preset, Priors,
    Rollout, to_vec,
};
use nav_tests::data;
use trainer::compute::Compute;

/// Fixed inputs of `rows` rows, different in every row and step.
fn inputs(model: &AnyModel, rows: usize, step: usize) -> Inputs {
    let mut i = Inputs::zeros(model.info().layout, rows);
    let fill = |v: &mut [f32], period: usize, scale: f32| {
        for (k, x) in v.iter_mut().enumerate() {
            *x = ((k + 3 * step) % period) as f32 * scale;
        }
    };
    fill(&mut i.visual, 7, 0.1);
    fill(&mut i.target, 5, 0.2);
    fill(&mut i.objstate, 3, 0.3);
    i
}

/// The logits and values of one forward pass from the initial state.
fn outputs(model: &AnyModel) -> Vec<f32> {
    let out = model.forward(&inputs(model, 2, 0), model.initial_state(2));
    let mut v = to_vec(out.logits);
    v.extend(to_vec(out.value));
    v
}

/// One A3C update as the trainer's re-forward path makes it: a 3-step rollout of two rows,
/// the loss with fixed actions, advantages and returns, backward, global AMSGrad step.
fn updated(model: AnyModel) -> AnyModel {
    let (rows, steps) = (2, 3);
    let mut rollout = Rollout::new(model.info().layout, rows);
    for t in 0..steps {
        rollout.push(&inputs(&model, rows, t + 1), &[false; 2]);
    }
    let out = model.unroll(&rollout, model.initial_state(rows));
    let n = rows * steps;
    let actions: Vec<usize> = (0..n).map(|k| k % agents::NUM_ACTIONS).collect();
    let advantages: Vec<f32> = (0..n).map(|k| 0.5 - 0.1 * k as f32).collect();
    let returns: Vec<f32> = (0..n).map(|k| 1.0 - 0.05 * k as f32).collect();
    let loss = A3cLossConfig::new().loss(
        out.logits,
        out.values,
        LossTargets {
            actions: &actions,
            advantages: &advantages,
            returns: &returns,
            weights: None,
        },
    );
    let grads = GradientsParams::from_grads(loss.total.backward(), &model);
    let mut opt: ModuleOptimizer = AdamConfig::new()
        .with_epsilon(1e-3)
        .with_amsgrad(true)
        .init();
    opt.step(1e-2, model, grads)
}

fn largest_gap(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn a3c_computes_and_updates_alike_on_wgpu_and_the_cpu() {
    let wgpu = Compute::Wgpu.device().unwrap_or_else(|e| {
        panic!(
            "{e}: this test needs a wgpu adapter (on Debian: apt-get install mesa-vulkan-drivers)"
        )
    });
    let priors = Priors::load(data()).unwrap();
    let config = agents::AnyConfig::preset(ModelKind::A3c, Preset::Compact).with_seed(3);
    let started = Instant::now();
    let on = |device: &Device| config.init(&priors, &device.clone().autodiff()).unwrap();
    let (cpu, gpu) = (on(&Device::flex()), on(&wgpu));

    let forward_gap = largest_gap(&outputs(&cpu), &outputs(&gpu));
    eprintln!(
        "forward: {forward_gap:e} apart ({:.1} s)",
        started.elapsed().as_secs_f64()
    );
    assert!(
        forward_gap < 1e-4,
        "one forward on wgpu is {forward_gap} from the CPU's"
    );

    let before = outputs(&cpu);
    let (cpu, gpu) = (updated(cpu), updated(gpu));
    let after = outputs(&cpu);
    let moved = largest_gap(&before, &after);
    let update_gap = largest_gap(&after, &outputs(&gpu));
    eprintln!(
        "update: {update_gap:e} apart, moved {moved:e} ({:.1} s)",
        started.elapsed().as_secs_f64()
    );
    assert!(moved > 1e-3, "the update moved the outputs by only {moved}");
    assert!(
        update_gap < 1e-4 + 1e-3 * moved,
        "after one update wgpu is {update_gap} from the CPU (the update moved {moved})"
    );

    // A checkpoint written from the wgpu model loads on the CPU with the same outputs.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model");
    agents::checkpoint::save(&gpu.valid(), &path).unwrap();
    let (loaded, _) = agents::checkpoint::load(&path, &Device::flex()).unwrap();
    let moved_gap = largest_gap(&outputs(&loaded), &outputs(&cpu));
    assert!(moved_gap < 1e-4 + 1e-3 * moved, "{moved_gap}");
    eprintln!("done in {:.1} s", started.elapsed().as_secs_f64());
}

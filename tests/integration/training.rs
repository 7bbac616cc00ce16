//! The trainer on real prepared scenes: a short run learns, a killed run resumes, and a seeded
//! one-worker run is deterministic; the manifest records every session and evaluation results
//! are named by checkpoint, episode set and policy mode.

use std::path::Path;

use nav_env::episodes::generate;
use nav_tests::{data, world_of};
use scene_core::Silent;
use scene_core::{Split, SplitPart};
use trainer::config::RunConfig;
use trainer::eval::{EvalOverrides, evaluate_run};
use trainer::manifest::Manifest;
use trainer::train::{resume, train};

/// The scene of the training tests: FloorPlan405, the smallest training bathroom (27 points),
/// where a policy learns within seconds.
const SCENE: &str = "FloorPlan405";

/// A configuration that learns within seconds: one small bathroom, 64 px, A3C at compact size
/// with 8 lockstep environments, short rollouts and a larger learning rate.
fn fast(prepared: &Path, episodes: u64) -> RunConfig {
    let mut cfg = RunConfig::default();
    cfg.model.kind = agents::ModelKind::A3c;
    cfg.a3c.lr = 1e-3;
    cfg.a3c.envs_per_worker = 8;
    cfg.a3c.rollout = 10;
    cfg.scenes.train = vec![SCENE.parse().unwrap()];
    cfg.scenes.prepared_dir = prepared.to_owned();
    cfg.perception.resolution = 64;
    cfg.train.episodes = episodes;
    cfg.train.log_every = 1000;
    cfg.train.checkpoint_every = 2000;
    cfg.train.progress = false;
    cfg
}

fn episode_file(dir: &Path) -> std::path::PathBuf {
    let (cfg, world) = world_of(dir, SCENE);
    let targets = |room| cfg.scenes.targets.targets(room);
    let set = generate(
        world.tasks(),
        &targets,
        Split::Paper,
        SplitPart::Train,
        200,
        3,
    )
    .unwrap();
    let path = dir.join("episodes.json");
    set.save(&path).unwrap();
    path
}

fn success(run: &Path, episodes: &Path) -> f64 {
    let overrides = EvalOverrides {
        ..EvalOverrides::default()
    };
    evaluate_run(run, data(), Some(episodes), &overrides, &Silent)
        .unwrap()
        .0
        .summary
        .all
        .success
}

#[test]
fn a_short_run_beats_the_untrained_policy() {
    let dir = tempfile::tempdir().unwrap();
    let eps = episode_file(dir.path());
    let untrained = dir.path().join("untrained");
    train(&fast(dir.path(), 0), data(), &untrained, &Silent).unwrap();
    let trained = dir.path().join("trained");
    let report = train(&fast(dir.path(), 8_000), data(), &trained, &Silent).unwrap();
    assert!(report.episodes >= 8_000);
    let (before, after) = (success(&untrained, &eps), success(&trained, &eps));
    // Measured over seeds 1-3: untrained about 20 %, trained 67-76 %.
    assert!(after > before + 0.2, "success {before:.3} → {after:.3}");
    // The log has one line per 1000 episodes.
    let log = std::fs::read_to_string(trained.join("train.jsonl")).unwrap();
    assert!(log.lines().count() >= 8);
    let line: serde_json::Value = serde_json::from_str(log.lines().last().unwrap()).unwrap();
    assert!(line["success"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_killed_run_resumes_from_its_last_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut cfg = fast(dir.path(), 3000);
    cfg.a3c.workers = 1;
    train(&cfg, data(), &run, &Silent).unwrap();
    // Put the run back into the state a kill between episodes 2000 and 3000 leaves behind:
    // the checkpoint at 2000 is the latest.
    let ckpts = run.join("checkpoints");
    let mut dirs: Vec<_> = std::fs::read_dir(&ckpts)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    assert_eq!(dirs.len(), 2);
    std::fs::remove_dir_all(&dirs[1]).unwrap();
    let found = trainer::checkpoint::Found {
        dir: dirs[0].clone(),
        state: serde_json::from_str(&std::fs::read_to_string(dirs[0].join("state.json")).unwrap())
            .unwrap(),
    };
    let latest = serde_json::json!({"dir": dirs[0].file_name().unwrap().to_str().unwrap(), "state": found.state});
    std::fs::write(ckpts.join("latest.json"), latest.to_string()).unwrap();
    assert!(found.state.episodes >= 2000 && found.state.episodes < 3000);
    // A fresh start into the same folder is refused; --resume continues.
    assert!(
        train(&cfg, data(), &run, &Silent)
            .unwrap_err()
            .to_string()
            .contains("--resume")
    );
    // What a kill during a write leaves: temporary files of a process that no longer runs.
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let stale = [
        ckpts.join(format!(".latest.json.tmp{dead}")),
        run.join(format!(".manifest.json.tmp{dead}")),
    ];
    for f in &stale {
        std::fs::write(f, b"half").unwrap();
    }
    let report = resume(data(), &run, None, &Silent).unwrap();
    if scene_core::temp::process_alive(dead) == Some(false) {
        for f in &stale {
            assert!(!f.exists(), "{} was left behind", f.display());
        }
    }
    assert!(report.episodes >= 3000);
    assert!(report.updates > found.state.updates);
    let last = trainer::checkpoint::latest(&run).unwrap().unwrap();
    assert_eq!(last.state.resumes, 1);
    assert!(last.state.frames > found.state.frames);
    // The manifest holds both sessions: the first run (the refused start added none) and the
    // resume, with the run's configuration and the seeds the workers used.
    let m = Manifest::load(&run).unwrap().expect("a manifest");
    assert_eq!(m.sessions.len(), 2, "{m:?}");
    let (first, second) = (&m.sessions[0], &m.sessions[1]);
    assert!(!first.resumed && second.resumed);
    assert_eq!(first.episodes_from, 0);
    assert!(first.episodes_to.unwrap() >= 3000);
    assert_eq!(second.episodes_from, found.state.episodes);
    assert_eq!(second.episodes_to, Some(report.episodes));
    assert!(first.ended.is_some() && second.ended.is_some() && m.ended.is_some());
    assert!(second.wall_s.unwrap() > 0.0);
    assert_eq!(m.started, first.started);
    assert_eq!(
        m.config,
        std::fs::read_to_string(run.join("config.toml")).unwrap()
    );
    assert_eq!(m.seeds.train, cfg.train.seed);
    assert_eq!(first.worker_seeds, [cfg.train.seed]);
    assert_eq!(m.seeds.workers, second.worker_seeds);
    assert_ne!(
        first.worker_seeds, second.worker_seeds,
        "a resume draws fresh streams"
    );
    assert!(m.data.checksum.starts_with("files:"), "{}", m.data.checksum);
    assert!(m.machine.cores >= 1);
    // Evaluations of one checkpoint on one set, sampled and greedy, land in two files that
    // the listing shows beside the run's checkpoints.
    let dir_eps = episode_file(dir.path());
    let mut set = nav_env::episodes::EpisodeSet::load(&dir_eps).unwrap();
    set.episodes.truncate(8);
    let short = dir.path().join("short.json");
    set.save(&short).unwrap();
    let (sampled, a) = evaluate_run(
        &run,
        data(),
        Some(&short),
        &EvalOverrides::default(),
        &Silent,
    )
    .unwrap();
    let greedy = EvalOverrides {
        greedy: Some(true),
        ..EvalOverrides::default()
    };
    let (g, b) = evaluate_run(&run, data(), Some(&short), &greedy, &Silent).unwrap();
    assert_ne!(a, b);
    assert_eq!(sampled.set_hash, g.set_hash);
    assert_eq!(sampled.set_label, "short");
    let name = a.file_name().unwrap().to_str().unwrap();
    assert_eq!(
        name,
        format!(
            "ep{:09}-set{}-sample-s{}.json",
            last.state.episodes, sampled.set_hash, cfg.eval.seed
        )
    );
    assert!(b.to_str().unwrap().ends_with("-greedy.json"));
    let listing = trainer::eval::list_run(&run).unwrap();
    assert!(
        listing
            .checkpoints
            .iter()
            .any(|c| c.latest && c.state == last.state)
    );
    let modes: Vec<_> = listing.results.iter().map(|r| r.mode.clone()).collect();
    assert_eq!(
        modes,
        ["greedy".to_owned(), format!("sample-s{}", cfg.eval.seed)]
    );
    assert!(listing.results.iter().all(|r| r.summary.all.episodes == 8));
}

/// A `reference-code` run saves its workers' visited lists with every checkpoint, and a
/// resumed run starts from them: each list of a later checkpoint begins with the same list of
/// an earlier one, across the resume too, and holds each state once.
#[test]
fn a_resumed_reference_code_run_keeps_its_visited_lists() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut cfg = fast(dir.path(), 400);
    cfg.a3c.workers = 2;
    cfg.a3c.envs_per_worker = 2;
    cfg.reward = reward_shaping::RewardConfig::ReferenceCode(Default::default());
    cfg.train.checkpoint_every = 200;
    cfg.train.keep_checkpoints = 0;
    train(&cfg, data(), &run, &Silent).unwrap();
    let lists = |dir: &Path| {
        let c = trainer::carried::Carried::read(dir).unwrap();
        (0..2)
            .map(|rank| {
                c.worker(rank)
                    .expect("every worker saved its lists")
                    .to_vec()
            })
            .collect::<Vec<_>>()
    };
    let checkpoints = |run: &Path| {
        let mut dirs: Vec<_> = std::fs::read_dir(run.join("checkpoints"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_dir())
            .collect();
        dirs.sort();
        dirs
    };
    let before = checkpoints(&run);
    assert!(before.len() >= 2, "{before:?}");
    let first = lists(&before[0]);
    let trained = lists(before.last().unwrap());
    // Each list holds each state once: a resume that did not restore the lists into its
    // environments would report the states they visited again as new.
    let sets = |w: &[Vec<Vec<Vec<reward_shaping::StateKey>>>]| {
        for w in w {
            assert_eq!(w.len(), 2, "two environments");
            for env in w {
                assert_eq!(env.len(), 1, "one reference-code term");
                let distinct: std::collections::HashSet<_> = env[0].iter().collect();
                assert!(!env[0].is_empty() && distinct.len() == env[0].len());
            }
        }
    };
    sets(&trained);
    let prefixes = |early: &[Vec<Vec<Vec<reward_shaping::StateKey>>>],
                    late: &[Vec<Vec<Vec<reward_shaping::StateKey>>>]| {
        for (ew, lw) in early.iter().zip(late) {
            for (e, l) in ew.iter().zip(lw) {
                assert!(
                    l[0].starts_with(&e[0]),
                    "{} then {}",
                    e[0].len(),
                    l[0].len()
                );
            }
        }
    };
    prefixes(&first, &trained);
    resume(data(), &run, Some(800), &Silent).unwrap();
    let after = checkpoints(&run);
    let resumed = lists(after.last().unwrap());
    prefixes(&trained, &resumed);
    sets(&resumed);
    let keys = |w: &[Vec<Vec<Vec<reward_shaping::StateKey>>>]| -> usize {
        w.iter().flatten().flatten().map(Vec::len).sum()
    };
    assert!(
        keys(&resumed) > keys(&trained),
        "the resumed run visited new states"
    );
}

/// Trains `cfg` into `run` and returns what the final weights compute on fixed inputs
/// (parameter ids are random per process, so the weights themselves are not compared).
fn outputs_after(cfg: &RunConfig, run: &Path) -> Vec<f32> {
    train(cfg, data(), run, &Silent).unwrap();
    let found = trainer::checkpoint::latest(run).unwrap().unwrap();
    let dev = agents::burn::prelude::Device::flex();
    let (model, _) = agents::checkpoint::load(&found.model(), &dev).unwrap();
    use agents::ActorCritic as _;
    let mut inputs = agents::Inputs::zeros(model.info().layout, 1);
    inputs
        .visual
        .iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v = (i % 7) as f32 * 0.1);
    inputs
        .target
        .iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v = (i % 5) as f32 * 0.2);
    inputs
        .objstate
        .iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v = (i % 3) as f32 * 0.3);
    let out = model.forward(&inputs, model.initial_state(1));
    let mut v = agents::to_vec(out.logits);
    v.extend(agents::to_vec(out.value));
    v
}

/// Back-propagating through the acting pass (`a3c.update = "graph"`) and re-forwarding the
/// rollout (`"reforward"`) give every model the same updates, up to float rounding.
#[test]
fn both_update_modes_train_every_model_alike() {
    use trainer::config::UpdateMode;
    let dir = tempfile::tempdir().unwrap();
    for kind in agents::ModelKind::ALL {
        let mut cfg = fast(dir.path(), 40);
        cfg.model.kind = kind;
        cfg.a3c.workers = 1;
        cfg.a3c.envs_per_worker = 4;
        let mut outs = Vec::new();
        for mode in [UpdateMode::Graph, UpdateMode::Reforward] {
            cfg.a3c.update = mode;
            outs.push(outputs_after(
                &cfg,
                &dir.path().join(format!("{kind}-{mode:?}")),
            ));
        }
        let untrained = {
            let mut c = cfg.clone();
            c.train.episodes = 0;
            outputs_after(&c, &dir.path().join(format!("{kind}-untrained")))
        };
        let gap = outs[0]
            .iter()
            .zip(&outs[1])
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        let moved = outs[0]
            .iter()
            .zip(&untrained)
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        eprintln!("{kind}: modes {gap:e} apart, training moved {moved:e}");
        assert!(
            moved > 1e-4,
            "{kind}: training moved the outputs by only {moved}"
        );
        assert!(
            gap < 1e-5 + 1e-4 * moved,
            "{kind}: the two update modes end {gap} apart (training moved {moved})"
        );
    }
}

#[test]
fn one_worker_runs_are_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = fast(dir.path(), 400);
    cfg.a3c.workers = 1;
    let digest = |cfg: &RunConfig, run: &Path| {
        outputs_after(cfg, run)
            .into_iter()
            .map(f32::to_bits)
            .collect::<Vec<u32>>()
    };
    let a = digest(&cfg, &dir.path().join("a"));
    let b = digest(&cfg, &dir.path().join("b"));
    assert!(
        a == b,
        "two seeded one-worker runs end with identical weights"
    );
    cfg.train.seed = 2;
    let c = digest(&cfg, &dir.path().join("c"));
    assert!(a != c, "another seed gives other weights");
}

#[test]
fn every_model_trains_and_evaluates_with_every_reward() {
    let dir = tempfile::tempdir().unwrap();
    let eps = episode_file(dir.path());
    // A short episode set: the first 8 episodes.
    let mut set = nav_env::episodes::EpisodeSet::load(&eps).unwrap();
    set.episodes.truncate(8);
    let short = dir.path().join("short.json");
    set.save(&short).unwrap();
    let rewards = [
        "binary",
        "parent",
        "depth",
        "area",
        "reference-code",
        "geodesic",
        "potential",
    ];
    // Each reward once, with the models in turn, so every model and every reward trains.
    for (j, reward) in rewards.iter().enumerate() {
        let kind = agents::ModelKind::ALL[j % agents::ModelKind::ALL.len()];
        {
            let mut cfg = fast(dir.path(), 24);
            cfg.model.kind = kind;
            cfg.a3c.workers = 1;
            cfg.reward = serde_json::from_value(serde_json::json!({ "kind": reward })).unwrap();
            let run = dir.path().join(format!("{kind}-{reward}"));
            let report = train(&cfg, data(), &run, &Silent)
                .unwrap_or_else(|e| panic!("{kind} with {reward}: {e}"));
            assert!(report.episodes >= 24, "{kind} with {reward}");
            let overrides = EvalOverrides {
                ..EvalOverrides::default()
            };
            let (r, _) = evaluate_run(&run, data(), Some(&short), &overrides, &Silent).unwrap();
            assert_eq!(r.results.len(), 8, "{kind} with {reward}");
            assert!(r.results.iter().all(|e| e.reward.is_finite()));
        }
    }
}

#[test]
fn a_diverging_run_stops_and_keeps_its_last_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut cfg = fast(dir.path(), 200);
    cfg.a3c.workers = 1;
    train(&cfg, data(), &run, &Silent).unwrap();
    let before = trainer::checkpoint::latest(&run).unwrap().unwrap();
    let weights = std::fs::read(before.dir.join("model.bpk")).unwrap();
    // Resume with an absurd learning rate: the weights blow up within a few updates.
    let mut saved = RunConfig::load(&run.join("config.toml")).unwrap();
    saved.a3c.lr = 1e30;
    saved.a3c.max_grad_norm = 0.0;
    std::fs::write(run.join("config.toml"), saved.to_toml()).unwrap();
    let err = resume(data(), &run, Some(2000), &Silent).unwrap_err();
    assert!(matches!(err, trainer::Error::Diverged(_)), "{err}");
    assert!(err.to_string().contains("last good checkpoint"));
    let after = trainer::checkpoint::latest(&run).unwrap().unwrap();
    assert_eq!(after, before);
    assert_eq!(std::fs::read(after.dir.join("model.bpk")).unwrap(), weights);
}

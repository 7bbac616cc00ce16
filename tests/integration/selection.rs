//! Model selection on real prepared scenes: every kept checkpoint is scored on the validation
//! scenes, the best is evaluated once on the test scenes, `selection.json` records it, and a
//! second selection reads the scores it already has instead of playing them again.

use std::path::Path;

use nav_tests::data;
use scene_core::Silent;
use trainer::config::{RunConfig, Select};
use trainer::eval::EvalOverrides;
use trainer::select::{SELECTION_FILE, Selection, select_run};
use trainer::train::train;

/// A3C on the training bathroom FloorPlan405, validated on FloorPlan421 and tested on
/// FloorPlan426 (the iTHOR parts the paper split selects with), a checkpoint every 1000
/// episodes, all kept.
fn config(prepared: &Path) -> RunConfig {
    let mut cfg = RunConfig::default();
    cfg.model.kind = agents::ModelKind::A3c;
    cfg.a3c.lr = 1e-3;
    cfg.a3c.envs_per_worker = 8;
    cfg.a3c.rollout = 10;
    cfg.a3c.workers = 1;
    cfg.scenes.train = vec!["FloorPlan405".parse().unwrap()];
    cfg.scenes.val = vec!["FloorPlan421".parse().unwrap()];
    cfg.scenes.eval = vec!["FloorPlan426".parse().unwrap()];
    cfg.scenes.prepared_dir = prepared.to_owned();
    cfg.perception.resolution = 64;
    cfg.eval.per_room = 30;
    cfg.eval.val_per_room = 30;
    cfg.train.episodes = 3000;
    cfg.train.log_every = 1000;
    cfg.train.checkpoint_every = 1000;
    cfg.train.keep_checkpoints = 0;
    cfg.train.progress = false;
    cfg
}

/// The result files of `run` with their modification times (the generated episode sets are
/// written again by every evaluation).
fn eval_files(run: &Path) -> Vec<(String, std::time::SystemTime)> {
    let mut v: Vec<_> = std::fs::read_dir(run.join("eval"))
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_name().to_string_lossy().starts_with("ep0"))
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                e.metadata().unwrap().modified().unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn selection_on_validation_then_one_test_evaluation() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let cfg = config(dir.path());
    cfg.validate().unwrap();
    train(&cfg, data(), &run, &Silent).unwrap();
    let o = EvalOverrides::default();
    let s = select_run(&run, data(), None, &o, &Silent).unwrap();
    assert_eq!(s.select, Select::Val);
    assert_eq!(s.selection_set, "episodes-ithor-val-10");
    // Every checkpoint was a candidate (1000, 2000, 3000 and the final one if later).
    assert!(s.candidates.len() >= 3, "{:?}", s.candidates);
    let best = s
        .candidates
        .iter()
        .map(|c| c.summary.all.success)
        .fold(0.0, f64::max);
    let chosen = s
        .candidates
        .iter()
        .find(|c| c.checkpoint == s.chosen)
        .unwrap();
    assert!((chosen.summary.all.success - best).abs() < 1e-12);
    assert_eq!(s.test.trained_episodes, chosen.trained_episodes);
    assert_ne!(s.test.result, chosen.result, "tested on another set");
    // The test result is an ordinary result file of the test scene.
    let report: trainer::eval::EvalReport =
        serde_json::from_str(&std::fs::read_to_string(run.join(&s.test.result)).unwrap()).unwrap();
    assert!(report.results.iter().all(|r| r.scene == "FloorPlan426"));
    assert_eq!(report.results.len(), 30);
    assert_eq!(Selection::load(&run).unwrap().as_ref(), Some(&s));

    // Again: nothing is played twice (no result file is rewritten), and the outcome is equal.
    let before = eval_files(&run);
    let again = select_run(&run, data(), None, &o, &Silent).unwrap();
    assert_eq!(again, s);
    assert_eq!(eval_files(&run), before);

    // The reference's way ranks on the test set and reports the chosen score itself.
    let on_test = EvalOverrides {
        select: Some(Select::Test),
        ..EvalOverrides::default()
    };
    let t = select_run(&run, data(), None, &on_test, &Silent).unwrap();
    assert_eq!(t.select, Select::Test);
    let chosen = t
        .candidates
        .iter()
        .find(|c| c.checkpoint == t.chosen)
        .unwrap();
    assert_eq!(t.test.result, chosen.result);
    assert!(
        t.candidates
            .iter()
            .all(|c| c.summary.all.success <= t.test.summary.all.success)
    );
    assert_eq!(t.candidates.len(), s.candidates.len());

    // `last`: the latest checkpoint, no candidates.
    let last = EvalOverrides {
        select: Some(Select::Last),
        ..EvalOverrides::default()
    };
    let l = select_run(&run, data(), None, &last, &Silent).unwrap();
    assert!(l.candidates.is_empty() && l.selection_set.is_empty());
    assert_eq!(
        l.test.trained_episodes,
        s.candidates
            .iter()
            .map(|c| c.trained_episodes)
            .max()
            .unwrap()
    );
    assert!(run.join(SELECTION_FILE).is_file());
}

#[test]
fn validation_and_test_scenes_must_be_in_their_parts() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config(dir.path());
    // Under select = "val" the paper split validates on 21–25: 421 is no test scene.
    cfg.scenes.eval = vec!["FloorPlan421".parse().unwrap()];
    let e = cfg.validate().unwrap_err().to_string();
    assert!(
        e.contains("scenes.eval") && e.contains("FloorPlan421"),
        "{e}"
    );
    let mut cfg = config(dir.path());
    cfg.scenes.val = vec!["FloorPlan426".parse().unwrap()];
    let e = cfg.validate().unwrap_err().to_string();
    assert!(
        e.contains("scenes.val") && e.contains("FloorPlan426"),
        "{e}"
    );
    // The reference's way keeps the paper's test part, 21–30.
    let mut cfg = config(dir.path());
    cfg.eval.select = Select::Test;
    cfg.scenes.val.clear();
    cfg.scenes.eval = vec!["FloorPlan421".parse().unwrap()];
    cfg.validate().unwrap();
    assert_eq!(cfg.eval_split(), scene_core::Split::Paper);
}

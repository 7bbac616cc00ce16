//! `objnav report` end to end on a synthetic study: run folders of three models × four
//! rewards × three seeds with fabricated evaluation results, selection files, training logs,
//! baseline results and two broken runs.
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::path::Path;
use std::process::{Command, Output};

use nav_env::metrics::{EpisodeResult, PathMetric, Summary};
use scene_core::{ObjectType, RoomType};

fn objnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_objnav"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .env_remove("OBJNAV_DATA_DIR")
        .output()
        .unwrap()
}

const SET_HASH: &str = "0badc0de";

/// Ten episodes, the first `successes` of them successful (taking twice the optimal length,
/// SPL 0.5); even ones have L = 3, odd ones L = 8; the first five are kitchens.
fn results(successes: usize) -> Vec<EpisodeResult> {
    (0..10)
        .map(|i| {
            let optimal = if i % 2 == 0 { 3 } else { 8 };
            EpisodeResult {
                scene: "FloorPlan1".into(),
                room: if i < 5 {
                    RoomType::Kitchen
                } else {
                    RoomType::Bathroom
                },
                target: ObjectType::Toaster.into(),
                success: i < successes,
                length: 2 * optimal,
                optimal: Some(optimal),
                travelled_m: 1.0,
                optimal_m: Some(0.5),
                reward: 1.0,
                trajectory: None,
            }
        })
        .collect()
}

/// An evaluation result file as `objnav eval` writes it.
fn eval_report(trained: u64, successes: usize, policy: Option<&str>) -> String {
    let rs = results(successes);
    serde_json::json!({
        "run": "x", "checkpoint": "x/checkpoints/ep", "trained_episodes": trained,
        "episodes": "eps.json", "greedy": false, "seed": 1,
        "set_label": "episodes-paper-test-1", "set_hash": SET_HASH,
        "policy": policy, "metric": "actions",
        "summary": Summary::of(&rs, PathMetric::Actions),
        "summary_metres": Summary::of(&rs, PathMetric::Metres),
        "results": rs,
    })
    .to_string()
}

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

/// Successes out of 10 of (model, reward) at seed 2; seeds 1 and 3 have one less and one more.
const DESIGN: [(&str, [usize; 4]); 3] = [
    // binary, parent, depth, area
    ("gcn", [4, 4, 7, 5]),
    ("savn", [4, 6, 3, 4]),
    ("mjolnir-o", [3, 4, 6, 6]),
];
const REWARDS: [&str; 4] = ["binary", "parent", "depth", "area"];

fn study(root: &Path) {
    for (model, sr) in DESIGN {
        for (reward, base) in REWARDS.iter().zip(sr) {
            for seed in 1..=3usize {
                let run = root.join(format!(
                    "sweep/model.kind={model},reward.kind={reward},train.seed={seed}"
                ));
                write(
                    &run.join("config.toml"),
                    &format!(
                        "[model]\nkind = \"{model}\"\npreset = \"compact\"\n\n[reward]\nkind = \"{reward}\"\n\n[train]\nseed = {seed}\nepisodes = 100\n"
                    ),
                );
                let successes = base + seed - 2;
                let log: String = (1..=4)
                    .map(|k| format!("{{\"episodes\": {}, \"success\": {}, \"reward\": {}, \"length\": 20.0}}\n", 25 * k, 0.02 * (k * successes) as f64, k as f64))
                    .collect();
                write(&run.join("train.jsonl"), &log);
                if model == "gcn" {
                    // The selected checkpoint is the older one; the newer one scores nothing.
                    write(
                        &run.join("eval/ep000000050-set0badc0de-sample-s1.json"),
                        &eval_report(50, successes, None),
                    );
                    write(
                        &run.join("eval/ep000000100-set0badc0de-sample-s1.json"),
                        &eval_report(100, 0, None),
                    );
                    write(
                        &run.join("selection.json"),
                        r#"{"select": "val", "selection_set": "episodes-paper-val-1", "candidates": [], "chosen": "ep-000000050",
                            "test": {"result": "eval/ep000000050-set0badc0de-sample-s1.json", "trained_episodes": 50}}"#,
                    );
                } else {
                    write(
                        &run.join("eval/ep000000050-set0badc0de-sample-s1.json"),
                        &eval_report(50, 0, None),
                    );
                    write(
                        &run.join("eval/ep000000100-set0badc0de-sample-s1.json"),
                        &eval_report(100, successes, None),
                    );
                }
                write(
                    &run.join("eval/episodes-paper-test-1.json"),
                    r#"{"format": "objnav-episodes", "version": 1, "episodes": []}"#,
                );
            }
        }
    }
    // The reference code's reading of SAVN's r_base and r_depth, two seeds.
    for (variant, successes) in [("sparse", 5), ("dense-depth", 2)] {
        for seed in 1..=2usize {
            let run = root.join(format!("code/variant={variant},seed={seed}"));
            write(
                &run.join("config.toml"),
                &format!(
                    "[model]\nkind = \"savn\"\npreset = \"compact\"\n\n[reward]\nkind = \"reference-code\"\nvariant = \"{variant}\"\n\n[train]\nseed = {seed}\nepisodes = 100\n"
                ),
            );
            write(
                &run.join("eval/ep000000100-set0badc0de-sample-s1.json"),
                &eval_report(100, successes + seed - 1, None),
            );
        }
    }
    write(
        &root.join("baselines/random.json"),
        &eval_report(0, 1, Some("random")),
    );
    write(
        &root.join("baselines/oracle.json"),
        &eval_report(0, 10, Some("oracle")),
    );
    // Broken runs: no result, and a configuration that does not parse.
    write(
        &root.join("sweep/untested/config.toml"),
        "[model]\nkind = \"gcn\"\n[reward]\nkind = \"binary\"\n[train]\nseed = 9\n",
    );
    write(&root.join("sweep/garbled/config.toml"), "[model\nkind =");
}

/// The CSV row of (model, reward, metric, bucket), as fields.
fn csv_row<'a>(
    csv: &'a str,
    model: &str,
    reward: &str,
    metric: &str,
    bucket: &str,
) -> Vec<&'a str> {
    csv.lines()
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|f| {
            f[0] == "paper-text"
                && f[2] == model
                && f[3] == reward
                && f[4] == metric
                && f[5] == bucket
        })
        .unwrap_or_else(|| panic!("no row {model} {reward} {metric} {bucket} in\n{csv}"))
}

#[test]
fn a_synthetic_study_is_reported_and_broken_runs_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let runs = dir.path().join("runs");
    study(&runs);
    let out = dir.path().join("report");
    let o = objnav(&[
        "report",
        runs.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{}\n{stdout}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("40 runs in 2 tables, 2 skipped"),
        "{stdout}"
    );

    for f in [
        "table1.md",
        "table1.tex",
        "table1.csv",
        "table2.md",
        "table2.tex",
        "table2.csv",
        "rooms.md",
        "rooms.csv",
        "claims.md",
        "claims.json",
        "report.md",
        "curves/paper-text-gcn.png",
        "curves/paper-text-gcn.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let t1 = std::fs::read_to_string(out.join("table1.md")).unwrap();
    // GCN r_bin: 3, 4, 5 successes of 10 from the selected checkpoint → 40.0 (8.2); the gcn
    // cells are `val`, the table's others `last`.
    assert!(t1.contains("| GCN | 40.0 (8.2) <sub>val</sub> | 40.0 (8.2) <sub>val</sub> | **70.0 (8.2)** <sub>val</sub> |"), "{t1}");
    // MJOLNIR-O: r_depth and r_area tie at L≥1, both bold.
    assert!(
        t1.contains("| MJOLNIR-O | 30.0 (8.2) | 40.0 (8.2) | **60.0 (8.2)** | **60.0 (8.2)** |"),
        "{t1}"
    );
    assert!(t1.contains("| oracle | 100.0 |"), "{t1}");
    assert!(t1.contains("| random | 10.0 |"), "{t1}");
    assert!(t1.contains("over 3 seeds"), "{t1}");
    assert!(
        t1.contains("| GCN | 33.1 (0.8) |"),
        "the paper's table follows: {t1}"
    );
    // The reference code's reading: r_bin is shared, r_base and r_depth are its own; SAVN
    // r_base from 5 and 6 successes, 2 seeds.
    assert!(
        t1.contains("## Table 1: success rate (%), reference-code"),
        "{t1}"
    );
    assert!(
        t1.contains(
            "| SAVN | 40.0 (8.2) | **55.0 (5.0)** <sup>n=2</sup> | 25.0 (5.0) <sup>n=2</sup> |"
        ),
        "{t1}"
    );
    let tex = std::fs::read_to_string(out.join("table2.tex")).unwrap();
    assert!(tex.contains("\\textbf{"), "{tex}");

    let csv = std::fs::read_to_string(out.join("table1.csv")).unwrap();
    let row = csv_row(&csv, "savn", "r_base", "SR", "L>=1");
    let num = |s: &str| s.parse::<f64>().unwrap();
    assert!(
        (num(row[6]) - 60.0).abs() < 1e-6 && (num(row[7]) - 8.164_966).abs() < 1e-4,
        "{row:?}"
    );
    assert_eq!(
        (row[8], row[9], row[10], row[11]),
        ("3", "last", "40.7", "1.4")
    );
    // SPL is 0.5 per success: half the SR.
    let spl = std::fs::read_to_string(out.join("table2.csv")).unwrap();
    assert!((num(csv_row(&spl, "gcn", "r_depth", "SPL", "L>=1")[6]) - 35.0).abs() < 1e-6);

    let rooms = std::fs::read_to_string(out.join("rooms.csv")).unwrap();
    assert!(
        rooms
            .lines()
            .any(|l| l.starts_with("paper-text,,gcn,r_bin,Kitchen,SR,L>=1,")),
        "{rooms}"
    );

    let claims: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("claims.json")).unwrap()).unwrap();
    let part = &claims[0]["claims"][0]["parts"][0];
    let verdict = |m: &str| {
        part["tests"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["model"] == m)
            .unwrap()["verdict"]
            .as_str()
            .unwrap()
            .to_owned()
    };
    // GCN: r_depth 70 against 40: supported; SAVN: best distance 40 against r_base 60: contradicted.
    assert_eq!(verdict("gcn"), "supported");
    assert_eq!(verdict("savn"), "contradicted");
    assert_eq!(verdict("mjolnir-r"), "not-decided", "no cells of it");
    let md = std::fs::read_to_string(out.join("claims.md")).unwrap();
    assert!(md.contains("missing cells: MJOLNIR-R r_depth"), "{md}");

    let index = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        index.contains("untested`: ") && index.contains("no test result"),
        "{index}"
    );
    assert!(index.contains("garbled/config.toml"), "{index}");
    assert!(
        index.contains("model selection: last, val (mixed"),
        "{index}"
    );
    assert!(index.contains("curves/paper-text-gcn.png"), "{index}");
}

#[test]
fn nothing_usable_is_an_error_after_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let o = objnav(&[
        "report",
        dir.path().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no usable run"));
    assert!(out.join("report.md").is_file());
}

/// `--baselines` without the data to evaluate them still writes the report, which says which
/// baseline is missing and why.
#[test]
fn a_baseline_that_cannot_be_computed_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("runs/a3c-seed1");
    write(
        &run.join("config.toml"),
        "[model]\nkind = \"a3c\"\n[reward]\nkind = \"binary\"\n[train]\nseed = 1\n",
    );
    write(
        &run.join("eval/ep000000100-set0badc0de-sample-s1.json"),
        &eval_report(100, 5, None),
    );
    let out = dir.path().join("report");
    let o = objnav(&[
        "--data-dir",
        "/nonexistent",
        "report",
        dir.path().join("runs").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--baselines",
        "--quiet",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("no random baseline for episode set 0badc0de"),
        "{stdout}"
    );
    let t1 = std::fs::read_to_string(out.join("table1.md")).unwrap();
    assert!(
        t1.contains("| A3C | **50.0 (0.0)** <sup>n=1</sup>")
            || t1.contains("| A3C | **50.0 (0.0)** |"),
        "{t1}"
    );
    assert!(
        t1.contains("No oracle result for episode set 0badc0de"),
        "{t1}"
    );
    let index = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        index.contains("no oracle baseline for episode set 0badc0de"),
        "{index}"
    );
}

/// A run's committed record keeps its test result but not the episode set the evaluation
/// generated: `--baselines` generates the set again from the run's configuration, checks by
/// its hash that it is the same set, and evaluates the random and oracle policies on it.
#[test]
fn baselines_of_a_record_without_its_episode_file_regenerate_the_set() {
    let dir = tempfile::tempdir().unwrap();
    let prepared = dir.path().join("prepared");
    let run = dir.path().join("results/a3c-seed1");
    write(
        &run.join("config.toml"),
        &format!(
            "[model]\nkind = \"a3c\"\n[reward]\nkind = \"binary\"\n[train]\nseed = 1\n\
             [scenes]\neval = [\"FloorPlan430\"]\nprepared_dir = {prepared:?}\n\
             [perception]\nresolution = 32\n[eval]\nper_room = 20\n"
        ),
    );
    // The trained run's test result stands in for one the evaluation wrote: the random
    // policy's, on the set the run's configuration generates, claimed as a checkpoint's.
    let cfg = trainer::config::RunConfig::load_run(&run).unwrap();
    let data = scene_core::DataDir::new(
        ithor_data::materialize(&ithor_data::default_cache_dir()).unwrap(),
    )
    .unwrap();
    let random = trainer::eval::evaluate_baseline(
        &cfg,
        &data,
        None,
        trainer::eval::Baseline::Random,
        &trainer::eval::EvalOverrides::default(),
        &scene_core::progress::Silent,
    )
    .unwrap();
    let mut result = serde_json::to_value(&random).unwrap();
    let hash = result["set_hash"].as_str().unwrap().to_owned();
    result["policy"] = serde_json::Value::Null;
    result["trained_episodes"] = 100.into();
    result["episodes"] = run
        .join("eval/episodes-ithor-test-10.json")
        .display()
        .to_string()
        .into();
    write(
        &run.join(format!("eval/ep000000100-set{hash}-sample-s1.json")),
        &result.to_string(),
    );
    let out = dir.path().join("report");
    let report = |runs: &Path| {
        objnav(&[
            "report",
            runs.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--baselines",
            "--quiet",
        ])
    };
    let o = report(&dir.path().join("results"));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!stdout.contains("baseline for episode set"), "{stdout}");
    let saved: Vec<String> = std::fs::read_dir(out.join("baselines"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(saved.len(), 2, "{saved:?}");
    assert!(
        saved
            .iter()
            .all(|f| f.ends_with(&format!("-set{hash}.json"))),
        "{saved:?}"
    );
    let t1 = std::fs::read_to_string(out.join("table1.md")).unwrap();
    assert!(t1.contains("| oracle | 100.0 |"), "{t1}");

    // A configuration that generates another set is caught by the hash, and named.
    let cfg = std::fs::read_to_string(run.join("config.toml")).unwrap();
    write(
        &run.join("config.toml"),
        &cfg.replace("per_room = 20", "per_room = 21"),
    );
    std::fs::remove_dir_all(&out).unwrap();
    let o = report(&dir.path().join("results"));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("no file of the set is at hand") && stdout.contains(&hash),
        "{stdout}"
    );
}

//! The `objnav` binary end to end: listings, pictures, and clear errors for bad input.
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::process::Command;

mod common;
use common::{objnav, stderr};

#[test]
fn scenes_lists_all_120_rooms() {
    let o = objnav(&["scenes"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(out.lines().any(|l| l.starts_with("FloorPlan430 ")));
    assert!(out.trim_end().ends_with("120 scenes"));
    let o = objnav(&["scenes", "--json", "--split", "ithor"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 120);
    assert_eq!(v[25]["part"], "test");
}

#[test]
fn scene_show_writes_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("map.png");
    let o = objnav(&[
        "scene",
        "show",
        "FloorPlan201",
        "--png",
        png.to_str().unwrap(),
        "--pose=-2.5,2.5,180,0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

#[test]
fn bad_input_gives_a_clear_error_and_no_panic() {
    let cases: [(&[&str], &str); 10] = [
        (&["--data-dir", "/nonexistent", "scenes"], "OBJNAV_DATA_DIR"),
        (
            &["--data-dir", "/nonexistent", "scenes"],
            "no iTHOR data here",
        ),
        (
            &["scene", "show", "FloorPlan99", "--png", "/tmp/x.png"],
            "FloorPlan99",
        ),
        (
            &[
                "scene",
                "show",
                "FloorPlan1",
                "--png",
                "/tmp/x.png",
                "--pose",
                "0.1,0,0,0",
            ],
            "grid",
        ),
        (&["render", "FloorPlan1", "--pose=nan,0,0,0"], "finite"),
        (&["eval", "/nonexistent-run"], "nonexistent-run"),
        // Counts out of their documented ranges (docs/RELIABILITY.md): errors, never a
        // thread-spawn panic or an allocation abort.
        (
            &["train", "--print-config", "--set", "a3c.workers=100000"],
            "a3c.workers = 100000: must lie in 0..=256",
        ),
        (
            &["train", "--print-config", "--envs", "1000000"],
            "a3c.envs_per_worker = 1000000",
        ),
        (
            &[
                "train",
                "--print-config",
                "--set",
                "a3c.rollout=18446744073709551615",
            ],
            "a3c.rollout",
        ),
        (
            &[
                "episodes",
                "--part",
                "test",
                "--scenes",
                "FloorPlan26",
                "--per-room",
                "10000000",
                "--out",
                "/tmp/objnav-never-written.json",
            ],
            "at most 100000",
        ),
    ];
    for (args, needle) in cases {
        let o = objnav(args);
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn train_prints_its_resolved_configuration() {
    let o = objnav(&[
        "train",
        "--print-config",
        "--model",
        "savn",
        "--reward",
        "area",
        "--episodes",
        "7",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("kind = \"savn\"")
            && text.contains("kind = \"area\"")
            && text.contains("episodes = 7")
    );
    let o = objnav(&["train", "--print-config", "--reward", "bogus"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("bogus"));
}

/// A short run end to end through the binary: train, resume with a raised total and new
/// bookkeeping flags, then evaluate on an episode file with SPL in metres.
#[test]
fn train_resume_and_eval_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let run_s = run.to_str().unwrap();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/quick.toml");
    // Prepared files go to the temporary folder, never into the source tree.
    let prepared = dir.path().join("prepared");
    let prepared_s = prepared.to_str().unwrap();
    let o = objnav(&[
        "train",
        "--config",
        config,
        "--prepared",
        prepared_s,
        "--episodes",
        "40",
        "--workers",
        "1",
        "--log-every",
        "20",
        "--checkpoint-every",
        "20",
        "--out",
        run_s,
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = objnav(&[
        "train",
        "--resume",
        "--episodes",
        "80",
        "--log-every",
        "40",
        "--out",
        run_s,
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let log = std::fs::read_to_string(run.join("train.jsonl")).unwrap();
    let episodes: Vec<u64> = log
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            v["episodes"].as_u64().unwrap()
        })
        .collect();
    assert!(episodes.windows(2).all(|w| w[0] < w[1]), "{episodes:?}");
    assert!(*episodes.last().unwrap() >= 80, "{episodes:?}");
    // --resume keeps the saved configuration: a model flag is refused.
    let o = objnav(&["train", "--resume", "--model", "gcn", "--out", run_s]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("saved configuration"), "{}", stderr(&o));

    let episodes_file = dir.path().join("episodes.json");
    let o = objnav(&[
        "episodes",
        "--part",
        "train",
        "--scenes",
        "FloorPlan405",
        "--per-room",
        "6",
        "--resolution",
        "64",
        "--prepared",
        prepared_s,
        "--out",
        episodes_file.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = objnav(&[
        "eval",
        run_s,
        "--episodes",
        episodes_file.to_str().unwrap(),
        "--metres",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(out.contains("SPL in metres"), "{out}");
    // --json prints one JSON document on stdout, as `scenes --json` does.
    let o = objnav(&[
        "eval",
        run_s,
        "--episodes",
        episodes_file.to_str().unwrap(),
        "--json",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["summaries"].as_array().unwrap().len(), 1);

    // A folder that holds no run is named as such.
    let o = objnav(&["eval", dir.path().to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("not a run folder"), "{}", stderr(&o));

    // A run folder where results cannot be written (here `eval` is a file, which stops root
    // as well as a read-only folder stops a user): the result is printed, the failed write
    // named, and the exit status says it.
    let results = run.join("eval");
    let aside = dir.path().join("eval-aside");
    std::fs::rename(&results, &aside).unwrap();
    std::fs::write(&results, "not a folder").unwrap();
    let o = objnav(&[
        "eval",
        run_s,
        "--episodes",
        episodes_file.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(!o.status.success());
    let shown = String::from_utf8_lossy(&o.stdout);
    assert!(
        shown.contains("SR %") && shown.contains("not saved to"),
        "{shown}"
    );
    assert!(
        stderr(&o).contains("could not be written"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_file(&results).unwrap();
    std::fs::rename(&aside, &results).unwrap();

    // A fresh train over the run is refused, nothing lost; --overwrite starts it over.
    let fresh = |extra: &[&str]| {
        let mut a = vec![
            "train",
            "--config",
            config,
            "--prepared",
            prepared_s,
            "--episodes",
            "20",
            "--workers",
            "1",
            "--checkpoint-every",
            "20",
            "--log-every",
            "10",
            "--out",
            run_s,
            "--quiet",
        ];
        a.extend_from_slice(extra);
        objnav(&a)
    };
    let o = fresh(&[]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--overwrite"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(run.join("train.jsonl")).unwrap(),
        log
    );
    assert!(run.join("eval").is_dir());
    let o = fresh(&["--overwrite"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !run.join("eval").exists(),
        "the old run's results went with it"
    );
    let last = std::fs::read_to_string(run.join("train.jsonl")).unwrap();
    let end: serde_json::Value = serde_json::from_str(last.lines().last().unwrap()).unwrap();
    assert!(end["episodes"].as_u64().unwrap() < 80, "a new log: {last}");
    let o = fresh(&["--overwrite", "--resume"]);
    assert!(!o.status.success(), "--overwrite and --resume conflict");
}

/// The baselines go through the same evaluation as trained runs: the oracle is perfect, the
/// random policy is not, and a baseline takes no run folder.
#[test]
fn baseline_policies_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let prepared = dir.path().join("prepared");
    let common = [
        "--scenes",
        "FloorPlan425",
        "--per-room",
        "20",
        "--resolution",
        "32",
        "--prepared",
        prepared.to_str().unwrap(),
        "--quiet",
    ];
    let run = |policy: &str| {
        let mut args = vec!["eval", "--policy", policy];
        args.extend(common);
        let o = objnav(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8(o.stdout).unwrap()
    };
    let oracle = run("oracle");
    let all = oracle
        .lines()
        .find(|l| l.trim_start().starts_with("all"))
        .unwrap();
    let cols: Vec<&str> = all.split_whitespace().collect();
    assert_eq!(&cols[1..4], &["20", "100.0", "100.0"], "{oracle}");
    let random = run("random");
    assert!(random.starts_with("random policy"), "{random}");
    let o = objnav(&["eval", "--policy", "oracle", "some-run"]);
    assert!(
        stderr(&o).contains("evaluates no run folder"),
        "{}",
        stderr(&o)
    );
    let o = objnav(&["eval", "--policy", "bogus"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("oracle"), "{}", stderr(&o));
}

/// `--model` and `--reward` list what agents' and reward-shaping's tables hold, with help: a
/// registered kind shows up on the command line without a line of the CLI changing.
#[test]
fn help_lists_every_registered_model_and_reward() {
    let o = objnav(&["train", "--help"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    for m in &agents::MODELS {
        assert!(
            text.contains(&format!("- {}:", m.name)),
            "{} missing:\n{text}",
            m.name
        );
    }
    for r in reward_shaping::reward_kinds() {
        assert!(
            text.contains(&format!("- {}:", r.name)),
            "{} missing:\n{text}",
            r.name
        );
    }
    let o = objnav(&["eval", "--help"]);
    let text = String::from_utf8(o.stdout).unwrap();
    for (name, _) in nav_env::policy::BASELINES {
        assert!(
            text.contains(&format!("- {name}:")),
            "{name} missing:\n{text}"
        );
    }
}

/// With no data folder named, every command reads the shipped data and says so once; one that
/// needs no data (`train --print-config`) does not unpack it.
#[test]
fn the_shipped_data_is_the_default_and_says_so_once() {
    let o = objnav(&["scenes"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.matches("shipped with objnav").count(), 1, "{err}");
    let o = objnav(&["train", "--print-config"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("shipped"), "{}", stderr(&o));
}

/// A reader that leaves early (`objnav scenes | head -1`) is no error.
#[test]
fn a_closed_pipe_is_not_an_error() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_objnav"))
        .arg("scenes")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Closed before the first line is written (loading the scenes comes first), so every
    // write of the command fails with EPIPE.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.to_lowercase().contains("broken pipe"), "{err}");
}

/// Shell completions come from clap's own command tree, so every command is in them.
#[test]
fn completions_cover_every_command() {
    let o = objnav(&["completions", "bash"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let script = String::from_utf8(o.stdout).unwrap();
    for cmd in ["scenes", "render", "prepare", "train", "eval", "episodes"] {
        assert!(script.contains(cmd), "{cmd} missing");
    }
    assert!(
        script.contains("mjolnir-o"),
        "possible values are completed too"
    );
    let o = objnav(&["completions", "tcsh"]);
    assert!(!o.status.success());
}

/// A run folder has one owner: a second `train` or a `--resume` while the first trains is
/// refused before it writes anything, and the first run ends intact and resumable.
#[test]
fn a_second_process_on_a_training_run_folder_is_refused_and_the_first_is_unharmed() {
    let dir = tempfile::tempdir().unwrap();
    let quick = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/quick.toml");
    let run = dir.path().join("run");
    let run_s = run.to_str().unwrap();
    let prepared = dir.path().join("prepared");
    let common = [
        "--config",
        quick,
        "--prepared",
        prepared.to_str().unwrap(),
        "--quiet",
    ];
    // Prepare the room first, so the training below starts at once.
    let o = objnav(
        &[
            &[
                "train",
                "--out",
                dir.path().join("warm").to_str().unwrap(),
                "--episodes",
                "20",
            ][..],
            &common[..],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let mut first = Command::new(env!("CARGO_BIN_EXE_objnav"))
        .args(
            [
                &[
                    "train",
                    "--out",
                    run_s,
                    "--episodes",
                    "40000",
                    "--checkpoint-every",
                    "1000",
                ][..],
                &common[..],
            ]
            .concat(),
        )
        .env("RUST_BACKTRACE", "0")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let latest = run.join("checkpoints/latest.json");
    for _ in 0..3000 {
        if latest.is_file() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(latest.is_file(), "the first run never wrote a checkpoint");
    let config_before = std::fs::read_to_string(run.join("config.toml")).unwrap();

    let o = objnav(
        &[
            &[
                "train",
                "--out",
                run_s,
                "--episodes",
                "10",
                "--set",
                "train.seed=9",
            ][..],
            &common[..],
        ]
        .concat(),
    );
    assert!(!o.status.success());
    let o2 = objnav(&["train", "--resume", "--out", run_s, "--quiet"]);
    // 40,000 episodes take the first run about 20 s; were it done already, a resume is fine.
    if first.try_wait().unwrap().is_none() {
        assert!(!o2.status.success());
        // Refused for the owner, or (had it checkpointed first) for the run it holds.
        let e = stderr(&o);
        assert!(
            e.contains("already holds a run") || e.contains("in use by another objnav session"),
            "{e}"
        );
        let e = stderr(&o2);
        assert!(
            e.contains("in use by another objnav session") && e.contains("process "),
            "{e}"
        );
    }
    assert_eq!(
        std::fs::read_to_string(run.join("config.toml")).unwrap(),
        config_before
    );

    let out = first.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = std::fs::read_to_string(run.join("train.jsonl")).unwrap();
    let episodes: Vec<u64> = log
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["episodes"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert!(
        !episodes.is_empty() && episodes.windows(2).all(|w| w[0] < w[1]),
        "{episodes:?}"
    );
    // Free again once the owner has ended.
    let o = objnav(&[
        "train",
        "--resume",
        "--out",
        run_s,
        "--episodes",
        "41000",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn train_set_overrides_any_field_and_names_a_bad_one() {
    let o = objnav(&[
        "train",
        "--print-config",
        "--set",
        "a3c.lr=0.004",
        "--set",
        "reward.kind=depth",
        "--set",
        "reward.k=0.25",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("lr = 0.004") && text.contains("k = 0.25"),
        "{text}"
    );
    let o = objnav(&["train", "--print-config", "--set", "train.sed=2"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("[train] has no field `sed`"),
        "{}",
        stderr(&o)
    );
    let o = objnav(&["train", "--print-config", "--set", "nothing"]);
    assert!(stderr(&o).contains("KEY=VALUE"), "{}", stderr(&o));
}

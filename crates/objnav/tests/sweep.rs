//! `objnav sweep` end to end: a grid trained, skipped, sliced, resumed and written as a Slurm
//! array, and a recorded sweep continued on a clone without its run folders.
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::process::Output;

mod common;
use common::{objnav, stderr};

#[test]
fn a_sweep_trains_its_grid_skips_what_is_done_and_writes_a_slurm_array() {
    let dir = tempfile::tempdir().unwrap();
    let quick = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/quick.toml");
    let out = dir.path().join("runs");
    let sweep = dir.path().join("grid.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = {quick:?}\nout = {out:?}\n[set]\n\"train.episodes\" = 40\n\
             \"a3c.workers\" = 1\n\"train.checkpoint_every\" = 20\n\"scenes.prepared_dir\" = {:?}\n\
             \"eval.per_room\" = 4\n[axes]\n\"reward.kind\" = [\"binary\", \"area\"]\n\
             \"train.seed\" = [1, 2]\n",
            dir.path().join("prepared")
        ),
    )
    .unwrap();
    let sweep_s = sweep.to_str().unwrap();
    let stdout = |o: &Output| String::from_utf8_lossy(&o.stdout).into_owned();

    let o = objnav(&["sweep", sweep_s, "--dry-run"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o).matches(" new ").count(), 4, "{}", stdout(&o));
    let o = objnav(&["sweep", sweep_s, "--jobs", "2", "--eval", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("all 4 runs done"), "{}", stdout(&o));
    let run = out.join("reward.kind=area,train.seed=2");
    assert!(run.join("checkpoints/latest.json").is_file());
    assert!(std::fs::read_dir(run.join("eval")).unwrap().count() >= 1);
    let saved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(saved.contains("kind = \"area\"") && saved.contains("seed = 2"));

    // Run again: everything is done; shard 1/2 holds runs 1 and 3.
    let o = objnav(&["sweep", sweep_s, "--shard", "1/2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stdout(&o);
    assert_eq!(said.matches("done before, skipped").count(), 2, "{said}");
    assert!(said.contains("binary,train.seed=2") && said.contains("area,train.seed=2"));
    // `--only` picks runs by axis values (with a shard, both hold); a typo is named.
    let o = objnav(&[
        "sweep",
        sweep_s,
        "--only",
        "reward.kind=area",
        "--shard",
        "1/2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stdout(&o);
    assert!(said.contains("only reward.kind=area: 1 of them"), "{said}");
    assert_eq!(said.matches("done before, skipped").count(), 1, "{said}");
    assert!(said.contains("area,train.seed=2"), "{said}");
    let o = objnav(&["sweep", sweep_s, "--only", "reward.kind=aera", "--dry-run"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("binary, area"), "{}", stderr(&o));

    // Oversubscribing the cores is refused before anything runs.
    let o = objnav(&["sweep", sweep_s, "--jobs", "100000"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("a3c.workers"), "{}", stderr(&o));

    let script = dir.path().join("grid.sbatch");
    let o = objnav(&[
        "sweep",
        sweep_s,
        "--slurm",
        script.to_str().unwrap(),
        "--tasks",
        "3",
        "--eval",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=0-2"), "{text}");
    // Each task does what the writing command would: here, evaluate after training.
    assert!(
        text.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\" --eval --quiet"),
        "{text}"
    );
    assert!(out.join("slurm").is_dir());

    // A longer budget makes the finished runs partial: the sweep resumes one from its last
    // checkpoint (not from scratch) and trains it to the new total.
    let longer = std::fs::read_to_string(&sweep)
        .unwrap()
        .replace("\"train.episodes\" = 40", "\"train.episodes\" = 80");
    std::fs::write(&sweep, longer).unwrap();
    let one = ["--only", "reward.kind=area", "--only", "train.seed=2"];
    let o = objnav(&[&["sweep", sweep_s, "--dry-run"][..], &one[..]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stdout(&o);
    assert!(
        said.contains("resumes at ") && said.contains("/80"),
        "{said}"
    );
    let o = objnav(&[&["sweep", sweep_s, "--quiet"][..], &one[..]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stdout(&o);
    assert!(said.contains("resumed at "), "{said}");
    let o = objnav(&[&["sweep", sweep_s, "--dry-run"][..], &one[..]].concat());
    let said = stdout(&o);
    assert!(
        said.contains(" done ") && !said.contains("resumes"),
        "{said}"
    );

    // A bad axis fails at once, naming the run and the field.
    std::fs::write(&sweep, "[axes]\n\"a3c.lrr\" = [1, 2]\n").unwrap();
    let o = objnav(&["sweep", sweep_s, "--dry-run"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("lrr"), "{}", stderr(&o));
}

/// A sweep with `record` leaves each finished run's small record, which a clone without the
/// run folders skips and `objnav report` reads.
#[test]
fn a_recorded_sweep_continues_without_its_run_folders_and_reports_from_the_records() {
    let dir = tempfile::tempdir().unwrap();
    let quick = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/quick.toml");
    let out = dir.path().join("runs");
    let record = dir.path().join("results");
    let sweep = dir.path().join("grid.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = {quick:?}\nout = {out:?}\nrecord = {record:?}\n[set]\n\"train.episodes\" = 40\n\
             \"a3c.workers\" = 1\n\"train.log_every\" = 10\n\"scenes.prepared_dir\" = {:?}\n\
             \"eval.per_room\" = 4\n[axes]\n\"reward.kind\" = [\"binary\", \"depth\"]\n\
             \"train.seed\" = [1, 2]\n",
            dir.path().join("prepared")
        ),
    )
    .unwrap();
    let sweep_s = sweep.to_str().unwrap();
    let stdout = |o: &Output| String::from_utf8_lossy(&o.stdout).into_owned();

    // Only one of the four runs first: the sweep stops half-way.
    let o = objnav(&["sweep", sweep_s, "--eval", "--quiet", "--shard", "0/4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("recorded in"), "{}", stdout(&o));
    let first = record.join("reward.kind=binary,train.seed=1");
    for f in [
        "config.toml",
        "manifest.json",
        "train.jsonl",
        "selection.json",
    ] {
        assert!(first.join(f).is_file(), "{f} missing from the record");
    }
    assert!(
        !first.join("checkpoints").exists(),
        "no checkpoint in a record"
    );
    let sel: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(first.join("selection.json")).unwrap())
            .unwrap();
    let test = first.join(sel["test"]["result"].as_str().unwrap());
    let result = std::fs::read_to_string(&test).unwrap();
    assert!(result.contains("\"results\"") && !result.contains("trajectory"));
    let full = std::fs::read_to_string(
        out.join("reward.kind=binary,train.seed=1")
            .join(sel["test"]["result"].as_str().unwrap()),
    )
    .unwrap();
    assert!(
        full.contains("trajectory"),
        "the run folder keeps the trajectories"
    );

    // "Another clone": the run folders are gone, the records stay. The recorded run is not
    // trained again; the other three are.
    std::fs::remove_dir_all(&out).unwrap();
    let o = objnav(&["sweep", sweep_s, "--dry-run", "--eval"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stdout(&o).matches(" recorded ").count(),
        1,
        "{}",
        stdout(&o)
    );
    let o = objnav(&["sweep", sweep_s, "--eval", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stdout(&o);
    assert_eq!(said.matches(", skipped").count(), 1, "{said}");
    assert!(
        !out.join("reward.kind=binary,train.seed=1").exists(),
        "{said}"
    );
    assert_eq!(said.matches("; recorded in").count(), 3, "{said}");

    // The report reads the records alone.
    let report = dir.path().join("report");
    let o = objnav(&[
        "report",
        record.to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("4 runs"), "{}", stdout(&o));
    assert!(report.join("table1.md").is_file());

    // A changed sweep file does not pass an old record off as its own.
    let text = std::fs::read_to_string(&sweep).unwrap();
    std::fs::write(
        &sweep,
        text.replace("\"eval.per_room\" = 4", "\"a3c.lr\" = 0.5"),
    )
    .unwrap();
    let o = objnav(&["sweep", sweep_s, "--dry-run"]);
    assert!(
        stdout(&o).contains("another configuration"),
        "{}",
        stdout(&o)
    );
}

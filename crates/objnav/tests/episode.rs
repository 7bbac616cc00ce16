//! `objnav episode` end to end on a hand-written evaluation result for a real scene.
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::path::Path;
use std::process::{Command, Output};

fn objnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_objnav"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .env_remove("OBJNAV_DATA_DIR")
        .output()
        .unwrap()
}

/// A run folder whose `eval/` holds one result: two episodes in FloorPlan405, the first with a
/// three-step trajectory that pays a parent and succeeds, the second from an older objnav.
fn write_run(run: &Path) {
    let step = |action: &str, x: i32, z: i32, rot: i32, extra: serde_json::Value| {
        let mut v = serde_json::json!({"action": action, "x": x, "z": z, "rotation": rot,
            "horizon": 0, "step_penalty": -0.01});
        v.as_object_mut()
            .unwrap()
            .extend(extra.as_object().unwrap().clone());
        v
    };
    let result = serde_json::json!({
        "scene": "FloorPlan405", "room": "bathroom", "target": "Towel", "success": true,
        "length": 3, "optimal": 2, "travelled_m": 0.25, "optimal_m": 0.25, "reward": 5.48,
        "trajectory": {
            "grid_m": 0.25,
            "start": {"x": -2, "z": 4, "rotation": 0, "horizon": 0},
            "steps": [
                step("MoveAhead", -2, 5, 0, serde_json::json!({})),
                step("RotateRight", -2, 5, 45, serde_json::json!({"partial_parents": 0.5, "objects": [0]})),
                step("Done", -2, 5, 45, serde_json::json!({"step_penalty": 0.0, "success": 5.0})),
            ]
        }
    });
    let mut old = result.clone();
    old.as_object_mut().unwrap().remove("trajectory");
    let summary = serde_json::json!({"metric": "actions",
        "all": {"episodes": 2, "success": 1.0, "spl": 0.66},
        "long": {"episodes": 0, "success": 0.0, "spl": 0.0}, "per_room": {}});
    let report = serde_json::json!({
        "run": run, "checkpoint": run.join("checkpoints/ep-000000001"), "trained_episodes": 1,
        "episodes": "hand-written", "greedy": false, "metric": "actions",
        "summary": summary, "summary_metres": summary, "results": [result, old]
    });
    std::fs::create_dir_all(run.join("eval")).unwrap();
    std::fs::write(
        run.join("eval/ep000000001.json"),
        serde_json::to_string(&report).unwrap(),
    )
    .unwrap();
}

#[test]
fn episode_draws_a_png_and_bad_indices_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    write_run(&run);
    let png = dir.path().join("ep.png");
    let (r, p) = (run.to_str().unwrap(), png.to_str().unwrap());
    let o = objnav(&["episode", r, "--episode", "0", "--png", p]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&png).unwrap().to_rgb8();
    assert!(img.width() >= 600 && img.height() > 300);
    // The path's start colour, the target's red and the parents' blue are all there.
    let has = |c: [u8; 3]| img.pixels().any(|p| p.0 == c);
    assert!(has([0, 150, 60]), "no start marker");
    assert!(has([215, 25, 30]), "no target highlight");
    assert!(
        has([25, 95, 230]),
        "no parent highlight or partial_parents bar"
    );
    assert!(has([0, 160, 70]), "no success bar");

    let err = |args: &[&str]| {
        let o = objnav(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = err(&["episode", r, "--episode", "7", "--png", p]);
    assert!(
        e.contains("episode 7 is out of range") && e.contains("2 episodes"),
        "{e}"
    );
    let e = err(&["episode", r, "--episode", "1", "--png", p]);
    assert!(e.contains("no trajectory"), "{e}");
    let e = err(&["episode", "/nonexistent-run", "--episode", "0", "--png", p]);
    assert!(e.contains("nonexistent-run"), "{e}");
}

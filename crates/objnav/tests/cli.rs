//! The `objnav` binary end to end: listings, pictures, and clear errors for bad input.
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::process::{Command, Output};

fn objnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_objnav"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .env_remove("OBJNAV_DATA_DIR")
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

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
    let cases: [(&[&str], &str); 5] = [
        (&["--data-dir", "/nonexistent", "scenes"], "OBJNAV_DATA_DIR"),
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

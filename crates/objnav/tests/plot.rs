//! `objnav plot` end to end on small hand-written run folders: the figures exist as PNG and
//! SVG with real content, and a broken log is an error naming its file and line.
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::path::Path;
use std::process::{Command, Output};

fn objnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_objnav"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap()
}

/// One `train.jsonl` line, as the trainer's monitor writes it.
fn line(episodes: u64, success: f64) -> String {
    format!(
        concat!(
            r#"{{"episodes":{e},"frames":{f},"updates":{u},"elapsed_s":1.5,"steps_per_s":900.0,"#,
            r#""window":100,"success":{s},"length":{l},"reward":{r},"#,
            r#""terms":{{"step_penalty":-0.1,"success":{s},"partial_target":0.2,"partial_parents":0.0,"shaping":0.0}},"#,
            r#""loss":{loss},"policy_loss":0.5,"value_loss":{v},"entropy":1.7,"grad_norm":12.0,"value_gap":1e-7}}"#
        ),
        e = episodes,
        f = 10 * episodes,
        u = episodes / 8,
        s = success,
        l = 20.0 - 10.0 * success,
        r = success - 0.1,
        loss = 3.0 - success,
        v = 2.0 * (1.0 - success),
    )
}

fn write_run(dir: &Path, seed: u64, lines: &[String]) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("train.jsonl"), lines.join("\n") + "\n").unwrap();
    std::fs::write(
        dir.join("config.toml"),
        format!("[model]\nkind = \"a3c\"\n\n[train]\nepisodes = 500\nseed = {seed}\n"),
    )
    .unwrap();
}

#[test]
fn plot_writes_every_figure_as_png_and_svg() {
    let tmp = tempfile::tempdir().unwrap();
    let mut runs = Vec::new();
    for seed in 1..=2 {
        let dir = tmp.path().join(format!("quick-seed{seed}"));
        let lines: Vec<String> = (1..=5)
            .map(|i| line(100 * i, 0.1 * i as f64 + 0.05 * seed as f64))
            .collect();
        write_run(&dir, seed, &lines);
        runs.push(dir);
    }
    // A run of its own, logged at other episode counts.
    let other = tmp.path().join("other");
    write_run(&other, 1, &[line(150, 0.3), line(450, 0.6)]);
    std::fs::write(other.join("config.toml"), "[model]\nkind = \"gcn\"\n").unwrap();
    runs.push(other);
    let out = tmp.path().join("fig");
    let mut args = vec!["plot".to_owned()];
    args.extend(runs.iter().map(|r| r.display().to_string()));
    args.extend(["--out".to_owned(), out.display().to_string()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = objnav(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in [
        "success",
        "reward_terms",
        "length",
        "entropy",
        "losses",
        "grad_norm",
    ] {
        let png = std::fs::read(out.join(format!("{name}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{name}.png is not a PNG");
        assert!(png.len() > 10_000, "{name}.png is only {} bytes", png.len());
        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("</svg>"), "{name}.svg");
        assert!(
            svg.matches("<polyline").count() >= 3,
            "{name}.svg has no curves"
        );
        assert!(svg.contains("episodes"), "{name}.svg has no axis label");
    }
    let svg = std::fs::read_to_string(out.join("success.svg")).unwrap();
    assert!(svg.contains("Success rate"));
    // The two seeds are one group (mean and band), the other run a line of its own.
    assert!(svg.contains("quick: mean of 2 runs, band min–max"), "{svg}");
    assert!(svg.contains("\nother\n"), "{svg}");
    let o = objnav(&[
        "plot",
        &runs[0].display().to_string(),
        &runs[1].display().to_string(),
        "--band",
        "std",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(out.join("success.svg")).unwrap();
    assert!(svg.contains("quick: mean of 2 runs, band ±1 std"), "{svg}");
}

#[test]
fn a_broken_log_names_its_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("broken");
    write_run(
        &dir,
        1,
        &[
            line(100, 0.1),
            line(200, 0.2),
            r#"{"episodes": 300, "fra"#.to_owned(),
        ],
    );
    let out = tmp.path().join("fig");
    let o = objnav(&[
        "plot",
        &dir.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let at = format!("{}:3:", dir.join("train.jsonl").display());
    assert!(err.contains(&at), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // A folder without a log names the file it looked for.
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = objnav(&[
        "plot",
        &empty.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&empty.join("train.jsonl").display().to_string()),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

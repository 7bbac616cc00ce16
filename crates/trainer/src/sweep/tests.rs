//! Unit tests of sweep planning, status, shards and the Slurm script.

use super::*;

fn sweep(text: &str) -> Sweep {
    Sweep::parse(text, Path::new(".")).unwrap()
}

const GRID: &str = "out = \"o\"\n[set]\n\"train.episodes\" = 50\n[axes]\n\
                    \"model.kind\" = [\"a3c\", \"gcn\"]\n\"reward.kind\" = [\"binary\", \"depth\", \"area\"]\n\
                    \"train.seed\" = [1, 2]\n";

#[test]
fn the_grid_has_every_combination_once_in_order() {
    let s = sweep(GRID);
    let runs = s.runs().unwrap();
    assert_eq!(runs.len(), 12);
    let names: BTreeSet<&str> = runs.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names.len(), 12);
    assert_eq!(
        runs[0].name,
        "model.kind=a3c,reward.kind=binary,train.seed=1"
    );
    assert_eq!(
        runs[11].name,
        "model.kind=gcn,reward.kind=area,train.seed=2"
    );
    assert_eq!(runs[3].dir, Path::new("o").join(&runs[3].name));
    for r in &runs {
        assert_eq!(r.config.train.episodes, 50);
        assert_eq!(r.axes.len(), 3);
        assert_eq!(r.config.model.kind.to_string(), r.axes[0].value_text());
    }
}

/// Every sweep file shipped in `configs/` plans, with the runs its comments promise.
#[test]
fn the_shipped_sweeps_plan() {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let shipped = [
        ("sweep-quick.toml", 4),
        ("studies/adam-eps.toml", 10),
        ("studies/paper-text.toml", 80),
        ("studies/paper-reference.toml", 30),
        ("studies/compact-text.toml", 60),
        ("studies/compact-reference.toml", 18),
        ("studies/reward-scale-text.toml", 4),
        ("studies/reward-scale-code.toml", 4),
        ("studies/reward-scale-binary.toml", 3),
        ("studies/reward-scale-seeds.toml", 4),
        ("studies/reward-scale-lr.toml", 3),
        ("studies/reward-scale-batch.toml", 2),
    ];
    for (file, count) in shipped {
        let runs = Sweep::load(&configs.join(file)).unwrap().runs().unwrap();
        assert_eq!(runs.len(), count, "{file}");
    }
    // Every shipped study file is planned above, so none is left unchecked.
    for entry in std::fs::read_dir(configs.join("studies")).unwrap() {
        let name = format!("studies/{}", entry.unwrap().file_name().to_string_lossy());
        assert!(
            shipped.iter().any(|(file, _)| *file == name),
            "{name} is not in the_shipped_sweeps_plan"
        );
    }
    let paper = Sweep::load(&configs.join("studies/paper-text.toml")).unwrap();
    for r in paper.runs().unwrap() {
        assert_eq!(r.config.model.preset, agents::Preset::Paper);
        assert_eq!(r.config.train.episodes, 3_000_000);
        assert_eq!(r.config.train.keep_checkpoints, 0);
        assert_eq!(r.config.eval.select, crate::config::Select::Val);
    }
    let reference = Sweep::load(&configs.join("studies/paper-reference.toml")).unwrap();
    let variants: BTreeSet<String> = reference
        .runs()
        .unwrap()
        .iter()
        .map(|r| {
            assert_eq!(r.config.reward.kind(), "reference-code");
            r.config
                .to_toml()
                .lines()
                .find(|l| l.starts_with("variant"))
                .unwrap()
                .to_owned()
        })
        .collect();
    assert_eq!(variants.len(), 3, "{variants:?}");
    // The compact protocol records every run where git keeps it, one record per run.
    for (file, record) in [
        ("studies/compact-text.toml", "results/compact-text"),
        (
            "studies/compact-reference.toml",
            "results/compact-reference",
        ),
    ] {
        let s = Sweep::load(&configs.join(file)).unwrap();
        assert_eq!(s.record.as_deref(), Some(Path::new(record)), "{file}");
        for r in s.runs().unwrap() {
            assert_eq!(r.config.model.preset, agents::Preset::Compact);
            assert_eq!(r.config.train.episodes, 300_000);
            assert_eq!(r.config.eval.select, crate::config::Select::Val);
            assert_eq!(r.config.workers() * r.config.a3c.envs_per_worker, 16);
            assert_eq!(r.record.unwrap(), Path::new(record).join(&r.name));
        }
    }
}

#[test]
fn shards_are_disjoint_and_cover_the_grid() {
    let runs = sweep(GRID).runs().unwrap();
    for count in 1..=13 {
        let mut seen = vec![0usize; runs.len()];
        for index in 0..count {
            let shard = Shard { index, count };
            let n = runs.iter().filter(|r| shard.contains(r.index)).count();
            assert!(n.abs_diff(runs.len() / count) <= 1, "{shard}: {n} runs");
            for r in runs.iter().filter(|r| shard.contains(r.index)) {
                seen[r.index] += 1;
            }
        }
        assert!(seen.iter().all(|&k| k == 1), "{count} shards: {seen:?}");
    }
    for bad in ["4/4", "1", "a/2", "0/0", "-1/2"] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
    assert_eq!(
        "2/5".parse::<Shard>().unwrap(),
        Shard { index: 2, count: 5 }
    );
}

#[test]
fn only_keeps_the_runs_of_the_chosen_axis_values() {
    let s = sweep(GRID);
    let runs = s.runs().unwrap();
    let key = &s.axes[0].0;
    let first = Override::new(key.clone(), s.axes[0].1[0].clone()).value_text();
    let only: Only = format!("{key}={first}").parse().unwrap();
    only.check(&s).unwrap();
    let kept: Vec<&PlannedRun> = runs.iter().filter(|r| only.contains(r)).collect();
    assert_eq!(kept.len(), runs.len() / s.axes[0].1.len());
    assert!(
        kept.iter()
            .all(|r| r.name.starts_with(&format!("{key}={first},")))
    );
    // Two values of the first axis and one of the last: every pair, both must hold.
    let second = Override::new(key.clone(), s.axes[0].1[1].clone()).value_text();
    let (last, last_values) = s.axes.last().unwrap();
    let last_first = Override::new(last.clone(), last_values[0].clone()).value_text();
    let both: [Only; 2] = [
        format!("{key}={first},{second}").parse().unwrap(),
        format!("{last}={last_first}").parse().unwrap(),
    ];
    let n = runs
        .iter()
        .filter(|r| both.iter().all(|o| o.contains(r)))
        .count();
    assert_eq!(n, 2 * runs.len() / (s.axes[0].1.len() * last_values.len()));
    // Typos are named, with what the sweep has.
    let e = "a3c.lrr=1".parse::<Only>().unwrap().check(&s).unwrap_err();
    assert!(e.to_string().contains("not an axis"), "{e}");
    assert!(e.to_string().contains(key.as_str()), "{e}");
    let e = format!("{key}=nope").parse::<Only>().unwrap().check(&s);
    assert!(e.unwrap_err().to_string().contains(&first));
    for bad in ["model.kind", "=gcn", "model.kind=", "model.kind=gcn,"] {
        assert!(bad.parse::<Only>().is_err(), "{bad}");
    }
}

#[test]
fn bad_sweeps_are_named() {
    let e = |text: &str| {
        Sweep::parse(text, Path::new("."))
            .and_then(|s| s.runs())
            .unwrap_err()
            .to_string()
    };
    assert!(e("[axes]\n\"train.seed\" = []\n").contains("no values"));
    assert!(e("[axes]\n\"train.seed\" = [1, 1]\n").contains("repeated"));
    assert!(e("[set]\n\"train.seed\" = 1\n[axes]\n\"train.seed\" = [2]\n").contains("both"));
    assert!(e("[axes]\n\"a3c.lrr\" = [1]\n").contains("run a3c.lrr=1"));
    assert!(e("grid = 1\n").contains("grid"));
    assert!(e("base = \"missing.toml\"\n").contains("missing.toml"));
    assert!(
        e("[axes]\n\"scenes.prepared_dir\" = [\"a b\", \"a_b\"]\n").contains("share the folder")
    );
}

#[test]
fn a_complete_record_skips_the_run_even_without_its_folder() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("results");
    let s = Sweep {
        out: dir.path().join("runs"),
        ..sweep(&format!(
            "record = {:?}\n[set]\n\"train.episodes\" = 10\n[axes]\n\"train.seed\" = [1, 2]\n",
            rec.display().to_string()
        ))
    };
    let runs = s.runs().unwrap();
    assert_eq!(
        runs[1].record.as_deref(),
        Some(rec.join("train.seed=2").as_path())
    );
    let run = &runs[0];
    assert_eq!(run.status(false).unwrap(), RunStatus::New);
    // A record of the run trained to its 10 episodes, written where the sweep keeps them.
    let from = dir.path().join("elsewhere");
    std::fs::create_dir_all(&from).unwrap();
    let mut moved = run.config.clone();
    moved.scenes.prepared_dir = "/another/machine/cache".into();
    std::fs::write(from.join("config.toml"), moved.to_toml()).unwrap();
    let mut manifest = crate::manifest::Manifest::default();
    manifest.sessions.push(crate::manifest::Session {
        episodes_to: Some(10),
        ..Default::default()
    });
    manifest.save(&from).unwrap();
    crate::record::write(&from, run.record.as_ref().unwrap()).unwrap();
    assert!(!run.dir.exists());
    assert_eq!(run.status(false).unwrap(), RunStatus::Recorded);
    assert_eq!(
        run.status(true).unwrap(),
        RunStatus::New,
        "not evaluated yet"
    );
    assert_eq!(runs[1].status(false).unwrap(), RunStatus::New);
}

#[test]
fn a_sweep_without_axes_is_its_base() {
    let runs = sweep("").runs().unwrap();
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0].name, "base");
    assert_eq!(runs[0].config, RunConfig::default());
}

#[test]
fn status_follows_the_checkpoint_and_refuses_another_configuration() {
    let dir = tempfile::tempdir().unwrap();
    let s = Sweep {
        out: dir.path().to_owned(),
        ..sweep("[axes]\n\"train.seed\" = [1]\n")
    };
    let run = &s.runs().unwrap()[0];
    assert_eq!(run.status(false).unwrap(), RunStatus::New);
    // Killed before its first checkpoint: the planned run starts over, another is refused.
    std::fs::create_dir_all(&run.dir).unwrap();
    std::fs::write(run.dir.join("config.toml"), run.config.to_toml()).unwrap();
    assert_eq!(run.status(false).unwrap(), RunStatus::New);
    let mut stranger = run.clone();
    stranger.config.train.seed = 9;
    assert!(stranger.status(false).is_err(), "another run's folder");
    let ckpt = run.dir.join("checkpoints");
    std::fs::create_dir_all(ckpt.join("ep-10")).unwrap();
    let latest = crate::checkpoint::Latest {
        dir: "ep-10".into(),
        state: crate::checkpoint::TrainState {
            episodes: 10,
            ..Default::default()
        },
    };
    std::fs::write(
        ckpt.join("latest.json"),
        serde_json::to_string(&latest).unwrap(),
    )
    .unwrap();
    std::fs::write(
        ckpt.join("ep-10/state.json"),
        serde_json::to_string(&latest.state).unwrap(),
    )
    .unwrap();
    std::fs::write(run.dir.join("config.toml"), run.config.to_toml()).unwrap();
    let status = run.status(false);
    assert!(
        matches!(status, Ok(RunStatus::Partial { episodes: 10 })),
        "{status:?}"
    );
    let mut done = run.clone();
    done.config.train.episodes = 10;
    assert_eq!(done.status(false).unwrap(), RunStatus::Done);
    let mut other = run.clone();
    other.config.train.seed = 2;
    assert!(
        other
            .status(false)
            .unwrap_err()
            .to_string()
            .contains("another configuration")
    );
}

#[test]
fn the_slurm_script_runs_one_shard_per_array_task() {
    let s = Sweep {
        out: "runs/x".into(),
        ..sweep(GRID)
    };
    let script = slurm_script(
        Path::new("sweeps/x.toml"),
        &s,
        &SlurmOptions {
            tasks: 4,
            cpus: 2,
            time: "12:00:00".into(),
            binary: "/opt/objnav".into(),
            task_args: vec!["--eval".into(), "--device".into(), "cuda".into()],
        },
    );
    assert!(script.starts_with("#!/usr/bin/env bash\n"));
    for needle in [
        "#SBATCH --array=0-3",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=12:00:00",
        "#SBATCH --output=runs/x/slurm/%A_%a.log",
        "exec /opt/objnav sweep sweeps/x.toml --shard \"${SLURM_ARRAY_TASK_ID}/4\" \
         --eval --device cuda --quiet\n",
        "over 12 runs",
    ] {
        assert!(script.contains(needle), "{needle} in\n{script}");
    }
}

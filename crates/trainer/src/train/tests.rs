//! Unit tests of the training loop's pieces.

use approx::assert_relative_eq;

use super::*;
use crate::rollout::{batched_returns_and_advantages, returns_and_advantages};
use agents::{A3cLossConfig, LossTargets};

/// A resume keeps the log lines up to its checkpoint and drops later ones and a line
/// that a kill cut short.
#[test]
fn trim_log_keeps_lines_up_to_the_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("train.jsonl");
    trim_log(&p, 10).unwrap();
    assert!(!p.exists(), "a missing log stays missing");
    std::fs::write(
        &p,
        "{\"episodes\": 5}\n{\"episodes\": 10}\n{\"episodes\": 15}\n{\"episo",
    )
    .unwrap();
    trim_log(&p, 10).unwrap();
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        "{\"episodes\": 5}\n{\"episodes\": 10}\n"
    );
}

/// Workers of one run get distinct seeds, and every resume moves all of them.
#[test]
fn worker_seeds_differ_by_rank_and_resume() {
    let mut seen = std::collections::HashSet::new();
    for resumes in 0..3 {
        for rank in 0..16 {
            assert!(seen.insert(worker_seed(7, rank, resumes)));
        }
    }
    assert_eq!(worker_seed(7, 2, 0), 9, "seed + rank as the reference");
}

/// The A3C loss of a scripted 3-step rollout, by hand: the returns and advantages of this
/// module, then the agents crate's loss on known logits and values.
#[test]
fn loss_of_a_three_step_rollout_by_hand() {
    let dev = Device::flex();
    // Rewards -0.01, -0.01, 5 (success at the third step); V = 0.5, 1.0, 2.0; γ = 0.99.
    let rewards = [-0.01f32, -0.01, 5.0];
    let values = [0.5f32, 1.0, 2.0];
    let dones = [false, false, true];
    let (ret, adv) =
        batched_returns_and_advantages(&rewards, &dones, &values, &[0.0], 1, 0.99, 1.0);
    let r2 = 5.0f64;
    let r1 = -0.01 + 0.99 * r2;
    let r0 = -0.01 + 0.99 * r1;
    for (got, want) in ret.iter().zip([r0, r1, r2]) {
        assert_relative_eq!(f64::from(*got), want, epsilon = 1e-5);
    }
    for (t, want) in [r0 - 0.5, r1 - 1.0, r2 - 2.0].iter().enumerate() {
        assert_relative_eq!(f64::from(adv[t]), *want, epsilon = 1e-5);
    }
    // Logits: step 0 uniform; step 1 favours MoveAhead; step 2 favours Done.
    let logits: Vec<f32> = [
        [0.0f32, 0.0, 0.0, 0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    ]
    .concat();
    let actions = [1usize, 0, 5];
    let log_softmax = |row: &[f32]| -> Vec<f64> {
        let m = row.iter().map(|x| f64::from(*x)).fold(f64::MIN, f64::max);
        let z: f64 = row.iter().map(|x| (f64::from(*x) - m).exp()).sum();
        row.iter().map(|x| f64::from(*x) - m - z.ln()).collect()
    };
    let (mut pg, mut ent, mut vl) = (0.0f64, 0.0f64, 0.0f64);
    for t in 0..3 {
        let lp = log_softmax(&logits[t * 6..(t + 1) * 6]);
        pg -= lp[actions[t]] * f64::from(adv[t]);
        ent -= lp.iter().map(|l| l.exp() * l).sum::<f64>();
        vl += 0.5 * (f64::from(ret[t]) - f64::from(values[t])).powi(2);
    }
    let want_total = pg - 0.01 * ent + 0.5 * vl;
    let loss = A3cLossConfig::new().loss(
        Tensor::<2>::from_data(TensorData::new(logits, [3, 6]), &dev),
        Tensor::<2>::from_data(TensorData::new(values.to_vec(), [3, 1]), &dev),
        LossTargets {
            actions: &actions,
            advantages: &adv,
            returns: &ret,
            weights: None,
        },
    );
    assert_relative_eq!(f64::from(scalar(&loss.value)), vl, epsilon = 1e-4);
    assert_relative_eq!(f64::from(scalar(&loss.entropy)), ent, epsilon = 1e-4);
    assert_relative_eq!(f64::from(scalar(&loss.total)), want_total, epsilon = 1e-4);
}

#[test]
fn batched_targets_match_per_episode_returns() {
    // Two environments over 4 steps; env 0's episode ends at t = 1 and a new one runs on,
    // env 1 runs through and is bootstrapped.
    let b = 2;
    let rewards = [-0.01, 1.0, 5.0, -0.01, 0.5, 0.0, -0.01, 0.2];
    let dones = [false, false, true, false, false, false, false, false];
    let values = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8];
    let bootstrap = [0.9, 1.1];
    let (r, a) = batched_returns_and_advantages(&rewards, &dones, &values, &bootstrap, b, 0.9, 1.0);
    // Env 0, first episode: steps 0..2 ended (bootstrap 0).
    let (r0, a0) = returns_and_advantages(&[-0.01, 5.0], &[0.1, 0.3], 0.0, 0.9, 1.0);
    // Env 0, second episode: steps 2..4, bootstrapped.
    let (r1, a1) = returns_and_advantages(&[0.5, -0.01], &[0.5, 0.7], 0.9, 0.9, 1.0);
    // Env 1: all four steps, bootstrapped.
    let (r2, a2) = returns_and_advantages(
        &[1.0, -0.01, 0.0, 0.2],
        &[0.2, 0.4, 0.6, 0.8],
        1.1,
        0.9,
        1.0,
    );
    let env0_r = [r[0], r[2], r[4], r[6]];
    let env0_a = [a[0], a[2], a[4], a[6]];
    for (got, want) in env0_r.iter().zip(r0.iter().chain(&r1)) {
        assert_relative_eq!(got, want, epsilon = 1e-6);
    }
    for (got, want) in env0_a.iter().zip(a0.iter().chain(&a1)) {
        assert_relative_eq!(got, want, epsilon = 1e-6);
    }
    for (k, t) in [1usize, 3, 5, 7].iter().enumerate() {
        assert_relative_eq!(r[*t], r2[k], epsilon = 1e-6);
        assert_relative_eq!(a[*t], a2[k], epsilon = 1e-6);
    }
}

/// A fresh run starts only in an empty folder (its lock file aside); `Overwrite` empties a run
/// folder and still refuses a folder that holds no run.
#[test]
fn a_fresh_run_refuses_a_non_empty_folder_unless_it_overwrites_a_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    std::fs::write(out.join(crate::lock::LOCK_FILE), "").unwrap();
    clear_for_fresh_run(out, Existing::Refuse).expect("only the lock: empty");

    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    for existing in [Existing::Refuse, Existing::Overwrite] {
        let e = clear_for_fresh_run(out, existing).unwrap_err().to_string();
        assert!(
            e.contains("notes.txt") && e.contains("choose another --out"),
            "{e}"
        );
    }
    assert!(
        out.join("notes.txt").exists(),
        "a folder without a run is never emptied"
    );

    std::fs::write(out.join("config.toml"), "").unwrap();
    std::fs::write(out.join("train.jsonl"), "{}\n").unwrap();
    std::fs::create_dir_all(out.join("checkpoints/ep-5")).unwrap();
    let e = clear_for_fresh_run(out, Existing::Refuse)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--overwrite") && e.contains("train.jsonl"),
        "{e}"
    );
    assert!(out.join("train.jsonl").exists(), "refused: nothing lost");

    clear_for_fresh_run(out, Existing::Overwrite).unwrap();
    let left: Vec<_> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, [std::ffi::OsString::from(crate::lock::LOCK_FILE)]);
}

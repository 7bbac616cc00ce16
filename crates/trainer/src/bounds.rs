//! The ranges of a run configuration's counts and sizes, checked when a configuration is read
//! ([`RunConfig::validate`](crate::config::RunConfig::validate)), so that a mistyped value is
//! an error naming its field rather than a thread-spawn panic or an allocation that aborts.
//!
//! The bounds lie far beyond any sensible run (the reference uses 12 workers, one
//! environment each, 50-step rollouts and step caps of 30–200) and well inside what this
//! process can allocate: each is an order of magnitude or more above the largest value a
//! shipped configuration uses. docs/RELIABILITY.md lists them.

use crate::config::RunConfig;
use crate::{Error, Result};

/// `a3c.workers`: worker threads (0: one per core).
pub const WORKERS: u64 = 256;
/// `a3c.envs_per_worker`: lockstep environments per worker.
pub const ENVS_PER_WORKER: u64 = 4096;
/// Workers × environments per worker: the environments of a run in all.
pub const ENVS: u64 = 16_384;
/// `a3c.rollout`: steps per update.
pub const ROLLOUT: u64 = 10_000;
/// `train.limits.*`: an episode's step cap.
pub const STEP_LIMIT: u64 = 100_000;
/// `eval.envs`: lockstep environments of an evaluation.
pub const EVAL_ENVS: u64 = 4096;
/// `eval.per_room`, `eval.val_per_room`: episodes per room type of a generated episode set
/// ([`nav_env::episodes::MAX_PER_ROOM`]).
pub const PER_ROOM: u64 = nav_env::episodes::MAX_PER_ROOM as u64;

/// `Ok` when `value` lies in `lo..=hi`, else an error naming `field` and its range.
fn within(field: &str, value: u64, lo: u64, hi: u64) -> Result<()> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(Error::Config(format!(
            "{field} = {value}: must lie in {lo}..={hi}"
        )))
    }
}

/// Checks every count and size of `cfg` against its range.
///
/// # Errors
/// [`Error::Config`] naming the first field out of range, its value and its range.
pub fn check(cfg: &RunConfig) -> Result<()> {
    let a = &cfg.a3c;
    let n = |x: usize| x as u64;
    within("a3c.workers", n(a.workers), 0, WORKERS)?;
    within(
        "a3c.envs_per_worker",
        n(a.envs_per_worker),
        1,
        ENVS_PER_WORKER,
    )?;
    let envs = n(cfg.workers()).saturating_mul(n(a.envs_per_worker));
    if envs > ENVS {
        return Err(Error::Config(format!(
            "a3c.workers × a3c.envs_per_worker = {envs} environments: at most {ENVS}"
        )));
    }
    within("a3c.rollout", n(a.rollout), 1, ROLLOUT)?;
    let l = &cfg.train.limits;
    within("train.limits.train", u64::from(l.train), 1, STEP_LIMIT)?;
    within("train.limits.eval", u64::from(l.eval), 1, STEP_LIMIT)?;
    within(
        "train.limits.eval_living_room",
        u64::from(l.eval_living_room),
        1,
        STEP_LIMIT,
    )?;
    within("train.log_every", cfg.train.log_every, 1, u64::MAX)?;
    within(
        "train.checkpoint_every",
        cfg.train.checkpoint_every,
        1,
        u64::MAX,
    )?;
    within("eval.envs", n(cfg.eval.envs), 1, EVAL_ENVS)?;
    within("eval.per_room", n(cfg.eval.per_room), 1, PER_ROOM)?;
    within("eval.val_per_room", n(cfg.eval.val_per_room), 1, PER_ROOM)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn us(v: u64) -> usize {
        usize::try_from(v).unwrap()
    }

    fn u32_(v: u64) -> u32 {
        u32::try_from(v).unwrap()
    }

    /// Every field out of its range either way is an error naming it; the defaults and the
    /// ends of each range pass.
    #[test]
    fn each_bound_names_its_field() {
        check(&RunConfig::default()).unwrap();
        type Set = fn(&mut RunConfig, u64);
        let cases: [(&str, Set, u64, u64); 9] = [
            ("a3c.workers", |c, v| c.a3c.workers = us(v), 0, WORKERS),
            (
                "a3c.envs_per_worker",
                |c, v| c.a3c.envs_per_worker = us(v),
                1,
                ENVS_PER_WORKER,
            ),
            ("a3c.rollout", |c, v| c.a3c.rollout = us(v), 1, ROLLOUT),
            (
                "train.limits.train",
                |c, v| c.train.limits.train = u32_(v),
                1,
                STEP_LIMIT,
            ),
            (
                "train.limits.eval_living_room",
                |c, v| c.train.limits.eval_living_room = u32_(v),
                1,
                STEP_LIMIT,
            ),
            ("train.log_every", |c, v| c.train.log_every = v, 1, u64::MAX),
            ("eval.envs", |c, v| c.eval.envs = us(v), 1, EVAL_ENVS),
            ("eval.per_room", |c, v| c.eval.per_room = us(v), 1, PER_ROOM),
            (
                "eval.val_per_room",
                |c, v| c.eval.val_per_room = us(v),
                1,
                PER_ROOM,
            ),
        ];
        for (field, set, lo, hi) in cases {
            let at = |v: u64| {
                let mut c = RunConfig::default();
                c.a3c.workers = 1;
                set(&mut c, v);
                check(&c)
            };
            for ok in [lo, hi] {
                at(ok).unwrap_or_else(|e| panic!("{field} = {ok}: {e}"));
            }
            for bad in [lo.checked_sub(1), hi.checked_add(1)].into_iter().flatten() {
                let e = at(bad).unwrap_err().to_string();
                assert!(e.contains(&format!("{field} = {bad}: must lie in")), "{e}");
            }
        }
        let mut c = RunConfig::default();
        c.a3c.workers = 8;
        c.a3c.envs_per_worker = 4096;
        assert!(
            check(&c)
                .unwrap_err()
                .to_string()
                .contains("32768 environments")
        );
    }
}

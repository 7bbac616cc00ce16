//! The main thread's side of training: gathers the workers' episode and update records,
//! reports progress, writes the JSONL log (and its CSV twin, `train.csv`) every
//! `train.log_every` episodes and a checkpoint every `train.checkpoint_every`.

use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use scene_core::Progress;
use serde::{Deserialize, Serialize};

use super::{Counters, Ctx, Event, LOG_FILE, Shared, poisoned};
use crate::checkpoint::{self, TrainState};
use crate::io::{read_if_exists, write_atomic};
use crate::{Error, Result};

/// The CSV copy of the training log, beside `train.jsonl`: the same fields, the reward terms
/// flattened as `terms.<name>`, one row per log line, written in step with the JSONL.
pub(super) const CSV_FILE: &str = "train.csv";

/// A line of the training log (`train.jsonl`), aggregated over the episodes since the last
/// line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogLine {
    /// Episodes trained so far.
    pub episodes: u64,
    /// Environment steps so far.
    pub frames: u64,
    /// Updates so far.
    pub updates: u64,
    /// Seconds since this invocation started.
    pub elapsed_s: f64,
    /// Environment steps per second over the window.
    pub steps_per_s: f64,
    /// Episodes in the window.
    pub window: usize,
    /// Success rate in the window.
    pub success: f64,
    /// Mean episode length.
    pub length: f64,
    /// Mean episode return.
    pub reward: f64,
    /// Mean per-episode sum of each reward term.
    pub terms: TermMeans,
    /// Mean total loss per update.
    pub loss: f64,
    /// Mean policy loss per update.
    pub policy_loss: f64,
    /// Mean value loss per update.
    pub value_loss: f64,
    /// Mean entropy per step.
    pub entropy: f64,
    /// Mean gradient norm before clipping.
    pub grad_norm: f64,
    /// Largest difference, over the window's updates, between a value the acting pass
    /// computed and the same value in the batched re-forward (rounding only, about 1e-6; a
    /// larger gap means the update does not see what the policy saw).
    #[serde(default)]
    pub value_gap: f64,
}

/// Per-episode means of the reward terms.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TermMeans {
    /// Step penalties.
    pub step_penalty: f64,
    /// Success rewards.
    pub success: f64,
    /// Partial rewards for the target.
    pub partial_target: f64,
    /// Partial rewards for parents.
    pub partial_parents: f64,
    /// Shaping.
    pub shaping: f64,
}

impl LogLine {
    /// The columns of `train.csv`, in order: the JSONL fields, the reward terms flattened as
    /// `terms.<name>`.
    pub const CSV_COLUMNS: [&'static str; 20] = [
        "episodes",
        "frames",
        "updates",
        "elapsed_s",
        "steps_per_s",
        "window",
        "success",
        "length",
        "reward",
        "terms.step_penalty",
        "terms.success",
        "terms.partial_target",
        "terms.partial_parents",
        "terms.shaping",
        "loss",
        "policy_loss",
        "value_loss",
        "entropy",
        "grad_norm",
        "value_gap",
    ];

    /// The CSV header line (no newline).
    pub fn csv_header() -> String {
        Self::CSV_COLUMNS.join(",")
    }

    /// This line as a CSV row in [`Self::CSV_COLUMNS`] order (no newline). Reals are
    /// written in Rust's shortest round-trip form (`2.5e-7` for tiny ones), so the CSV holds the
    /// JSONL's values exactly.
    pub fn csv_row(&self) -> String {
        let t = &self.terms;
        [
            self.episodes.to_string(),
            self.frames.to_string(),
            self.updates.to_string(),
            format!("{:?}", self.elapsed_s),
            format!("{:?}", self.steps_per_s),
            self.window.to_string(),
            format!("{:?}", self.success),
            format!("{:?}", self.length),
            format!("{:?}", self.reward),
            format!("{:?}", t.step_penalty),
            format!("{:?}", t.success),
            format!("{:?}", t.partial_target),
            format!("{:?}", t.partial_parents),
            format!("{:?}", t.shaping),
            format!("{:?}", self.loss),
            format!("{:?}", self.policy_loss),
            format!("{:?}", self.value_loss),
            format!("{:?}", self.entropy),
            format!("{:?}", self.grad_norm),
            format!("{:?}", self.value_gap),
        ]
        .join(",")
    }
}

/// Rewrites `csv` from the JSONL log `jsonl` (header, then one row per readable line; a missing
/// log gives a header only). The monitor calls it before it appends, after a resume has
/// trimmed the JSONL back to its checkpoint, so the two files always hold the same lines.
pub(super) fn rewrite_csv(jsonl: &Path, csv: &Path) -> Result<()> {
    let mut out = LogLine::csv_header();
    out.push('\n');
    for line in read_if_exists(jsonl)?.unwrap_or_default().lines() {
        // The JSONL is the record; a line it cannot parse (cut short) has no row.
        if let Ok(l) = serde_json::from_str::<LogLine>(line) {
            out.push_str(&l.csv_row());
            out.push('\n');
        }
    }
    write_atomic(csv, out.as_bytes())?;
    Ok(())
}

/// Window accumulators of the monitor.
#[derive(Default)]
pub(super) struct Window {
    episodes: usize,
    successes: usize,
    length: f64,
    reward: f64,
    terms: TermMeans,
    updates: usize,
    loss: [f64; 4],
    steps: usize,
    grad_norm: f64,
    value_gap: f64,
}

impl Window {
    /// Adds one worker record to the window.
    fn add(&mut self, event: Event) {
        match event {
            Event::Episode(r, terms) => {
                self.episodes += 1;
                self.successes += usize::from(r.success);
                self.length += f64::from(r.length);
                self.reward += f64::from(r.reward);
                self.terms.step_penalty += f64::from(terms.step_penalty);
                self.terms.success += f64::from(terms.success);
                self.terms.partial_target += f64::from(terms.partial_target);
                self.terms.partial_parents += f64::from(terms.partial_parents);
                self.terms.shaping += f64::from(terms.shaping);
            }
            Event::Update {
                loss,
                steps,
                grad_norm,
                value_gap,
            } => {
                self.updates += 1;
                for (a, l) in self.loss.iter_mut().zip(loss) {
                    *a += f64::from(l);
                }
                self.steps += steps;
                self.grad_norm += f64::from(grad_norm);
                self.value_gap = self.value_gap.max(f64::from(value_gap));
            }
        }
    }
}

#[expect(
    clippy::too_many_arguments,
    reason = "the run's shared state, passed by parts"
)]
pub(super) fn monitor(
    ctx: &Ctx<'_>,
    shared: &Mutex<Shared>,
    counters: &Counters,
    rx: Receiver<Event>,
    out: &Path,
    progress: &mut TrainState,
    started: Instant,
    bar: &dyn Progress,
) -> Result<()> {
    let cfg = ctx.cfg;
    bar.start("episodes", ctx.total);
    let mut shown = counters.episodes.load(Ordering::SeqCst);
    bar.advance(shown, "");
    let mut message = String::new();
    let log_path = out.join(LOG_FILE);
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(Error::io(&log_path))?;
    let csv_path = out.join(CSV_FILE);
    rewrite_csv(&log_path, &csv_path)?;
    let mut csv = std::fs::OpenOptions::new()
        .append(true)
        .open(&csv_path)
        .map_err(Error::io(&csv_path))?;
    let mut w = Window::default();
    let mut window_start = (Instant::now(), counters.frames.load(Ordering::SeqCst));
    let mut next_log = (progress.episodes / cfg.train.log_every + 1) * cfg.train.log_every;
    let mut next_ckpt =
        (progress.episodes / cfg.train.checkpoint_every + 1) * cfg.train.checkpoint_every;
    let mut done = progress.episodes;
    loop {
        let event = rx.recv_timeout(Duration::from_millis(200));
        match event {
            Ok(e) => {
                done += u64::from(matches!(e, Event::Episode(..)));
                w.add(e);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if done > shown {
            bar.advance(done - shown, &message);
            shown = done;
        }
        if done >= next_log && w.episodes > 0 {
            let frames = counters.frames.load(Ordering::SeqCst);
            let dt = window_start.0.elapsed().as_secs_f64().max(1e-9);
            let line = log_line(
                &w,
                done,
                frames,
                shared,
                started,
                (frames - window_start.1) as f64 / dt,
            );
            progress.recent_success = line.success;
            message = format!(
                "SR {:.1}% reward {:.2} {:.0} steps/s",
                100.0 * line.success,
                line.reward,
                line.steps_per_s
            );
            use std::io::Write as _;
            writeln!(
                log,
                "{}",
                serde_json::to_string(&line).expect("a log line serialises")
            )
            .map_err(Error::io(&log_path))?;
            writeln!(csv, "{}", line.csv_row()).map_err(Error::io(&csv_path))?;
            w = Window::default();
            window_start = (Instant::now(), frames);
            next_log = (done / cfg.train.log_every + 1) * cfg.train.log_every;
        }
        if done >= next_ckpt && done < ctx.total && !counters.stop.load(Ordering::SeqCst) {
            let g = shared.lock().map_err(poisoned)?;
            progress.episodes = done;
            progress.frames = counters.frames.load(Ordering::SeqCst);
            progress.updates = g.updates;
            checkpoint::save_keeping(
                out,
                &g.model,
                &g.opt,
                progress,
                &g.carried,
                cfg.train.keep_checkpoints,
            )?;
            drop(g);
            next_ckpt = (done / cfg.train.checkpoint_every + 1) * cfg.train.checkpoint_every;
        }
    }
    bar.finish();
    Ok(())
}

pub(super) fn log_line(
    w: &Window,
    episodes: u64,
    frames: u64,
    shared: &Mutex<Shared>,
    started: Instant,
    steps_per_s: f64,
) -> LogLine {
    let n = w.episodes.max(1) as f64;
    let u = w.updates.max(1) as f64;
    let updates = shared.lock().map_or(0, |g| g.updates);
    LogLine {
        episodes,
        frames,
        updates,
        elapsed_s: started.elapsed().as_secs_f64(),
        steps_per_s,
        window: w.episodes,
        success: w.successes as f64 / n,
        length: w.length / n,
        reward: w.reward / n,
        terms: TermMeans {
            step_penalty: w.terms.step_penalty / n,
            success: w.terms.success / n,
            partial_target: w.terms.partial_target / n,
            partial_parents: w.terms.partial_parents / n,
            shaping: w.terms.shaping / n,
        },
        loss: w.loss[0] / u,
        policy_loss: w.loss[1] / u,
        value_loss: w.loss[2] / u,
        entropy: w.loss[3] / w.steps.max(1) as f64,
        grad_norm: w.grad_norm / u,
        value_gap: w.value_gap,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

    use super::*;

    fn line(episodes: u64) -> LogLine {
        LogLine {
            episodes,
            frames: 10 * episodes,
            updates: 3,
            elapsed_s: 1.25,
            steps_per_s: 100.5,
            window: 4,
            success: 0.1 + 0.2,
            length: 12.0,
            reward: -0.5,
            terms: TermMeans {
                step_penalty: -0.3,
                success: 0.7,
                partial_target: 0.0,
                partial_parents: 0.0,
                shaping: 1e-9,
            },
            loss: 1.0,
            policy_loss: 0.5,
            value_loss: 0.25,
            entropy: 1.79,
            grad_norm: 7.0,
            value_gap: 3e-8,
        }
    }

    /// Flattens a JSON object as the CSV does: nested keys as `outer.inner`.
    fn flatten(v: &serde_json::Value, prefix: &str, out: &mut Vec<(String, serde_json::Value)>) {
        for (k, v) in v.as_object().unwrap() {
            let key = format!("{prefix}{k}");
            if v.is_object() {
                flatten(v, &format!("{key}."), out);
            } else {
                out.push((key, v.clone()));
            }
        }
    }

    #[test]
    fn csv_columns_are_the_jsonl_fields_and_rows_hold_the_same_values() {
        let l = line(8);
        let mut fields = Vec::new();
        flatten(&serde_json::to_value(&l).unwrap(), "", &mut fields);
        let mut names: Vec<&str> = fields.iter().map(|(k, _)| k.as_str()).collect();
        let mut cols = LogLine::CSV_COLUMNS.to_vec();
        names.sort_unstable();
        cols.sort_unstable();
        assert_eq!(names, cols, "a LogLine field is missing from the CSV");
        let row = l.csv_row();
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), LogLine::CSV_COLUMNS.len());
        for (k, v) in &fields {
            let i = LogLine::CSV_COLUMNS.iter().position(|c| c == k).unwrap();
            let cell: f64 = cells[i].parse().unwrap();
            assert_eq!(Some(cell), v.as_f64(), "{k}");
        }
    }

    #[test]
    fn the_csv_is_rebuilt_from_the_trimmed_log() {
        let dir = tempfile::tempdir().unwrap();
        let (jsonl, csv) = (dir.path().join("train.jsonl"), dir.path().join("train.csv"));
        // No log yet (a fresh run): a header only, whatever an old CSV held.
        std::fs::write(&csv, "stale\n1,2\n").unwrap();
        rewrite_csv(&jsonl, &csv).unwrap();
        assert_eq!(
            std::fs::read_to_string(&csv).unwrap(),
            LogLine::csv_header() + "\n"
        );
        // A log trimmed back to episode 2 after the CSV had rows to 3: rows 1 and 2 only.
        let log: String = [1, 2]
            .iter()
            .map(|&e| serde_json::to_string(&line(e)).unwrap() + "\n")
            .collect();
        std::fs::write(&jsonl, log + "{\"episodes\": 3, \"fra").unwrap();
        rewrite_csv(&jsonl, &csv).unwrap();
        let text = std::fs::read_to_string(&csv).unwrap();
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows.len(), 3, "{text}");
        assert_eq!(rows[1], line(1).csv_row());
        assert_eq!(rows[2], line(2).csv_row());
    }
}

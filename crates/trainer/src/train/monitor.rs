//! The main thread's side of training: gathers the workers' episode and update records,
//! reports progress, writes the JSONL log every `train.log_every` episodes and a checkpoint
//! every `train.checkpoint_every`.

use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use scene_core::Progress;
use serde::{Deserialize, Serialize};

use super::{Counters, Ctx, Event, LOG_FILE, Shared, poisoned};
use crate::checkpoint::{self, TrainState};
use crate::{Error, Result};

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
            w = Window::default();
            window_start = (Instant::now(), frames);
            next_log = (done / cfg.train.log_every + 1) * cfg.train.log_every;
        }
        if done >= next_ckpt && done < ctx.total && !counters.stop.load(Ordering::SeqCst) {
            let g = shared.lock().map_err(poisoned)?;
            progress.episodes = done;
            progress.frames = counters.frames.load(Ordering::SeqCst);
            progress.updates = g.updates;
            checkpoint::save(out, &g.model, &g.opt, progress)?;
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

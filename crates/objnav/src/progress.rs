//! The command line's rendering of the libraries' [`Progress`] reports: an indicatif bar with
//! rate and ETA on a terminal, a plain log line every few seconds otherwise (so a run under
//! `nohup`, CI or Slurm still shows that it moves), nothing with `--quiet`.

use std::io::IsTerminal as _;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use scene_core::Progress;

/// How often the log-line renderer writes.
const LOG_EVERY: Duration = Duration::from_secs(5);

/// A [`Progress`] for the terminal or a log.
pub(crate) enum Reporter {
    /// An indicatif bar on stderr.
    Bar(ProgressBar),
    /// Plain lines on stderr, at most one per [`LOG_EVERY`].
    Log(Mutex<LogState>),
    /// Nothing.
    Quiet,
}

/// The log-line renderer's state.
pub(crate) struct LogState {
    what: String,
    total: u64,
    done: u64,
    started: Instant,
    last: Instant,
}

impl Reporter {
    /// A bar when stderr is a terminal, log lines otherwise, nothing when `quiet`.
    pub(crate) fn new(quiet: bool) -> Reporter {
        if quiet {
            Reporter::Quiet
        } else if std::io::stderr().is_terminal() {
            Reporter::Bar(ProgressBar::hidden())
        } else {
            let now = Instant::now();
            Reporter::Log(Mutex::new(LogState {
                what: String::new(),
                total: 0,
                done: 0,
                started: now,
                last: now,
            }))
        }
    }
}

/// `12.3 s`, `4 min 05 s`, `1 h 02 min`.
fn duration(s: f64) -> String {
    let s = s.max(0.0);
    if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{} min {:02} s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!(
            "{} h {:02} min",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64
        )
    }
}

impl LogState {
    fn line(&self) -> String {
        let elapsed = self.started.elapsed().as_secs_f64();
        let done = self.done.min(self.total);
        let eta = if done > 0 && self.total > done {
            format!(
                ", eta {}",
                duration(elapsed / done as f64 * (self.total - done) as f64)
            )
        } else {
            String::new()
        };
        format!(
            "{}: {done}/{} after {}{eta}",
            self.what,
            self.total,
            duration(elapsed)
        )
    }
}

impl Progress for Reporter {
    fn start(&self, what: &str, total: u64) {
        match self {
            Reporter::Bar(bar) => {
                bar.reset();
                bar.set_length(total);
                bar.set_position(0);
                bar.set_style(
                    ProgressStyle::with_template(&format!(
                        "[{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} {what} ({{per_sec}}, eta {{eta}}) {{msg}}"
                    ))
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
                );
                bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            }
            Reporter::Log(state) => {
                if let Ok(mut s) = state.lock() {
                    let now = Instant::now();
                    *s = LogState {
                        what: what.to_owned(),
                        total,
                        done: 0,
                        started: now,
                        last: now,
                    };
                }
            }
            Reporter::Quiet => {}
        }
    }

    fn advance(&self, n: u64, item: &str) {
        match self {
            Reporter::Bar(bar) => {
                // Never past the total (a resumed run may report more than it planned).
                let len = bar.length().unwrap_or(u64::MAX);
                bar.set_position((bar.position() + n).min(len));
                if !item.is_empty() {
                    bar.set_message(item.to_owned());
                }
            }
            Reporter::Log(state) => {
                if let Ok(mut s) = state.lock() {
                    s.done += n;
                    if s.last.elapsed() >= LOG_EVERY {
                        s.last = Instant::now();
                        let mut line = s.line();
                        if !item.is_empty() {
                            line.push_str(&format!(" ({item})"));
                        }
                        eprintln!("{line}");
                    }
                }
            }
            Reporter::Quiet => {}
        }
    }

    fn note(&self, message: &str) {
        match self {
            Reporter::Bar(bar) if !bar.is_hidden() => bar.println(message),
            Reporter::Quiet => {}
            _ => eprintln!("{message}"),
        }
    }

    fn finish(&self) {
        match self {
            Reporter::Bar(bar) => {
                bar.finish_and_clear();
                bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
            }
            Reporter::Log(state) => {
                if let Ok(s) = state.lock()
                    && s.total > 0
                    && s.started.elapsed() >= LOG_EVERY
                {
                    eprintln!("{}", s.line());
                }
            }
            Reporter::Quiet => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_well() {
        assert_eq!(duration(12.34), "12.3 s");
        assert_eq!(duration(245.0), "4 min 05 s");
        assert_eq!(duration(3720.0), "1 h 02 min");
    }

    #[test]
    fn log_lines_count_and_estimate() {
        let now = Instant::now();
        let s = LogState {
            what: "scenes".into(),
            total: 10,
            done: 4,
            started: now - Duration::from_secs(8),
            last: now,
        };
        let line = s.line();
        assert!(line.starts_with("scenes: 4/10 after 8."), "{line}");
        assert!(line.contains("eta 12."), "{line}");
    }

    #[test]
    fn quiet_reports_nothing_and_bars_stop_at_their_total() {
        Reporter::Quiet.start("x", 3);
        Reporter::Quiet.advance(5, "y");
        let bar = Reporter::Bar(ProgressBar::hidden());
        bar.start("episodes", 3);
        bar.advance(5, "");
        let Reporter::Bar(b) = &bar else {
            unreachable!()
        };
        assert_eq!(b.position(), 3);
    }
}

//! A small observer for long work, so that libraries report progress without depending on a
//! terminal UI: the command line renders it with a progress bar, tests and library users pass
//! [`Silent`] or their own implementation.

/// Receives progress reports of long work (preparing scenes, training, evaluation).
///
/// Implementations must be cheap and thread-safe: [`Progress::advance`] may be called from
/// several worker threads at once.
pub trait Progress: Sync {
    /// Work of `total` units (scenes, states, episodes) described by `what` begins.
    fn start(&self, what: &str, total: u64) {
        let _ = (what, total);
    }

    /// `n` more units are done; `item` names what is being worked on now (may be empty).
    fn advance(&self, n: u64, item: &str);

    /// A message that must reach the user even while a bar is drawn (a rebuilt file, say).
    fn note(&self, message: &str) {
        let _ = message;
    }

    /// The work begun by the last [`Progress::start`] has ended.
    fn finish(&self) {}
}

/// Reports nothing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Silent;

impl Progress for Silent {
    fn advance(&self, _n: u64, _item: &str) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU64, Ordering};

    struct Count(AtomicU64);
    impl Progress for Count {
        fn advance(&self, n: u64, _item: &str) {
            self.0.fetch_add(n, Ordering::Relaxed);
        }
    }

    #[test]
    fn defaults_do_nothing_and_advance_counts() {
        let c = Count(AtomicU64::new(0));
        c.start("states", 10);
        c.advance(3, "a");
        c.advance(4, "");
        c.note("hello");
        c.finish();
        assert_eq!(c.0.load(Ordering::Relaxed), 7);
        Silent.advance(1, "x");
    }
}

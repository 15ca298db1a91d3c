//! Runs a tree to completion: ticks when a node asks for it (a wake-up), when a node's
//! deadline comes, or at a fixed period of the tree's clock (default 50 Hz), whichever is
//! first.

use crate::status::Status;
use crate::tree::{RuntimeError, Tree};

/// Tick pacing.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Seconds between ticks when nothing asks for one sooner.
    pub period: f64,
    /// Stop after this many ticks (the root is halted), if given.
    pub max_ticks: Option<u64>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions { period: 0.02, max_ticks: None }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    /// The root finished with this status.
    Finished(Status),
    /// The tick limit was reached; the tree was halted.
    TickLimit,
}

/// Ticks `tree` until its root finishes or the limit is reached.
pub fn run(tree: &mut Tree, opts: RunOptions) -> Result<RunEnd, RuntimeError> {
    let clock = tree.clock().clone();
    let mut next = clock.now();
    loop {
        if opts.max_ticks.is_some_and(|m| tree.tick_count() >= m) {
            tree.halt_tree();
            return Ok(RunEnd::TickLimit);
        }
        let s = tree.tick_once()?;
        if s != Status::Running {
            return Ok(RunEnd::Finished(s));
        }
        next += opts.period;
        let now = clock.now();
        if next < now {
            next = now; // fell behind: do not burst
        }
        if tree.wake_requested() {
            continue;
        }
        let until = tree.next_deadline().map_or(next, |d| d.min(next));
        clock.wait_until(until, tree.wake_signal());
    }
}

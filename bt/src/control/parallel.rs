//! Parallel: ticks every unfinished child each tick; succeeds when `success_count` children
//! succeeded, fails when `failure_count` failed or success became impossible. Thresholds
//! are checked after each child, finished children are never ticked again, and the rest are
//! halted as soon as the outcome is decided, even mid-loop. A negative threshold counts from
//! the number of children (-1 = all).

use crate::port::Input;
use crate::registry::{Build, Category, NodeTypeInfo, input};
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};

/// Counters of the current run.
#[derive(Debug, Clone, Default)]
pub(crate) struct State {
    pub success_threshold: Option<Input<i64>>,
    pub failure_threshold: Option<Input<i64>>,
    pub successes: u32,
    pub failures: u32,
}

impl State {
    pub(crate) fn new(b: &Build<'_>) -> Result<State, String> {
        Ok(State {
            success_threshold: Some(b.input("success_count")?),
            failure_threshold: Some(b.input("failure_count")?),
            successes: 0,
            failures: 0,
        })
    }
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "Parallel",
        Category::Control,
        "Ticks all children; succeeds or fails when a threshold of them has.",
    )
    .port(
        input::<i64>(
            "success_count",
            "Successes needed to succeed; negative counts from the number of children (-1: all).",
        )
        .with_default(-1i64),
    )
    .port(
        input::<i64>("failure_count", "Failures that make it fail; negative counts from the number of children.")
            .with_default(1i64),
    )
}

/// BT.CPP's threshold rule: negative values count back from the number of children.
pub(crate) fn threshold(v: i64, n: u32) -> u32 {
    if v < 0 { (i64::from(n) + v + 1).max(0) as u32 } else { v.min(i64::from(u32::MAX)) as u32 }
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let n = t.child_count(id);
    let (sv, fv, mut successes, mut failures) = match &t.slots[id].kind {
        Kind::Parallel(s) => {
            let read = |i: &Option<Input<i64>>, d: i64| i.as_ref().map_or(Ok(d), |i| t.read_int(id, i));
            (read(&s.success_threshold, -1)?, read(&s.failure_threshold, 1)?, s.successes, s.failures)
        }
        _ => return Err(t.error(id, "not a Parallel")),
    };
    let (need_success, need_failure) = (threshold(sv, n), threshold(fv, n));
    if n < need_success {
        return Err(t.error(id, format!("{n} children can never reach success_count {need_success}")));
    }
    if n < need_failure {
        return Err(t.error(id, format!("{n} children can never reach failure_count {need_failure}")));
    }
    t.set_status(id, Status::Running);
    let first = t.child_pos(id, 0);
    let mut skipped = 0;
    for pos in first..first + n as usize {
        if !t.done[pos] {
            let c = t.children[pos] as usize;
            match t.tick_node(c)? {
                Status::Skipped => skipped += 1,
                Status::Success => {
                    t.done[pos] = true;
                    successes += 1;
                }
                Status::Failure => {
                    t.done[pos] = true;
                    failures += 1;
                }
                Status::Running => {}
                Status::Idle => return Err(t.error(c, "a child returned Idle")),
            }
        }
        let decided = if successes >= need_success || (sv < 0 && successes + skipped >= need_success) {
            Some(Status::Success)
        } else if n - failures < need_success || failures == need_failure {
            Some(Status::Failure)
        } else {
            None
        };
        if let Some(result) = decided {
            finish(t, id);
            return Ok(result);
        }
    }
    if let Kind::Parallel(s) = &mut t.slots[id].kind {
        s.successes = successes;
        s.failures = failures;
    }
    Ok(if skipped == n { Status::Skipped } else { Status::Running })
}

fn finish(t: &mut Tree, id: usize) {
    if let Kind::Parallel(s) = &mut t.slots[id].kind {
        s.successes = 0;
        s.failures = 0;
    }
    let (a, b) = (t.child_pos(id, 0), t.child_pos(id, 0) + t.child_count(id) as usize);
    t.done[a..b].fill(false);
    t.reset_children(id);
}

//! ParallelAll: ticks every unfinished child until all have finished; fails if at least
//! `max_failures` of them failed (negative counts from the number of children).

use super::parallel::threshold;
use crate::port::Input;
use crate::registry::{Build, Category, NodeTypeInfo, input};
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};

/// Counters of the current run.
#[derive(Debug, Clone, Default)]
pub(crate) struct State {
    pub max_failures: Option<Input<i64>>,
    pub failures: u32,
}

impl State {
    pub(crate) fn new(b: &Build<'_>) -> Result<State, String> {
        Ok(State { max_failures: Some(b.input("max_failures")?), failures: 0 })
    }
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "ParallelAll",
        Category::Control,
        "Ticks all children until all finish; fails if max_failures of them failed.",
    )
    .port(
        input::<i64>("max_failures", "Failures that make it fail; negative counts from the number of children.")
            .with_default(1i64),
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let n = t.child_count(id);
    let (mf, mut failures) = match &t.slots[id].kind {
        Kind::ParallelAll(s) => (s.max_failures.as_ref().map_or(Ok(1), |i| t.read_int(id, i))?, s.failures),
        _ => return Err(t.error(id, "not a ParallelAll")),
    };
    let need_failure = threshold(mf, n);
    if n < need_failure {
        return Err(t.error(id, format!("{n} children can never reach max_failures {need_failure}")));
    }
    t.set_status(id, Status::Running);
    let mut skipped = 0;
    let mut finished = 0;
    for i in 0..n {
        let pos = t.child_pos(id, i);
        if t.done[pos] {
            finished += 1;
            continue;
        }
        let c = t.child(id, i);
        match t.tick_node(c)? {
            Status::Success => {
                t.done[pos] = true;
                finished += 1;
            }
            Status::Failure => {
                t.done[pos] = true;
                finished += 1;
                failures += 1;
            }
            Status::Running => {}
            Status::Skipped => skipped += 1,
            Status::Idle => return Err(t.error(c, "a child returned Idle")),
        }
    }
    if skipped == n {
        return Ok(Status::Skipped);
    }
    if skipped + finished >= n {
        let a = t.child_pos(id, 0);
        t.done[a..a + n as usize].fill(false);
        t.reset_children(id);
        if let Kind::ParallelAll(s) = &mut t.slots[id].kind {
            s.failures = 0;
        }
        return Ok(if failures >= need_failure { Status::Failure } else { Status::Success });
    }
    if let Kind::ParallelAll(s) = &mut t.slots[id].kind {
        s.failures = failures;
    }
    Ok(Status::Running)
}

//! RetryUntilSuccessful (alias Retry): ticks its child again after each failure, up to
//! `num_attempts` times (-1: forever). After a failure of a child that started this tick it
//! returns Running and asks for an immediate re-tick (as BT.CPP 4 trees from its factory), so
//! a long loop never blocks a tick.

use crate::port::Input;
use crate::registry::{Build, Category, NodeTypeInfo, input};
use crate::status::Status;
use crate::tree::{Kind, RuntimeError, Tree};

/// Attempts made in the current run.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub attempts: Input<i64>,
    pub tries: i64,
    pub all_skipped: bool,
}

impl State {
    pub(crate) fn new(b: &Build<'_>) -> Result<State, String> {
        Ok(State { attempts: b.input("num_attempts")?, tries: 0, all_skipped: true })
    }
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "RetryUntilSuccessful",
        Category::Decorator,
        "Retries its child after a failure, up to num_attempts times.",
    )
    .aliases(&["Retry"])
    .port(input::<i64>("num_attempts", "Attempts before failing; -1 retries forever."))
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, RuntimeError> {
    let (max, mut tries, mut all_skipped) = match &t.slots[id].kind {
        Kind::Retry(s) => (t.read_int(id, &s.attempts)?, s.tries, s.all_skipped),
        _ => return Err(t.error(id, "not a Retry")),
    };
    if t.status_of(id) == Status::Idle {
        all_skipped = true;
    }
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    let mut do_loop = tries < max || max == -1;
    let mut result = None;
    while do_loop {
        let prev = t.status_of(c);
        let s = t.tick_node(c)?;
        all_skipped &= s == Status::Skipped;
        match s {
            Status::Success => {
                tries = 0;
                t.halt_node(c);
                result = Some(Status::Success);
                break;
            }
            Status::Failure => {
                tries += 1;
                do_loop = tries < max || max == -1;
                t.halt_node(c);
                if prev == Status::Idle && do_loop {
                    t.wake.raise();
                    result = Some(Status::Running);
                    break;
                }
            }
            Status::Running => {
                result = Some(Status::Running);
                break;
            }
            Status::Skipped => {
                t.halt_node(c);
                result = Some(Status::Skipped);
                break;
            }
            Status::Idle => return Err(t.error(c, "a child returned Idle")),
        }
    }
    let result = result.unwrap_or_else(|| {
        tries = 0;
        if all_skipped { Status::Skipped } else { Status::Failure }
    });
    if let Kind::Retry(s) = &mut t.slots[id].kind {
        s.tries = tries;
        s.all_skipped = all_skipped;
    }
    Ok(result)
}

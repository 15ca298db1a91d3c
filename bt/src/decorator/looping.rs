//! The loop shared by RetryUntilSuccessful and Repeat, which mirror each other: the child is
//! ticked again after each `again` result (Failure for Retry, Success for Repeat) up to `limit`
//! times (-1: forever), and the other result ends the loop. After an `again` result of a child
//! that started this tick, the loop returns Running and asks for an immediate re-tick (as
//! BT.CPP 4 trees from its factory), so a long loop never blocks a tick.

use crate::port::Input;
use crate::registry::Build;
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};

/// Iterations made in the current run.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub limit: Input<i64>,
    pub count: i64,
    pub all_skipped: bool,
}

impl State {
    pub(crate) fn new(b: &Build<'_>, port: &str) -> Result<State, String> {
        Ok(State { limit: b.input(port)?, count: 0, all_skipped: true })
    }
}

pub(crate) fn run(t: &mut Tree, id: usize, again: Status) -> Result<Status, Fault> {
    let (max, mut count, mut all_skipped) = match &t.slots[id].kind {
        Kind::Retry(s) | Kind::Repeat(s) => (t.read_int(id, &s.limit)?, s.count, s.all_skipped),
        _ => return Err(t.error(id, "not a loop decorator")),
    };
    if t.status_of(id) == Status::Idle {
        all_skipped = true;
    }
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    let mut do_loop = count < max || max == -1;
    let mut result = None;
    while do_loop {
        let prev = t.status_of(c);
        let s = t.tick_node(c)?;
        all_skipped &= s == Status::Skipped;
        match s {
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
            s if s == again => {
                count += 1;
                do_loop = count < max || max == -1;
                t.halt_node(c);
                if prev == Status::Idle && do_loop {
                    t.wake.raise();
                    result = Some(Status::Running);
                    break;
                }
            }
            other => {
                count = 0;
                t.halt_node(c);
                result = Some(other);
                break;
            }
        }
    }
    let result = result.unwrap_or_else(|| {
        count = 0;
        if all_skipped { Status::Skipped } else { again }
    });
    if let Kind::Retry(s) | Kind::Repeat(s) = &mut t.slots[id].kind {
        s.count = count;
        s.all_skipped = all_skipped;
    }
    Ok(result)
}

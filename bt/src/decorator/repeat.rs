//! Repeat: ticks its child again after each success, `num_cycles` times (-1: forever); a
//! failure stops it. After a success of a child that started this tick it returns Running
//! and asks for an immediate re-tick, as RetryUntilSuccessful does.

use crate::port::Input;
use crate::registry::{Build, Category, NodeTypeInfo, input};
use crate::status::Status;
use crate::tree::{Kind, RuntimeError, Tree};

/// Cycles done in the current run.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub cycles: Input<i64>,
    pub count: i64,
    pub all_skipped: bool,
}

impl State {
    pub(crate) fn new(b: &Build<'_>) -> Result<State, String> {
        Ok(State { cycles: b.input("num_cycles")?, count: 0, all_skipped: true })
    }
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("Repeat", Category::Decorator, "Repeats its child num_cycles times while it succeeds.")
        .port(input::<i64>("num_cycles", "Repetitions; -1 repeats forever."))
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, RuntimeError> {
    let (max, mut count, mut all_skipped) = match &t.slots[id].kind {
        Kind::Repeat(s) => (t.read_int(id, &s.cycles)?, s.count, s.all_skipped),
        _ => return Err(t.error(id, "not a Repeat")),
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
            Status::Success => {
                count += 1;
                do_loop = count < max || max == -1;
                t.halt_node(c);
                if prev == Status::Idle && do_loop {
                    t.wake.raise();
                    result = Some(Status::Running);
                    break;
                }
            }
            Status::Failure => {
                count = 0;
                t.halt_node(c);
                result = Some(Status::Failure);
                break;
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
        count = 0;
        if all_skipped { Status::Skipped } else { Status::Success }
    });
    if let Kind::Repeat(s) = &mut t.slots[id].kind {
        s.count = count;
        s.all_skipped = all_skipped;
    }
    Ok(result)
}

//! Sequence: ticks children in order until one fails. Remembers its place while a child
//! runs, so a finished child is not ticked again (use ReactiveSequence for that). A failure
//! resets it; success of all children resets it.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Kind, RuntimeError, Tree};

/// Place and skip bookkeeping shared by Sequence, SequenceWithMemory and Fallback.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct State {
    pub current: u32,
    pub all_skipped: bool,
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "Sequence",
        Category::Control,
        "Ticks children in order; fails at the first failure, succeeds when all succeed.",
    )
}

pub(crate) fn state(t: &Tree, id: usize) -> State {
    match &t.slots[id].kind {
        Kind::Sequence(s)
        | Kind::SequenceWithMemory(s)
        | Kind::Fallback(s)
        | Kind::AsyncSequence(s)
        | Kind::AsyncFallback(s) => *s,
        _ => State::default(),
    }
}

pub(crate) fn store(t: &mut Tree, id: usize, st: State) {
    if let Kind::Sequence(s)
    | Kind::SequenceWithMemory(s)
    | Kind::Fallback(s)
    | Kind::AsyncSequence(s)
    | Kind::AsyncFallback(s) = &mut t.slots[id].kind
    {
        *s = st;
    }
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, RuntimeError> {
    run(t, id, false)
}

/// Sequence and AsyncSequence: the async one yields (Running + a re-tick) after each child
/// that finished in the tick it started, when more remain.
pub(crate) fn run(t: &mut Tree, id: usize, asynch: bool) -> Result<Status, RuntimeError> {
    let mut st = state(t, id);
    if t.status_of(id) == Status::Idle {
        st.all_skipped = true;
    }
    t.set_status(id, Status::Running);
    let n = t.child_count(id);
    while st.current < n {
        let c = t.child(id, st.current);
        let prev = t.status_of(c);
        let cs = t.tick_node(c)?;
        st.all_skipped &= cs == Status::Skipped;
        match cs {
            Status::Running => {
                store(t, id, st);
                return Ok(Status::Running);
            }
            Status::Failure => {
                t.reset_children(id);
                store(t, id, State::default());
                return Ok(Status::Failure);
            }
            Status::Success => {
                st.current += 1;
                if asynch && prev == Status::Idle && st.current < n {
                    t.wake.raise();
                    store(t, id, st);
                    return Ok(Status::Running);
                }
            }
            Status::Skipped => st.current += 1,
            Status::Idle => return Err(t.error(c, "a child returned Idle")),
        }
    }
    t.reset_children(id);
    store(t, id, State::default());
    Ok(if st.all_skipped { Status::Skipped } else { Status::Success })
}

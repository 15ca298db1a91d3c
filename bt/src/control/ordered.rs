//! Sequence and Fallback are mirrors, and so are their Async variants: children in order
//! until one returns `stop` (Failure for a Sequence, Success for a Fallback), remembering the
//! place while a child runs. `stop` resets the node and is its result; when every child gave
//! the other result, so is the node's (Skipped when all were skipped). The async variants yield
//! (Running and an immediate re-tick) after each child that finished in the tick it started.

use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};

/// Place and skip bookkeeping shared by Sequence, SequenceWithMemory, Fallback and the Async variants.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct State {
    pub current: u32,
    pub all_skipped: bool,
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

pub(crate) fn run(t: &mut Tree, id: usize, stop: Status, asynch: bool) -> Result<Status, Fault> {
    let go_on = if stop == Status::Failure { Status::Success } else { Status::Failure };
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
            Status::Skipped => st.current += 1,
            Status::Idle => return Err(t.error(c, "a child returned Idle")),
            s if s == stop => {
                t.reset_children(id);
                store(t, id, State::default());
                return Ok(stop);
            }
            _ => {
                st.current += 1;
                if asynch && prev == Status::Idle && st.current < n {
                    t.wake.raise();
                    store(t, id, st);
                    return Ok(Status::Running);
                }
            }
        }
    }
    t.reset_children(id);
    store(t, id, State::default());
    Ok(if st.all_skipped { Status::Skipped } else { go_on })
}

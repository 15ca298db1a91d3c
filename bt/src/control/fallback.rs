//! Fallback: ticks children in order until one succeeds. Remembers its place while a child
//! runs; success resets it; failure of all children resets it.

use super::sequence::{State, state, store};
use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{RuntimeError, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "Fallback",
        Category::Control,
        "Ticks children in order; succeeds at the first success, fails when all fail.",
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, RuntimeError> {
    run(t, id, false)
}

/// Fallback and AsyncFallback: the async one yields after each child that failed in the
/// tick it started, when more remain.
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
            Status::Success => {
                t.reset_children(id);
                store(t, id, State::default());
                return Ok(Status::Success);
            }
            Status::Failure => {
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
    Ok(if st.all_skipped { Status::Skipped } else { Status::Failure })
}

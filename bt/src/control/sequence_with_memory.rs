//! SequenceWithMemory: a Sequence that, after a failure, resumes at the failed child
//! instead of starting over. Like BT.CPP 4 trees built by its factory, when a child that
//! started this tick succeeds and more remain, it returns Running and asks for an immediate
//! re-tick, so that a long sequence never blocks a tick.

use super::ordered::{State, state, store};
use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "SequenceWithMemory",
        Category::Control,
        "A Sequence that resumes at the child that failed, instead of starting over.",
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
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
                // Keep the place; halt what follows it.
                for i in st.current..n {
                    let c = t.child(id, i);
                    t.halt_node(c);
                }
                store(t, id, st);
                return Ok(Status::Failure);
            }
            Status::Success => {
                st.current += 1;
                if prev == Status::Idle && st.current < n {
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

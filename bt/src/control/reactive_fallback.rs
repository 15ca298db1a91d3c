//! ReactiveFallback: re-ticks every child from the first on each tick, so an earlier child
//! that starts to succeed halts the one that was running.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{RuntimeError, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "ReactiveFallback",
        Category::Control,
        "Ticks all children from the first on every tick; a success halts the running child.",
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, RuntimeError> {
    let mut all_skipped = true;
    t.set_status(id, Status::Running);
    for i in 0..t.child_count(id) {
        let c = t.child(id, i);
        let cs = t.tick_node(c)?;
        all_skipped &= cs == Status::Skipped;
        match cs {
            Status::Running => {
                t.halt_other_children(id, i);
                return Ok(Status::Running);
            }
            Status::Success => {
                t.reset_children(id);
                return Ok(Status::Success);
            }
            Status::Failure => {}
            Status::Skipped => t.halt_node(c),
            Status::Idle => return Err(t.error(c, "a child returned Idle")),
        }
    }
    t.reset_children(id);
    Ok(if all_skipped { Status::Skipped } else { Status::Failure })
}

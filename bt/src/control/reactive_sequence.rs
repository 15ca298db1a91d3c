//! ReactiveSequence: re-ticks every child from the first on each tick, so a condition that
//! stops holding halts the child that runs after it.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{RuntimeError, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "ReactiveSequence",
        Category::Control,
        "Ticks all children from the first on every tick; a failure halts the running child.",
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
            Status::Failure => {
                t.reset_children(id);
                return Ok(Status::Failure);
            }
            Status::Success => {}
            Status::Skipped => t.halt_node(c),
            Status::Idle => return Err(t.error(c, "a child returned Idle")),
        }
    }
    t.reset_children(id);
    Ok(if all_skipped { Status::Skipped } else { Status::Success })
}

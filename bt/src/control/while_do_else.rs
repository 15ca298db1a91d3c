//! WhileDoElse: the reactive IfThenElse. The condition is ticked every tick; while it
//! succeeds the second child runs, while it fails the third (if any); a change of branch
//! halts the other one.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "WhileDoElse",
        Category::Control,
        "Re-checks the first child every tick; runs the second while it succeeds, else the third.",
    )
    .children(2, 3)
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let n = t.child_count(id);
    t.set_status(id, Status::Running);
    let cond = t.child(id, 0);
    let s = match t.tick_node(cond)? {
        Status::Running => return Ok(Status::Running),
        Status::Success => {
            if n == 3 {
                let other = t.child(id, 2);
                t.halt_node(other);
            }
            let c = t.child(id, 1);
            t.tick_node(c)?
        }
        Status::Failure if n == 3 => {
            let other = t.child(id, 1);
            t.halt_node(other);
            let c = t.child(id, 2);
            t.tick_node(c)?
        }
        Status::Failure => Status::Failure,
        other => other,
    };
    if s != Status::Running {
        t.reset_children(id);
    }
    Ok(s)
}

//! IfThenElse: ticks the first child (the condition) until it finishes; then the second on
//! success or the third (if any) on failure, until that one finishes. Not reactive: the
//! condition is not re-checked while a branch runs (WhileDoElse is).

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("IfThenElse", Category::Control, "If the first child succeeds, run the second, else the third.")
        .children(2, 3)
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let mut branch = match t.slots[id].kind {
        Kind::IfThenElse(b) => b,
        _ => return Err(t.error(id, "not an IfThenElse")),
    };
    let n = t.child_count(id);
    t.set_status(id, Status::Running);
    if branch == 0 {
        let c = t.child(id, 0);
        match t.tick_node(c)? {
            Status::Running => return Ok(Status::Running),
            Status::Success => branch = 1,
            Status::Failure if n == 3 => branch = 2,
            Status::Failure => {
                t.reset_children(id);
                return Ok(Status::Failure);
            }
            other => {
                t.reset_children(id);
                return Ok(other);
            }
        }
    }
    let c = t.child(id, branch);
    let s = t.tick_node(c)?;
    if s == Status::Running {
        t.slots[id].kind = Kind::IfThenElse(branch);
        return Ok(s);
    }
    t.reset_children(id);
    t.slots[id].kind = Kind::IfThenElse(0);
    Ok(s)
}

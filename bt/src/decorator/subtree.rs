//! SubTree: runs another tree of the file (or an included one) in its own blackboard scope,
//! with its declared inputs and outputs remapped to the caller's keys.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "SubTree",
        Category::Decorator,
        "Runs the tree named by `tree`; its declared ports are given like any node's ports, or passed by name with `autoremap: true`.",
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    let s = t.tick_node(c)?;
    if s.is_completed() {
        t.halt_node(c);
    }
    Ok(s)
}

//! Inverter: Success becomes Failure and Failure Success; Running and Skipped pass through.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("Inverter", Category::Decorator, "Swaps its child's Success and Failure.")
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    Ok(match t.tick_node(c)? {
        Status::Success => {
            t.halt_node(c);
            Status::Failure
        }
        Status::Failure => {
            t.halt_node(c);
            Status::Success
        }
        other => other,
    })
}

//! ForceSuccess and ForceFailure: a finished child's result becomes Success (Failure);
//! Running and Skipped pass through.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info_success() -> NodeTypeInfo {
    NodeTypeInfo::new("ForceSuccess", Category::Decorator, "Succeeds whenever its child finishes.")
}

pub(crate) fn info_failure() -> NodeTypeInfo {
    NodeTypeInfo::new("ForceFailure", Category::Decorator, "Fails whenever its child finishes.")
}

pub(crate) fn tick(t: &mut Tree, id: usize, forced: Status) -> Result<Status, Fault> {
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    let s = t.tick_node(c)?;
    if s.is_completed() {
        t.halt_node(c);
        return Ok(forced);
    }
    Ok(s)
}

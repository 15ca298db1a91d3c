//! KeepRunningUntilFailure: returns Running while its child succeeds (restarting it), and
//! Failure when it fails.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "KeepRunningUntilFailure",
        Category::Decorator,
        "Keeps ticking its child while it succeeds; fails when it fails.",
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    Ok(match t.tick_node(c)? {
        Status::Failure => {
            t.halt_node(c);
            Status::Failure
        }
        Status::Success => {
            t.halt_node(c);
            Status::Running
        }
        other => other,
    })
}

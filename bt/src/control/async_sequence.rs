//! AsyncSequence: a Sequence that returns Running (asking for an immediate re-tick) after
//! each child that finished in the tick it started, so a long sequence never blocks a tick.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("AsyncSequence", Category::Control, "A Sequence that yields between children.")
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    super::ordered::run(t, id, Status::Failure, true)
}

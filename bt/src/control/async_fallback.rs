//! AsyncFallback: a Fallback that yields (Running and an immediate re-tick) after each child
//! that failed in the tick it started.

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("AsyncFallback", Category::Control, "A Fallback that yields between children.")
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    super::ordered::run(t, id, Status::Success, true)
}

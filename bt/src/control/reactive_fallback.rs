//! ReactiveFallback: re-ticks every child from the first on each tick, so an earlier child
//! that starts to succeed halts the one that was running. See [`super::reactive`].

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "ReactiveFallback",
        Category::Control,
        "Ticks all children from the first on every tick; a success halts the running child.",
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    super::reactive::run(t, id, Status::Success)
}

//! ReactiveSequence: re-ticks every child from the first on each tick, so a condition that
//! stops holding halts the child that runs after it. See [`super::reactive`].

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "ReactiveSequence",
        Category::Control,
        "Ticks all children from the first on every tick; a failure halts the running child.",
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    super::reactive::run(t, id, Status::Failure)
}

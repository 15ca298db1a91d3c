//! Sequence: ticks children in order until one fails. Remembers its place while a child
//! runs, so a finished child is not ticked again (use ReactiveSequence for that). A failure
//! resets it; success of all children resets it. See [`super::ordered`].

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "Sequence",
        Category::Control,
        "Ticks children in order; fails at the first failure, succeeds when all succeed.",
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    super::ordered::run(t, id, Status::Failure, false)
}

//! Fallback: ticks children in order until one succeeds. Remembers its place while a child
//! runs; success resets it; failure of all children resets it. See [`super::ordered`].

use crate::registry::{Category, NodeTypeInfo};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "Fallback",
        Category::Control,
        "Ticks children in order; succeeds at the first success, fails when all fail.",
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    super::ordered::run(t, id, Status::Success, false)
}

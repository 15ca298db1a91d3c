//! RetryUntilSuccessful (alias Retry): ticks its child again after each failure, up to
//! `num_attempts` times (-1: forever); see [`super::looping`].

use crate::registry::{Category, NodeTypeInfo, input};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "RetryUntilSuccessful",
        Category::Decorator,
        "Retries its child after a failure, up to num_attempts times.",
    )
    .aliases(&["Retry"])
    .port(input::<i64>("num_attempts", "Attempts before failing; -1 retries forever."))
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    super::looping::run(t, id, Status::Failure)
}

//! Repeat: ticks its child again after each success, `num_cycles` times (-1: forever); a
//! failure stops it; see [`super::looping`].

use crate::registry::{Category, NodeTypeInfo, input};
use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("Repeat", Category::Decorator, "Repeats its child num_cycles times while it succeeds.")
        .port(input::<i64>("num_cycles", "Repetitions; -1 repeats forever."))
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    super::looping::run(t, id, Status::Success)
}

use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn yields_between_children_that_fail_at_once() {
    let mut h = harness(&one("AsyncFallback:\n  - AlwaysFailure\n  - AlwaysFailure\n  - AlwaysSuccess"));
    assert_eq!(h.tick(), Running);
    assert!(h.tree.wake_requested());
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
}

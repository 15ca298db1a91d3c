use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn always_success_and_always_failure() {
    let mut h = harness(&one("AlwaysSuccess"));
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tick(), Success);
    let mut h = harness(&one("AlwaysFailure"));
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("AlwaysFailure[0]"), 1);
}

use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn an_earlier_child_that_succeeds_halts_the_running_one() {
    let mut h = harness(&one(
        "ReactiveFallback:\n  - TestCondition: {results: [failure, failure, success]}\n  - TestAction: {results: [running]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.halts("ReactiveFallback[0]/TestAction[1]"), 1);
    assert_eq!(h.ticks("ReactiveFallback[0]/TestCondition[0]"), 3);
}

#[test]
fn fails_when_all_fail() {
    let mut h = harness(&one("ReactiveFallback:\n  - AlwaysFailure\n  - AlwaysFailure"));
    assert_eq!(h.tick(), Failure);
}

use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn yields_with_a_wake_up_after_a_child_that_started_this_tick() {
    let mut h = harness(&one("SequenceWithMemory:\n  - AlwaysSuccess\n  - AlwaysSuccess\n  - AlwaysSuccess"));
    assert_eq!(h.tick(), Running);
    assert!(h.tree.wake_requested());
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("SequenceWithMemory[0]/AlwaysSuccess[0]"), 1);
}

#[test]
fn after_a_failure_it_resumes_at_the_failed_child() {
    // BT.CPP gtest_sequence "SequenceWithMemory": finished children are not re-run.
    let mut h =
        harness(&one("SequenceWithMemory:\n  - AlwaysSuccess\n  - TestAction: {results: [running, failure, success]}"));
    assert_eq!(h.tick(), Running); // child 0 succeeded (yield)
    assert_eq!(h.tick(), Running); // child 1 running
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.tick(), Success); // resumes at child 1
    assert_eq!(h.ticks("SequenceWithMemory[0]/AlwaysSuccess[0]"), 1);
}

#[test]
fn a_running_child_is_not_interrupted_by_its_siblings() {
    let mut h = harness(&one(
        "SequenceWithMemory:\n  - TestCondition: {results: [success, failure]}\n  - TestAction: {results: [running, running, success]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("SequenceWithMemory[0]/TestCondition[0]"), 1);
}

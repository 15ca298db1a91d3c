use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn retry_yields_after_each_immediate_failure() {
    // BT.CPP 4 trees from the factory: a failed child that started this tick makes Retry
    // return Running with a wake-up, so the loop never blocks a tick.
    let mut h = harness(&one(
        "RetryUntilSuccessful:\n  num_attempts: 3\n  child:\n    TestAction: {results: [failure, failure, success]}",
    ));
    assert_eq!(h.tick(), Running);
    assert!(h.tree.wake_requested());
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("RetryUntilSuccessful[0]/TestAction[0]"), 3);
}

#[test]
fn retry_fails_after_its_attempts() {
    let mut h = harness(&one("Retry:\n  num_attempts: 2\n  child: AlwaysFailure"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("Retry[0]/AlwaysFailure[0]"), 2);
    // A new run has all its attempts again.
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
}

#[test]
fn retry_forever_and_retry_of_a_running_child() {
    let mut h = harness(&one("Retry:\n  num_attempts: -1\n  child: AlwaysFailure"));
    for _ in 0..50 {
        assert_eq!(h.tick(), Running);
    }
    // A child that was already running when it failed: Retry re-ticks it in the same tick.
    let mut h =
        harness(&one("Retry:\n  num_attempts: 3\n  child:\n    TestAction: {results: [running, failure, success]}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Retry[0]/TestAction[0]"), 3);
}

#[test]
fn halting_a_retry_restarts_its_count_and_the_child_list() {
    let mut h = harness(&one("Retry:\n  num_attempts: 2\n  child:\n    TestAction: {results: [running, failure]}"));
    assert_eq!(h.tick(), Running);
    h.tree.halt_tree();
    assert_eq!(h.halts("Retry[0]/TestAction[0]"), 1);
    assert_eq!(h.status("Retry[0]"), Idle);
    // The halted TestAction starts its list again: running, then failure; the failed child
    // was running (not started this tick), so Retry re-ticks it at once, and it fails again.
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("Retry[0]/TestAction[0]"), 4);
}

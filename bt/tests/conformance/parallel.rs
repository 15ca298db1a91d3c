use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn thresholds_are_checked_after_each_child_even_mid_loop() {
    // BT.CPP ParallelNode: decided as soon as success_count is reached; the rest is halted
    // (here: never ticked).
    let mut h = harness(&one(
        "Parallel:\n  success_count: 1\n  children:\n    - TestAction: {results: [success]}\n    - TestAction: {results: [running]}",
    ));
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Parallel[0]/TestAction[1]"), 0);
}

#[test]
fn finished_children_are_not_ticked_again() {
    let mut h = harness(&one(
        "Parallel:\n  - TestAction: {results: [success]}\n  - TestAction: {results: [running, running, success]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.ticks("Parallel[0]/TestAction[0]"), 1);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Parallel[0]/TestAction[0]"), 1);
    assert_eq!(h.status("Parallel[0]/TestAction[1]"), Idle);
}

#[test]
fn a_failure_at_the_threshold_halts_the_rest() {
    let mut h = harness(&one(
        "Parallel:\n  - TestAction: {results: [running, failure]}\n  - TestAction: {results: [running]}\n  - TestAction: {results: [running]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
    // Decided at the first child: the others are halted without being ticked again.
    assert_eq!(h.ticks("Parallel[0]/TestAction[1]"), 1);
    assert_eq!(h.halts("Parallel[0]/TestAction[1]"), 1);
    assert_eq!(h.halts("Parallel[0]/TestAction[2]"), 1);
}

#[test]
fn negative_thresholds_count_from_the_end() {
    // success_count -2 of 3 children: 2 successes are enough.
    let mut h = harness(&one(
        "Parallel:\n  success_count: -2\n  failure_count: -1\n  children:\n    - AlwaysSuccess\n    - AlwaysFailure\n    - AlwaysSuccess",
    ));
    assert_eq!(h.tick(), Success);
    // failure_count -1 = all three must fail.
    let mut h = harness(&one(
        "Parallel:\n  success_count: 3\n  failure_count: -1\n  children:\n    - AlwaysFailure\n    - TestAction: {results: [running]}\n    - AlwaysFailure",
    ));
    // 3 successes became impossible after the first failure.
    assert_eq!(h.tick(), Failure);
}

#[test]
fn an_impossible_threshold_is_an_error() {
    let yaml = one("Parallel:\n  success_count: 3\n  children:\n    - AlwaysSuccess");
    let mut h = harness(&yaml);
    assert!(h.tree.tick_once().is_err());
}

#[test]
fn a_new_run_starts_fresh() {
    let mut h =
        harness(&one("Parallel:\n  - TestAction: {results: [success]}\n  - TestAction: {results: [running, success]}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    // A new run ticks child 0 again (its script repeats success; child 1's is now success).
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Parallel[0]/TestAction[0]"), 2);
}

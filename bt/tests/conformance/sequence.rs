use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn all_children_succeed_in_one_tick_then_reset_to_idle() {
    let mut h = harness(&one("Sequence:\n  - AlwaysSuccess\n  - AlwaysSuccess"));
    assert_eq!(h.tick(), Success);
    assert_eq!(h.status("Sequence[0]/AlwaysSuccess[0]"), Idle);
    assert_eq!(h.ticks("Sequence[0]/AlwaysSuccess[1]"), 1);
}

#[test]
fn a_finished_condition_is_not_reticked_while_a_later_child_runs() {
    // BT.CPP gtest_sequence "ConditionTrue": the Sequence remembers its place.
    let mut h = harness(&one(
        "Sequence:\n  - TestCondition: {results: [success]}\n  - TestAction: {results: [running, running, success]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.ticks("Sequence[0]/TestCondition[0]"), 1);
    assert_eq!(h.status("Sequence[0]/TestCondition[0]"), Success);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Sequence[0]/TestCondition[0]"), 1);
    assert_eq!(h.ticks("Sequence[0]/TestAction[1]"), 3);
}

#[test]
fn a_failure_stops_resets_and_the_next_run_starts_over() {
    let mut h = harness(&one("Sequence:\n  - AlwaysSuccess\n  - TestAction: {results: [failure]}\n  - AlwaysSuccess"));
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("Sequence[0]/AlwaysSuccess[2]"), 0);
    assert_eq!(h.status("Sequence[0]/TestAction[1]"), Idle);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("Sequence[0]/AlwaysSuccess[0]"), 2);
}

#[test]
fn skipped_children_are_passed_and_all_skipped_is_skipped() {
    let mut h = harness(&one("Sequence:\n  - TestCondition: {results: [skipped]}\n  - AlwaysSuccess"));
    assert_eq!(h.tick(), Success);
    let mut h =
        harness(&one("Sequence:\n  - TestCondition: {results: [skipped]}\n  - TestAction: {results: [skipped]}"));
    assert_eq!(h.tick(), Skipped);
}

#[test]
fn no_wake_up_between_children() {
    // A plain Sequence is not the Async variant: it runs on in the same tick.
    let mut h = harness(&one("Sequence:\n  - TestAction: {results: [success]}\n  - TestAction: {results: [running]}"));
    assert_eq!(h.tick(), Running);
    assert!(!h.tree.wake_requested());
    assert_eq!(h.ticks("Sequence[0]/TestAction[1]"), 1);
}

use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn reticks_the_condition_and_halts_the_running_child_when_it_fails() {
    // BT.CPP gtest_reactive: the condition is evaluated every tick.
    let mut h = harness(&one(
        "ReactiveSequence:\n  - TestCondition: {results: [success, success, failure]}\n  - TestAction: {results: [running]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.ticks("ReactiveSequence[0]/TestCondition[0]"), 2);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.halts("ReactiveSequence[0]/TestAction[1]"), 1);
    assert_eq!(h.status("ReactiveSequence[0]/TestAction[1]"), Idle);
    assert_eq!(h.ticks("ReactiveSequence[0]/TestAction[1]"), 2);
}

#[test]
fn earlier_children_are_reset_to_idle_while_a_later_one_runs() {
    let mut h = harness(&one("ReactiveSequence:\n  - AlwaysSuccess\n  - TestAction: {results: [running, success]}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.status("ReactiveSequence[0]/AlwaysSuccess[0]"), Idle);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("ReactiveSequence[0]/AlwaysSuccess[0]"), 2);
}

#[test]
fn a_running_child_moving_earlier_halts_the_later_one() {
    let mut h = harness(&one(
        "ReactiveSequence:\n  - TestAction: {results: [success, running]}\n  - TestAction: {results: [running]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.halts("ReactiveSequence[0]/TestAction[1]"), 1);
}

use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn first_success_wins_and_later_children_are_not_ticked() {
    let mut h = harness(&one("Fallback:\n  - AlwaysFailure\n  - AlwaysSuccess\n  - AlwaysSuccess"));
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Fallback[0]/AlwaysSuccess[2]"), 0);
    assert_eq!(h.status("Fallback[0]/AlwaysFailure[0]"), Idle);
}

#[test]
fn remembers_its_place_while_a_child_runs() {
    let mut h = harness(&one(
        "Fallback:\n  - TestCondition: {results: [failure]}\n  - TestAction: {results: [running, failure]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("Fallback[0]/TestCondition[0]"), 1);
}

#[test]
fn all_skipped_is_skipped() {
    let mut h = harness(&one("Fallback:\n  - TestCondition: {results: [skipped]}"));
    assert_eq!(h.tick(), Skipped);
}

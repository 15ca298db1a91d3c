use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn under_a_sequence_ticked_five_times_its_child_runs_once() {
    let mut h =
        harness(&one("Sequence:\n  - RunOnce:\n      child: {TestAction: {results: [success]}}\n  - AlwaysSuccess"));
    for _ in 0..5 {
        assert_eq!(h.tick(), Success);
    }
    assert_eq!(h.ticks("Sequence[0]/RunOnce[0]/TestAction[0]"), 1);
    assert_eq!(h.ticks("Sequence[0]/AlwaysSuccess[1]"), 5);
}

#[test]
fn then_skip_false_repeats_the_result() {
    let mut h = harness(&one("RunOnce:\n  then_skip: false\n  child: AlwaysFailure"));
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("RunOnce[0]/AlwaysFailure[0]"), 1);
    let mut h = harness(&one("RunOnce:\n  child: AlwaysFailure"));
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.tick(), Skipped);
}

#[test]
fn a_running_child_is_ticked_until_it_finishes() {
    let mut h = harness(&one("RunOnce:\n  child: {TestAction: {results: [running, success]}}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tick(), Skipped);
}

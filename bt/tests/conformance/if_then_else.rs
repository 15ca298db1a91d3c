use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn runs_then_or_else_and_does_not_recheck_while_a_branch_runs() {
    let mut h = harness(&one(
        "IfThenElse:\n  - TestCondition: {results: [success, failure]}\n  - TestAction: {results: [running, success]}\n  - AlwaysFailure",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("IfThenElse[0]/TestCondition[0]"), 1);
    assert_eq!(h.tick(), Failure); // condition now fails: else branch
    assert_eq!(h.ticks("IfThenElse[0]/AlwaysFailure[2]"), 1);
}

#[test]
fn without_else_a_false_condition_fails() {
    let mut h = harness(&one("IfThenElse:\n  - AlwaysFailure\n  - AlwaysSuccess"));
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("IfThenElse[0]/AlwaysSuccess[1]"), 0);
}

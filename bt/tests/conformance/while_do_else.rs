use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn rechecks_the_condition_every_tick_and_halts_the_other_branch() {
    let mut h = harness(&one(
        "WhileDoElse:\n  - TestCondition: {results: [success, success, failure]}\n  - TestAction: {results: [running]}\n  - TestAction: {results: [running, success]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.ticks("WhileDoElse[0]/TestCondition[0]"), 2);
    assert_eq!(h.tick(), Running); // condition failed: do-branch halted, else runs
    assert_eq!(h.halts("WhileDoElse[0]/TestAction[1]"), 1);
    assert_eq!(h.tick(), Success);
}

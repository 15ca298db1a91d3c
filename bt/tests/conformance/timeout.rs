use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn timeout_halts_its_child_and_fails() {
    let mut h = harness(&one("Timeout:\n  seconds: 1.0\n  child: {TestAction: {results: [running]}}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tree.next_deadline(), Some(1.0));
    h.advance(0.5);
    assert_eq!(h.tick(), Running);
    h.advance(0.6);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.halts("Timeout[0]/TestAction[0]"), 1);
    assert_eq!(h.ticks("Timeout[0]/TestAction[0]"), 2);
    // A new run has a new deadline.
    assert_eq!(h.tick(), Running);
}

#[test]
fn timeout_passes_a_result_in_time() {
    let mut h = harness(&one("Timeout:\n  seconds: 1.0\n  child: {TestAction: {results: [running, success]}}"));
    assert_eq!(h.tick(), Running);
    h.advance(0.9);
    assert_eq!(h.tick(), Success);
}

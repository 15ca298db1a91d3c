use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn waits_for_all_children_then_counts_failures() {
    let mut h = harness(&one(
        "ParallelAll:\n  - TestAction: {results: [failure]}\n  - TestAction: {results: [running, success]}",
    ));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.ticks("ParallelAll[0]/TestAction[0]"), 1);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("ParallelAll[0]/TestAction[0]"), 1);
}

#[test]
fn max_failures_tolerates_fewer() {
    let mut h = harness(&one(
        "ParallelAll:\n  max_failures: 2\n  children:\n    - AlwaysFailure\n    - AlwaysSuccess\n    - AlwaysSuccess",
    ));
    assert_eq!(h.tick(), Success);
    let mut h =
        harness(&one("ParallelAll:\n  max_failures: -1\n  children:\n    - AlwaysFailure\n    - AlwaysFailure"));
    assert_eq!(h.tick(), Failure);
}

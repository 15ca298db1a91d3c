use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn yields_between_children_that_finish_at_once() {
    let mut h =
        harness(&one("AsyncSequence:\n  - AlwaysSuccess\n  - AlwaysSuccess\n  - TestAction: {results: [failure]}"));
    assert_eq!(h.tick(), Running);
    assert!(h.tree.wake_requested());
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("AsyncSequence[0]/AlwaysSuccess[0]"), 1);
    // A failure starts the next run over.
    assert_eq!(h.tick(), Running);
    assert_eq!(h.ticks("AsyncSequence[0]/AlwaysSuccess[0]"), 2);
}

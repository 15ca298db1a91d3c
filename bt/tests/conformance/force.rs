use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn force_success_and_failure() {
    let mut h = harness(&one("ForceSuccess:\n  - TestAction: {results: [running, failure]}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    let mut h = harness(&one("ForceFailure:\n  - AlwaysSuccess"));
    assert_eq!(h.tick(), Failure);
}

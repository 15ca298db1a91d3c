use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn keep_running_until_failure() {
    let mut h =
        harness(&one("KeepRunningUntilFailure:\n  - TestAction: {results: [success, running, success, failure]}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
}

use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn repeat_counts_successes_and_stops_at_a_failure() {
    let mut h = harness(&one("Repeat:\n  num_cycles: 3\n  child: AlwaysSuccess"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Repeat[0]/AlwaysSuccess[0]"), 3);
    let mut h = harness(&one("Repeat:\n  num_cycles: 5\n  child:\n    TestAction: {results: [success, failure]}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
}

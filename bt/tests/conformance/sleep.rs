use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn sleep_runs_for_its_time() {
    let mut h = harness(&one("Sleep: {seconds: 0.3}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tree.next_deadline(), Some(0.3));
    h.advance(0.2);
    assert_eq!(h.tick(), Running);
    h.advance(0.1);
    assert_eq!(h.tick(), Success);
}

#[test]
fn durations_may_come_from_the_blackboard() {
    let yaml = "trees:\n  T:\n    inputs: {wait: float}\n    root:\n      Sleep: {seconds: $wait}\n";
    let mut h = harness(yaml);
    h.tree.set("wait", cairn_bt::Value::Float(0.5));
    assert_eq!(h.tick(), Running);
    h.advance(0.5);
    assert_eq!(h.tick(), Success);
}

//! Timeout, Delay and Sleep, on the tree's clock (seconds).

use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn timeout_halts_its_child_and_fails() {
    let mut h = harness(&one(
        "Timeout:\n  seconds: 1.0\n  child: {TestAction: {results: [running]}}",
    ));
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
    let mut h = harness(&one(
        "Timeout:\n  seconds: 1.0\n  child: {TestAction: {results: [running, success]}}",
    ));
    assert_eq!(h.tick(), Running);
    h.advance(0.9);
    assert_eq!(h.tick(), Success);
}

#[test]
fn delay_waits_then_runs_its_child() {
    let mut h = harness(&one("Delay:\n  seconds: 1.0\n  child: AlwaysSuccess"));
    assert_eq!(h.tick(), Running);
    h.advance(0.5);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.ticks("Delay[0]/AlwaysSuccess[0]"), 0);
    h.advance(0.5);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Delay[0]/AlwaysSuccess[0]"), 1);
}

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
    let yaml =
        "trees:\n  T:\n    inputs: {wait: float}\n    root:\n      Sleep: {seconds: $wait}\n";
    let mut h = harness(yaml);
    h.tree.set("wait", cairn_bt::Value::Float(0.5));
    assert_eq!(h.tick(), Running);
    h.advance(0.5);
    assert_eq!(h.tick(), Success);
}

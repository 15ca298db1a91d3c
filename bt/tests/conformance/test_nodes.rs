use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn test_action_repeats_its_last_status_and_a_halt_restarts_it() {
    let mut h = harness(&one("TestAction: {results: [running, failure]}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.tick(), Failure);
    let mut h = harness(&one("TestAction: {results: [running, running, success]}"));
    assert_eq!(h.tick(), Running);
    h.tree.halt_tree();
    assert_eq!(h.halts("TestAction[0]"), 1);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
}

#[test]
fn test_condition_follows_its_script() {
    let mut h = harness(&one("TestCondition: {results: [success, failure]}"));
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.ticks("TestCondition[0]"), 3);
}

#[test]
fn named_nodes_use_their_name_in_paths() {
    let mut h =
        harness(&one("Sequence:\n  name: main\n  children:\n    - AlwaysSuccess: {name: first}\n    - AlwaysSuccess"));
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("main/first"), 1);
    assert_eq!(h.ticks("main/AlwaysSuccess[1]"), 1);
}

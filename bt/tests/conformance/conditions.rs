//! Condition attributes on any node and the Skipped status, by BT.CPP 4's rules.

use crate::{harness, one};
use cairn_bt::{Status::*, Value};

fn with_flag(root: &str) -> String {
    format!(
        "trees:\n  T:\n    inputs: {{flag: bool}}\n    outputs: {{log: string}}\n    root:\n{}",
        root.lines().map(|l| format!("      {l}\n")).collect::<String>()
    )
}

#[test]
fn skip_success_and_failure_if_are_checked_when_the_node_starts() {
    let mut h = harness(&with_flag(
        "Sequence:\n  - TestAction: {results: [running, success], skip_if: flag}\n  - AlwaysSuccess",
    ));
    h.tree.set("flag", Value::Bool(true));
    assert_eq!(h.tick(), Success); // skipped child, the sequence goes on
    assert_eq!(h.status("Sequence[0]/TestAction[0]"), Idle);
    h.tree.set("flag", Value::Bool(false));
    assert_eq!(h.tick(), Running);
    h.tree.set("flag", Value::Bool(true)); // not re-checked while running
    assert_eq!(h.tick(), Success);
    let mut h = harness(&with_flag("Inverter: [{AlwaysSuccess: {failure_if: flag, success_if: '!flag'}}]"));
    h.tree.set("flag", Value::Bool(true));
    assert_eq!(h.tick(), Success); // failure_if → Failure, inverted
    h.tree.set("flag", Value::Bool(false));
    assert_eq!(h.tick(), Failure);
}

#[test]
fn while_halts_a_running_node_which_returns_skipped() {
    let mut h = harness(&with_flag("Fallback:\n  - TestAction: {results: [running], while: flag}\n  - AlwaysSuccess"));
    h.tree.set("flag", Value::Bool(true));
    assert_eq!(h.tick(), Running);
    h.tree.set("flag", Value::Bool(false));
    assert_eq!(h.tick(), Success); // skipped, the fallback tries the next child
    assert_eq!(h.halts("Fallback[0]/TestAction[0]"), 1);
}

#[test]
fn post_scripts_run_on_their_outcome() {
    let tree = "Sequence:\n  - Script: {code: \"log := ''\"}\n  - Fallback:\n    - AlwaysFailure: {on_failure: \"log := log .. 'F'\", post: \"log := log .. 'P'\"}\n    - AlwaysSuccess: {on_success: \"log := log .. 'S'\", on_failure: \"log := log .. 'x'\"}";
    let mut h = harness(&with_flag(tree));
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tree.get("log"), Some(&Value::str("FPS")));
}

#[test]
fn on_halted_runs_when_a_running_node_is_halted() {
    let tree = "ReactiveSequence:\n  - ScriptCondition: {code: flag}\n  - TestAction: {results: [running], on_halted: \"log := 'halted'\"}";
    let mut h = harness(&with_flag(tree));
    h.tree.set("flag", Value::Bool(true));
    assert_eq!(h.tick(), Running);
    h.tree.set("flag", Value::Bool(false));
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.tree.get("log"), Some(&Value::str("halted")));
}

#[test]
fn skipped_counts_by_the_controls_rules() {
    // Parallel with success_count -1: skipped children count as succeeded.
    let mut h = harness(&one("Parallel:\n  - AlwaysSuccess: {skip_if: 'true'}\n  - AlwaysSuccess"));
    assert_eq!(h.tick(), Success);
    // Every child skipped: the control is skipped.
    let mut h = harness(&one("Sequence:\n  - AlwaysSuccess: {skip_if: 'true'}\n  - AlwaysFailure: {skip_if: 'true'}"));
    assert_eq!(h.tick(), Skipped);
    let mut h = harness(&one("Fallback:\n  - AlwaysFailure: {skip_if: 'true'}\n  - AlwaysFailure"));
    assert_eq!(h.tick(), Failure);
}

#[test]
fn condition_scripts_are_checked_at_load() {
    let e = cairn_bt::TreeFile::parse(&one("AlwaysSuccess: {skip_if: 'a &'}"), "c.yaml", &cairn_bt::Registry::new())
        .unwrap_err();
    assert!(e.to_string().contains("`skip_if`: `&` is not an operator (use `&&`)"), "{e}");
    let e = cairn_bt::TreeFile::parse(&one("AlwaysSuccess: {skip_if: nobody}"), "c.yaml", &cairn_bt::Registry::new())
        .unwrap_err();
    assert!(e.to_string().contains("`$nobody` is read here but nothing provides it"), "{e}");
}

use crate::harness;
use cairn_bt::{Status::*, Value};

#[test]
fn checks_when_the_child_starts_only() {
    let yaml = "trees:\n  T:\n    inputs: {ready: bool}\n    root:\n      Precondition:\n        if: ready\n        else: skipped\n        child: {TestAction: {results: [running, success]}}\n";
    let mut h = harness(yaml);
    h.tree.set("ready", Value::Bool(false));
    assert_eq!(h.tick(), Skipped);
    assert_eq!(h.ticks("Precondition[0]/TestAction[0]"), 0);
    h.tree.set("ready", Value::Bool(true));
    assert_eq!(h.tick(), Running);
    h.tree.set("ready", Value::Bool(false)); // not re-checked while running
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tick(), Skipped);
}

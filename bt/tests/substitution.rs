//! Substitution rules: replace nodes by path pattern so that a skill or subtree is tested alone.

use crate::one;
use cairn_bt::{ManualClock, Registry, Status, Substitutions, TreeFile};
use std::sync::Arc;

fn build(yaml: &str, subst: &Substitutions) -> cairn_bt::Tree {
    let reg = Registry::new();
    let f = TreeFile::parse(yaml, "s.yaml", &reg).unwrap();
    f.build_with(&reg, None, Arc::new(ManualClock::at(0.0)), subst).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_pattern_replaces_matching_nodes_and_keeps_their_paths() {
    let yaml = one(
        "Sequence:\n  name: main\n  children:\n    - AlwaysFailure: {name: plan}\n    - Fallback:\n        - AlwaysFailure\n        - AlwaysFailure",
    );
    let mut s = Substitutions::default();
    s.add("main/plan", "{TestAction: {results: [running, success]}}", &Registry::new()).unwrap();
    s.add("**/AlwaysFailure[1]", "AlwaysSuccess", &Registry::new()).unwrap();
    let mut t = build(&yaml, &s);
    assert_eq!(t.tick_once().unwrap(), Status::Running);
    assert_eq!(t.node("main/plan").unwrap().type_name, "TestAction");
    assert_eq!(t.tick_once().unwrap(), Status::Success);
    assert_eq!(t.node("main/Fallback[1]/AlwaysFailure[1]").unwrap().type_name, "AlwaysSuccess");
    // Without rules the same tree fails.
    let mut t = build(&yaml, &Substitutions::default());
    assert_eq!(t.tick_once().unwrap(), Status::Failure);
}

#[test]
fn substitution_files_are_checked_like_trees() {
    let reg = Registry::new();
    let s = Substitutions::parse(
        "\"**/Plan\": {TestAction: {results: [sucess]}}\n\"a//b\": AlwaysSuccess\n",
        "sub.yaml",
        &reg,
    )
    .unwrap_err();
    let text = s.to_string();
    assert!(text.contains("sub.yaml:1:"), "{text}");
    assert!(text.contains("`sucess` is not one of"), "{text}");
    assert!(text.contains("`a//b` is not a node path pattern"), "{text}");
}

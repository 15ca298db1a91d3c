use crate::harness;
use cairn_bt::{Registry, Status::*, Value};

fn tree(extra: &str) -> String {
    format!(
        "trees:\n  T:\n    inputs: {{mode: any}}\n    root:\n      Switch:\n        variable: $mode\n        cases: [dig, 2, RED]\n        children:\n          - TestAction: {{results: [running]}}\n          - AlwaysFailure\n          - AlwaysSuccess\n          - TestAction: {{results: [success]}}\n{extra}"
    )
}

#[test]
fn picks_the_matching_case_or_the_default_and_halts_on_change() {
    let mut h = harness(&tree(""));
    h.tree.set("mode", Value::str("dig"));
    assert_eq!(h.tick(), Running);
    h.tree.set("mode", Value::Int(2));
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.halts("Switch[0]/TestAction[0]"), 1);
    h.tree.set("mode", Value::str("2")); // a string spelling the number matches too
    assert_eq!(h.tick(), Failure);
    h.tree.set("mode", Value::str("other"));
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Switch[0]/TestAction[3]"), 1);
}

#[test]
fn enum_labels_match_their_values() {
    let mut reg = Registry::new();
    reg.register_enum(&[("RED", 7), ("GREEN", 8)]);
    let mut h = crate::harness_with(&tree(""), &reg);
    h.tree.set("mode", Value::Int(7));
    assert_eq!(h.tick(), Success);
}

#[test]
fn cases_and_children_must_agree() {
    let e = cairn_bt::TreeFile::parse(
        "trees:\n  T:\n    root:\n      Switch: {variable: 1, cases: [a, b], children: [AlwaysSuccess, AlwaysSuccess]}\n",
        "s.yaml",
        &Registry::new(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("2 cases need 3 children"), "{e}");
}

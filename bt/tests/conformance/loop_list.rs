use crate::harness;
use cairn_bt::{Status::*, Value};

const TREE: &str = "trees:\n  T:\n    inputs: {stones: list}\n    outputs: {seen: string}\n    root:\n      Sequence:\n        - Script: {code: \"seen := ''\"}\n        - Loop:\n            items: $stones\n            value: $stone\n            child: {Script: {code: \"seen := seen .. stone\"}}\n";

#[test]
fn one_item_per_tick_and_the_list_is_kept() {
    let mut h = harness(TREE);
    let list = Value::List(std::sync::Arc::from(vec![Value::str("a"), Value::str("b"), Value::str("c")]));
    h.tree.set("stones", list.clone());
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tree.get("seen"), Some(&Value::str("abc")));
    assert_eq!(h.tree.get("stones"), Some(&list));
}

#[test]
fn an_empty_list_gives_if_empty_and_a_failure_stops() {
    let mut h = harness(TREE);
    h.tree.set("stones", Value::List(std::sync::Arc::from(Vec::new())));
    assert_eq!(h.tick(), Success);
    let yaml = "trees:\n  T:\n    root:\n      Loop:\n        items: [1, 2, 3]\n        value: $x\n        if_empty: failure\n        child: {ScriptCondition: {code: x < 2}}\n";
    let mut h = harness(yaml);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
}

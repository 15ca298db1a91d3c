use crate::harness;
use cairn_bt::{Status::*, Value};

#[test]
fn removes_the_value() {
    let yaml = "trees:\n  T:\n    outputs: {goal: int}\n    root:\n      Sequence:\n        - SetBlackboard: {value: 3, output_key: $goal}\n        - UnsetBlackboard: {key: $goal}\n";
    let mut h = harness(yaml);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tree.get("goal"), None);
    h.tree.set("goal", Value::Int(1));
    assert_eq!(h.tree.get("goal"), Some(&Value::Int(1)));
}

use crate::harness;
use cairn_bt::{Status::*, Value};

#[test]
fn set_blackboard_writes_its_value() {
    let yaml =
        "trees:\n  T:\n    outputs: {answer: int}\n    root:\n      SetBlackboard: {value: 42, output_key: $answer}\n";
    let mut h = harness(yaml);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tree.get("answer"), Some(&Value::Int(42)));
}

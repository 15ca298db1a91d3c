use crate::harness;
use cairn_bt::{Status::*, Value};

#[test]
fn counts_from_to_by_step() {
    let yaml = "trees:\n  T:\n    outputs: {sum: int}\n    root:\n      Sequence:\n        - Script: {code: sum := 0}\n        - LoopRange:\n            from: 10\n            to: 0\n            step: -3\n            value: $i\n            child: {Script: {code: sum = sum + i}}\n";
    let mut h = harness(yaml);
    let mut status = h.tick();
    let mut ticks = 1;
    while status == Running {
        status = h.tick();
        ticks += 1;
    }
    assert_eq!(status, Success);
    assert_eq!(ticks, 4); // 10, 7, 4, 1
    assert_eq!(h.tree.get("sum"), Some(&Value::Int(22)));
}

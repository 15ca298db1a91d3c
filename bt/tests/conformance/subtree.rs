//! SubTree: own blackboard, remapping, autoremap (never `_private` keys), literal ports.

use crate::harness;
use cairn_bt::{Status::*, Value};

const TREES: &str = r#"
main: Main
trees:
  Main:
    outputs: {result: int, copied: int, hidden: int}
    root:
      Sequence:
        - SetBlackboard: {value: 7, output_key: $local}
        - SubTree: {tree: Copy, input: $local, output: $result}
        - SubTree: {tree: Auto, autoremap: true}
        - SubTree: {tree: Copy, input: 5, output: $copied}
  Copy:
    inputs: {input: int}
    outputs: {output: int}
    root:
      Sequence:
        - SetBlackboard: {value: $input, output_key: $output}
        - SetBlackboard: {value: 99, output_key: $local}
  Auto:
    outputs: {copied: int, _hidden: int}
    root:
      Sequence:
        - SetBlackboard: {value: 1, output_key: $copied}
        - SetBlackboard: {value: 2, output_key: $_hidden}
"#;

#[test]
fn remapping_autoremap_and_scopes() {
    let mut h = harness(TREES);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tree.get("result"), Some(&Value::Int(7)));
    // The subtree's own `local` did not overwrite the caller's.
    assert_eq!(h.tree.get("local"), Some(&Value::Int(7)));
    // Autoremap passed `copied` up... and the literal call overwrote it with 5 afterwards.
    assert_eq!(h.tree.get("copied"), Some(&Value::Int(5)));
    // `_hidden` is private to the subtree.
    assert_eq!(h.tree.get("_hidden"), None);
    assert_eq!(h.status("Sequence[0]/SubTree[1]"), Idle);
    assert_eq!(h.ticks("Sequence[0]/SubTree[1]/Sequence[0]/SetBlackboard[0]"), 1);
}

#[test]
fn subtree_passes_running_and_halts() {
    let yaml = "main: M\ntrees:\n  M:\n    root:\n      SubTree: {tree: S}\n  S:\n    root:\n      TestAction: {results: [running]}\n";
    let mut h = harness(yaml);
    assert_eq!(h.tick(), Running);
    h.tree.halt_tree();
    assert_eq!(h.halts("SubTree[0]/TestAction[0]"), 1);
}

//! Load-time validation: every error with file, line, column and node path, all at once.

use cairn_bt::{Registry, TreeFile};

fn errors(yaml: &str) -> Vec<String> {
    match TreeFile::parse(yaml, "t.yaml", &Registry::new()) {
        Ok(_) => Vec::new(),
        Err(e) => e.0.iter().map(ToString::to_string).collect(),
    }
}

fn one_error(yaml: &str) -> String {
    let e = errors(yaml);
    assert_eq!(e.len(), 1, "{e:#?}");
    e[0].clone()
}

#[test]
fn unknown_node_type_with_did_you_mean() {
    let e = one_error("trees:\n  T:\n    root:\n      Sequence:\n        - AlwaysSucess\n");
    assert_eq!(
        e,
        "t.yaml:5:11: T: Sequence[0]/AlwaysSucess[0]: unknown node type `AlwaysSucess` (did you mean `AlwaysSuccess`?)"
    );
}

#[test]
fn wrong_number_of_children() {
    let e = one_error("trees:\n  T:\n    root:\n      Inverter:\n        - AlwaysSuccess\n        - AlwaysSuccess\n");
    assert_eq!(e, "t.yaml:4:7: T: Inverter[0]: `Inverter` is a decorator and takes exactly one child, found 2");
    let e = one_error("trees:\n  T:\n    root:\n      Sequence: {}\n");
    assert!(e.contains("takes at least one child, found 0"), "{e}");
    let e = one_error("trees:\n  T:\n    root:\n      AlwaysSuccess: [AlwaysFailure]\n");
    assert!(e.contains("takes no children, found 1"), "{e}");
}

#[test]
fn unknown_port_with_did_you_mean() {
    let e = errors("trees:\n  T:\n    root:\n      Retry: {num_atempts: 3, child: AlwaysSuccess}\n");
    let e = e.join("\n");
    assert!(
        e.contains("t.yaml:4:15: T: Retry[0]: `Retry` has no port `num_atempts` (did you mean `num_attempts`?)"),
        "{e}"
    );
}

#[test]
fn missing_required_port() {
    let e = errors("trees:\n  T:\n    root:\n      Retry: [AlwaysSuccess]\n");
    assert!(e.iter().any(|e| e.contains("t.yaml:4:7: T: Retry[0]: `Retry` needs port `num_attempts`")), "{e:?}");
}

#[test]
fn literal_of_the_wrong_type() {
    let e = one_error("trees:\n  T:\n    root:\n      Sleep: {seconds: soon}\n");
    assert_eq!(e, "t.yaml:4:15: T: Sleep[0]: port `seconds`: expected float, found string `\"soon\"`");
    let e = one_error("trees:\n  T:\n    root:\n      TestAction: {results: [running, sucess]}\n");
    assert!(e.contains("`sucess` is not one of running, success, failure, skipped"), "{e}");
    // Integers are accepted for floats.
    assert!(errors("trees:\n  T:\n    root:\n      Sleep: {seconds: 1}\n").is_empty());
}

#[test]
fn undefined_and_recursive_subtrees() {
    let e = one_error("trees:\n  T:\n    root:\n      SubTree: {tree: Nope}\n");
    assert!(e.contains("no tree named `Nope`"), "{e}");
    let e = errors(
        "main: A\ntrees:\n  A:\n    root:\n      SubTree: {tree: B}\n  B:\n    root:\n      SubTree: {tree: A}\n",
    );
    assert!(e.iter().any(|e| e.contains("recursive subtree: A → B → A")), "{e:?}");
}

#[test]
fn subtree_ports_are_checked() {
    let base = "  S:\n    inputs: {goal: int}\n    outputs: {done: bool}\n    root: AlwaysSuccess\n";
    let e = errors(&format!("main: M\ntrees:\n  M:\n    root:\n      SubTree: {{tree: S, gaol: 1}}\n{base}"));
    assert!(e.iter().any(|e| e.contains("tree `S` declares no port `gaol` (did you mean `goal`?)")), "{e:?}");
    assert!(e.iter().any(|e| e.contains("tree `S` needs input `goal`")), "{e:?}");
    let e = errors(&format!("main: M\ntrees:\n  M:\n    root:\n      SubTree: {{tree: S, goal: x}}\n{base}"));
    assert!(e.iter().any(|e| e.contains("port `goal`: expected int")), "{e:?}");
    assert!(
        errors(&format!("main: M\ntrees:\n  M:\n    root:\n      SubTree: {{tree: S, goal: 3, done: $d}}\n{base}"))
            .is_empty()
    );
}

#[test]
fn an_input_no_one_provides() {
    let e = one_error("trees:\n  T:\n    root:\n      Sleep: {seconds: $pause}\n");
    assert_eq!(
        e,
        "t.yaml:4:15: T: Sleep[0]: `$pause` is read here but nothing provides it: declare it in the tree's `inputs:` or write it first"
    );
    // Declared, or written by another node: fine.
    assert!(errors("trees:\n  T:\n    inputs: {pause: float}\n    root:\n      Sleep: {seconds: $pause}\n").is_empty());
    assert!(errors("trees:\n  T:\n    root:\n      Sequence:\n        - SetBlackboard: {value: 1, output_key: $pause}\n        - Sleep: {seconds: $}\n").is_err_free());
}

trait ErrFree {
    fn is_err_free(&self) -> bool;
}
impl ErrFree for Vec<String> {
    fn is_err_free(&self) -> bool {
        self.iter().all(|e| !e.contains("pause"))
    }
}

#[test]
fn outputs_need_keys() {
    let e = one_error("trees:\n  T:\n    root:\n      SetBlackboard: {value: 1, output_key: answer}\n");
    assert!(e.contains("port `output_key` is an output: give a blackboard key such as `$output_key`"), "{e}");
}

#[test]
fn all_errors_of_a_file_come_together_in_order() {
    let e = errors(
        "trees:\n  T:\n    root:\n      Sequence:\n        - Slep: {seconds: 1}\n        - Sleep: {seconds: x}\n        - Retry: {child: AlwaysSuccess}\n",
    );
    assert_eq!(e.len(), 3, "{e:#?}");
    assert!(e[0].starts_with("t.yaml:5:11:"));
    assert!(e[1].starts_with("t.yaml:6:19:"));
    assert!(e[2].starts_with("t.yaml:7:11:"));
}

#[test]
fn yaml_errors_and_shape_errors_have_positions() {
    let e = one_error("trees:\n  T:\n    root: [\n");
    assert!(e.starts_with("t.yaml:"), "{e}");
    let e =
        one_error("trees:\n  T:\n    root:\n      Sequence:\n        - TestAction:\n          results: [success]\n");
    assert!(e.contains("a node is a mapping with one key, its type; found 2 keys (TestAction, results)"), "{e}");
    let e = one_error("tree:\n  T:\n    root: AlwaysSuccess\n");
    assert!(e.contains("unknown key `tree` (did you mean `trees`?)"), "{e}");
}

#[test]
fn duplicate_trees_across_includes_and_relative_paths() {
    let dir = std::env::temp_dir().join(format!("cairn-bt-inc-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("lib")).unwrap();
    std::fs::write(
        dir.join("lib/common.yaml"),
        "trees:\n  Helper:\n    root: AlwaysSuccess\n  Main:\n    root: AlwaysFailure\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("main.yaml"),
        "main: Main\ninclude: [lib/common.yaml]\ntrees:\n  Main:\n    root:\n      SubTree: {tree: Helper}\n",
    )
    .unwrap();
    let e = TreeFile::load(&dir.join("main.yaml"), &Registry::new()).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("common.yaml:4:3: Main: tree `Main` is already defined at"), "{s}");
    std::fs::write(dir.join("lib/common.yaml"), "trees:\n  Helper:\n    root: AlwaysSuccess\n").unwrap();
    let f = TreeFile::load(&dir.join("main.yaml"), &Registry::new()).unwrap();
    assert_eq!(f.tree_names().collect::<Vec<_>>(), ["Main", "Helper"]);
    std::fs::write(dir.join("main.yaml"), "include: [missing.yaml]\ntrees:\n  M:\n    root: AlwaysSuccess\n").unwrap();
    let e = TreeFile::load(&dir.join("main.yaml"), &Registry::new()).unwrap_err().to_string();
    assert!(e.contains("main.yaml:1:11: cannot include"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn deep_and_bomb_documents_are_rejected_cleanly() {
    let deep = format!("trees:\n  T:\n    root: {}AlwaysSuccess{}\n", "[".repeat(2000), "]".repeat(2000));
    assert!(!errors(&deep).is_empty());
    let mut bomb = String::from("a: &a [x,x,x,x,x,x,x,x,x,x]\n");
    let mut prev = 'a';
    for c in 'b'..='z' {
        bomb +=
            &format!("{c}: &{c} [*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev}]\n");
        prev = c;
    }
    assert!(!errors(&bomb).is_empty());
}

#[test]
fn a_thousand_node_tree_loads() {
    let mut y = String::from("trees:\n  T:\n    root:\n      Sequence:\n");
    for _ in 0..999 {
        y += "        - AlwaysSuccess\n";
    }
    let f = TreeFile::parse(&y, "big.yaml", &Registry::new()).unwrap();
    assert_eq!(f.node_count(), 1000);
}

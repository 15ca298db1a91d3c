use crate::harness;
use cairn_bt::{Status::*, Value};

#[test]
fn script_assigns_and_script_condition_tests() {
    let yaml = "trees:\n  T:\n    outputs: {n: int, label: string}\n    root:\n      Sequence:\n        - Script: {code: \"n := 3; label := 'stone-' .. n\"}\n        - ScriptCondition: {code: n == 3 && label != 'x'}\n        - Script: {code: n = n * 2}\n";
    let mut h = harness(yaml);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.tree.get("n"), Some(&Value::Int(6)));
    assert_eq!(h.tree.get("label"), Some(&Value::str("stone-3")));
}

#[test]
fn assigning_a_key_that_does_not_exist_is_an_error() {
    let yaml = "trees:\n  T:\n    root:\n      Script: {code: fresh = 1}\n";
    let mut h = harness(yaml);
    let e = h.tree.tick_once().unwrap_err();
    assert!(e.to_string().contains("create it with `:=`"), "{e}");
}

#[test]
fn parse_errors_point_into_the_yaml_file() {
    let reg = cairn_bt::Registry::new();
    let e = cairn_bt::TreeFile::parse("trees:\n  T:\n    root:\n      Script: {code: \"a := 1 +\"}\n", "s.yaml", &reg)
        .unwrap_err();
    assert_eq!(e.to_string(), "s.yaml:4:31: T: Script[0]: port `code`: expected a value, found the end of the script");
    let e = cairn_bt::TreeFile::parse(
        "trees:\n  T:\n    root:\n      Script:\n        code: |\n          a := 1;\n          b := a $ 2\n",
        "s.yaml",
        &reg,
    )
    .unwrap_err();
    assert_eq!(e.to_string(), "s.yaml:7:18: T: Script[0]: port `code`: unexpected character `$`");
}

//! The committed JSON Schemas (docs/schemas/) are the ones the code generates. When this
//! fails, run `scripts/update-schemas` and commit the result.

use cairn_drivers::format::{SCHEMA_KINDS, schema_for_kind};
use std::path::Path;

#[test]
fn committed_schemas_are_current() {
    for kind in SCHEMA_KINDS {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("docs/schemas/{kind}.schema.json"));
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        let generated = schema_for_kind(kind).unwrap();
        assert!(committed == generated, "{} is stale: run scripts/update-schemas", path.display());
    }
}

#[test]
fn schemas_describe_the_fields() {
    let s = schema_for_kind("wall-plan").unwrap();
    for field in ["placement_direction", "rotation", "position", "StoneId"] {
        assert!(s.contains(field), "{field} missing");
    }
}

#[test]
fn committed_tree_schema_is_current_and_every_shipped_tree_points_at_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let committed = std::fs::read_to_string(root.join("trees/cairn.schema.json")).unwrap_or_default();
    let generated = cairn_bt::schema::tree_schema_text(&cairn_skills::wall::run::registry());
    assert!(committed == generated, "trees/cairn.schema.json is stale: run scripts/update-schemas");
    fn walk(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "yaml") {
                out.push(p);
            }
        }
    }
    let mut trees = Vec::new();
    walk(&root.join("trees"), &mut trees);
    assert!(!trees.is_empty());
    for t in trees {
        let first = std::fs::read_to_string(&t).unwrap().lines().next().unwrap_or("").to_owned();
        assert!(
            first.starts_with("# yaml-language-server: $schema=") && first.ends_with("cairn.schema.json"),
            "{}: {first}",
            t.display()
        );
    }
}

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

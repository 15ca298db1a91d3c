//! File formats: round trips, and bad input named by file, line, column and field.

use crate::fixture;
use cairn_drivers::format::Document;
use cairn_drivers::format::FormatError;
use cairn_drivers::format::catalog::CatalogManifest;
use cairn_drivers::format::plan::{PlannedStone, WallPlan};
use cairn_drivers::format::scenario::Scenario;
use cairn_drivers::geometry::{UnitVector, Vector, pose_xyz_rpy};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::scene::{SceneParams, generate};
use cairn_drivers::stone::catalog::Catalog;

fn first(e: &FormatError) -> String {
    e.diagnostics().first().map(ToString::to_string).unwrap_or_else(|| e.to_string())
}

#[test]
fn wall_plan_round_trips_equal() {
    let plan = WallPlan::new(vec![
        PlannedStone::new("a".parse().unwrap(), &pose_xyz_rpy([6.0, -1.0, 0.4], [0.1, 0.2, 0.3]), None),
        PlannedStone::new(
            "b".parse().unwrap(),
            &pose_xyz_rpy([6.0, 0.1, 0.5], [3.0, -1.2, 0.3]),
            Some(UnitVector::new_normalize(Vector::new(0.0, 0.3, -1.0))),
        ),
    ]);
    let back = WallPlan::from_yaml(&plan.to_yaml(), "p.yaml").unwrap();
    assert_eq!(back, plan);
    // Poses survive exactly: the writer uses shortest round-trip floats.
    assert_eq!(back.stones[1].t_world_stone(), plan.stones[1].t_world_stone());
}

#[test]
fn scenario_catalog_and_machine_round_trip_equal() {
    let scene = generate(&SceneParams { seed: 9, ..SceneParams::default() }).unwrap();
    let text = scene.scenario.to_yaml();
    assert_eq!(Scenario::from_yaml(&text, "s.yaml").unwrap(), scene.scenario);
    let m = CatalogManifest::read(&fixture("formats/valid-catalog.yaml")).unwrap();
    assert_eq!(CatalogManifest::from_yaml(&m.to_yaml(), "c.yaml").unwrap(), m);
    let heap = MachineDescription::heap().unwrap();
    assert_eq!(MachineDescription::from_yaml(&heap.to_yaml(), "m.yaml").unwrap(), heap);
}

#[test]
fn valid_fixtures_load() {
    let (cat, loads) = Catalog::load(&fixture("formats/valid-catalog.yaml")).unwrap();
    assert_eq!(cat.len(), 3);
    assert_eq!(loads.len(), 1);
    let tetra = cat.get(&"tetra".parse().unwrap()).unwrap();
    assert!((tetra.mesh().longest_side() - 1.2).abs() < 1e-12);
    // A right tetrahedron of legs 1.2 m: volume 1.2³/6.
    assert!((tetra.volume() - 1.2f64.powi(3) / 6.0).abs() < 1e-12);
    let b2 = cat.get(&"b002".parse().unwrap()).unwrap();
    assert!((b2.mass() - 1500.0).abs() < 1e-6);
    assert_eq!(b2.density(), 2700.0);
    let s = Scenario::load(&fixture("formats/valid-scenario.yaml")).unwrap();
    assert_eq!(s.plan.stones.len(), 2);
    assert_eq!(s.scenario.world.physics.friction, 0.6);
}

#[test]
fn non_unit_quaternion_names_line_and_field() {
    let path = fixture("formats/invalid-plan-quaternion.yaml");
    let e = WallPlan::read(&path).unwrap_err();
    let d = &e.diagnostics()[0];
    assert_eq!(d.field, "stones[1].pose.rotation");
    assert_eq!((d.location.line, d.location.column), (8, 17));
    assert!(d.location.file.ends_with("invalid-plan-quaternion.yaml"));
    assert!(d.message.contains("not unit"), "{d}");
}

#[test]
fn wrong_shapes_name_line_and_field() {
    let e = WallPlan::read(&fixture("formats/invalid-plan-shape.yaml")).unwrap_err();
    let s = first(&e);
    assert!(s.contains("invalid-plan-shape.yaml:4:"), "{s}");
    assert!(s.contains("stones[0].pose.position"), "{s}");
}

#[test]
fn manifest_naming_a_missing_file_names_the_manifest_line() {
    let e = Catalog::load(&fixture("formats/invalid-catalog-missing-mesh.yaml")).unwrap_err();
    let d = &e.diagnostics()[0];
    assert_eq!(d.field, "stones[1].mesh");
    assert_eq!(d.location.line, 6);
    assert!(d.message.contains("no-such-file.obj"), "{d}");
}

#[test]
fn every_problem_of_a_file_is_reported_together() {
    let e = CatalogManifest::read(&fixture("formats/invalid-catalog-fields.yaml")).unwrap_err();
    let fields: Vec<&str> = e.diagnostics().iter().map(|d| d.field.as_str()).collect();
    assert!(fields.contains(&"stones[0].procedural"), "{fields:?}");
    assert!(fields.contains(&"stones[1].id"), "{fields:?}");
    assert!(fields.contains(&"stones[1].size"), "{fields:?}");
}

#[test]
fn scenario_references_are_checked() {
    let e = Scenario::load(&fixture("formats/invalid-scenario-refs.yaml")).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("world.stones[1].id: stone `ghost` is not in the catalog"), "{text}");
    assert!(text.contains("task.wall_plan.stones[1].id: stone `b002` is not in the world"), "{text}");
    assert!(text.contains("task.built[0]: stone `tetra` is not in the wall plan"), "{text}");
}

#[test]
fn unsupported_version_is_refused() {
    let e = WallPlan::from_yaml("version: 2\nstones: []\n", "v.yaml").unwrap_err();
    assert_eq!(first(&e), "v.yaml:1:10: version: unsupported version 2 (this release reads version 1)");
}

#[test]
fn malformed_machine_descriptions_are_typed_errors() {
    let bad = cairn_drivers::machine::HEAP_YAML.replace("parent: boom, child: dipper", "parent: bom, child: dipper");
    let e = MachineDescription::from_yaml(&bad, "m.yaml").unwrap_err();
    let s = first(&e);
    assert!(s.starts_with("m.yaml:"), "{s}");
    assert!(s.contains("joints[2].parent: no link named `bom`"), "{s}");
    let no_limits = cairn_drivers::machine::HEAP_YAML.replace(" limits: [0.58, 2.78],", "");
    let e = MachineDescription::from_yaml(&no_limits, "m.yaml").unwrap_err();
    assert!(first(&e).contains("joints[2].limits"), "{e}");
}

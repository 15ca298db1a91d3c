//! Property tests: no reader panics on any input, and geometric invariants hold.

use cairn_drivers::format::Document;
use cairn_drivers::format::catalog::CatalogManifest;
use cairn_drivers::format::plan::WallPlan;
use cairn_drivers::format::scenario::Scenario;
use cairn_drivers::geometry::{Point, pose_xyz_rpy};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::mesh::repair::{RepairOptions, repair};
use cairn_drivers::mesh::{TriMesh, obj, ply};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

fn valid_plan() -> String {
    std::fs::read_to_string(crate::fixture("formats/valid-plan.yaml")).unwrap()
}

/// `base` with `cut` bytes at `pos` replaced by `insert`, on character boundaries.
fn splice(base: &str, pos: prop::sample::Index, cut: usize, insert: &str) -> String {
    let i = pos.index(base.len() + 1);
    let i = (0..=i).rev().find(|&k| base.is_char_boundary(k)).unwrap_or(0);
    let j = (i + cut).min(base.len());
    let j = (j..=base.len()).find(|&k| base.is_char_boundary(k)).unwrap_or(base.len());
    format!("{}{}{}", &base[..i], insert, &base[j..])
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: ProptestConfig::default().cases.max(512), // PROPTEST_CASES raises it
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "tests/proptest-regressions/never_panics.txt",
        ))),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mesh_readers_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let _ = obj::parse(&bytes, "x.obj");
        let _ = ply::parse(&bytes, "x.ply");
    }

    #[test]
    fn ply_reader_never_panics_past_a_valid_header(body in proptest::collection::vec(any::<u8>(), 0..512), ascii in any::<bool>()) {
        let fmt = if ascii { "ascii" } else { "binary_little_endian" };
        let mut b = format!("ply\nformat {fmt} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n").into_bytes();
        b.extend_from_slice(&body);
        let _ = ply::parse(&b, "x.ply");
    }

    #[test]
    fn obj_reader_never_panics_on_obj_like_text(lines in proptest::collection::vec("(v|f|vn|#)( [-0-9./eEnaNif]{0,6}){0,5}", 0..40)) {
        let _ = obj::parse(lines.join("\n").as_bytes(), "x.obj");
    }

    #[test]
    fn yaml_loaders_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1024)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = WallPlan::from_yaml(&text, "x.yaml");
        let _ = CatalogManifest::from_yaml(&text, "x.yaml");
        let _ = Scenario::from_yaml(&text, "x.yaml");
        let _ = MachineDescription::from_yaml(&text, "x.yaml");
    }

    #[test]
    fn yaml_loaders_never_panic_on_mutated_documents(pos in any::<prop::sample::Index>(), cut in 0usize..40, insert in "[-:{}\\[\\],&*!0-9a-z \n]{0,8}") {
        let text = splice(&valid_plan(), pos, cut, &insert);
        let _ = WallPlan::from_yaml(&text, "x.yaml");
        let text = splice(cairn_drivers::machine::HEAP_YAML, pos, cut, &insert);
        let _ = MachineDescription::from_yaml(&text, "x.yaml");
    }

    #[test]
    fn repair_never_panics(points in proptest::collection::vec((-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0), 3..30),
                           tris in proptest::collection::vec((0u32..30, 0u32..30, 0u32..30), 1..60)) {
        let n = points.len() as u32;
        let v: Vec<Point> = points.into_iter().map(|(x, y, z)| Point::new(x, y, z)).collect();
        let t: Vec<[u32; 3]> = tris.into_iter().map(|(a, b, c)| [a % n, b % n, c % n]).collect();
        let m = TriMesh::new(v, t).unwrap();
        if let Ok((r, rep)) = repair(&m, &RepairOptions::default()) {
            prop_assert_eq!(rep.output, (r.vertices().len(), r.triangles().len()));
        }
    }

    #[test]
    fn poses_compose_and_invert(a in proptest::array::uniform6(-3.0f64..3.0), b in proptest::array::uniform6(-3.0f64..3.0),
                                p in proptest::array::uniform3(-5.0f64..5.0)) {
        let t_a_b = pose_xyz_rpy([a[0], a[1], a[2]], [a[3], a[4], a[5]]);
        let t_b_c = pose_xyz_rpy([b[0], b[1], b[2]], [b[3], b[4], b[5]]);
        let p_c = Point::from(p);
        let t_a_c = t_a_b * t_b_c;
        prop_assert!((t_a_c * p_c - t_a_b * (t_b_c * p_c)).norm() < 1e-9);
        prop_assert!((t_a_c.inverse() * (t_a_c * p_c) - p_c).norm() < 1e-9);
        let doc = cairn_drivers::format::pose::PoseDoc::from_pose(&t_a_c);
        let back = doc.to_pose();
        prop_assert!((back.translation.vector - t_a_c.translation.vector).norm() < 1e-12);
        prop_assert!(back.rotation.angle_to(&t_a_c.rotation) < 1e-9);
    }

    #[test]
    fn meshes_round_trip_through_every_format(points in proptest::collection::vec((-1e3f64..1e3, -1e3f64..1e3, -1e3f64..1e3), 3..20),
                                              tris in proptest::collection::vec((0u32..20, 0u32..20, 0u32..20), 1..30)) {
        let n = points.len() as u32;
        let v: Vec<Point> = points.into_iter().map(|(x, y, z)| Point::new(x, y, z)).collect();
        let t: Vec<[u32; 3]> = tris.into_iter().map(|(a, b, c)| [a % n, b % n, c % n]).collect();
        let m = TriMesh::new(v, t).unwrap();
        // OBJ drops unreferenced vertices only if we did; we keep them all, so equality holds.
        prop_assert_eq!(&obj::parse(obj::write(&m).as_bytes(), "x.obj").unwrap(), &m);
        prop_assert_eq!(&ply::parse(&ply::write_binary(&m), "x.ply").unwrap(), &m);
        prop_assert_eq!(&ply::parse(ply::write_ascii(&m).as_bytes(), "x.ply").unwrap(), &m);
    }
}

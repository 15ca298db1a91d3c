//! ICP recovers known transforms on procedural and real stones from partial, noisy views
//! with outliers: the perception issue's acceptance figure (error < 1 cm and < 0.5° in at
//! least 95 % of cases, offsets up to 15° and 0.15 m).

use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Rotation, UnitVector, Vector, random_unit_vector};
use cairn_drivers::mesh::repair::{RepairOptions, repair};
use cairn_drivers::mesh::sample::sample_surface;
use cairn_drivers::mesh::{self, TriMesh};
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_skills::perception::icp::{IcpParams, point_to_plane};
use cairn_skills::perception::index::PointIndex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[derive(Clone, Copy, PartialEq)]
enum Method {
    PointToPlane,
    Gicp,
}

/// One case: returns (translation error m, rotation error rad, fitness).
fn case(mesh: &TriMesh, seed: u64) -> (f64, f64, f64) {
    case_with(mesh, seed, Method::PointToPlane)
}

fn case_with(mesh: &TriMesh, seed: u64, method: Method) -> (f64, f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let model = sample_surface(mesh, 20_000, &mut rng);
    let index = PointIndex::new(&model.points).unwrap();
    // The stone somewhere in the world, seen from one side.
    let t_world_stone = Pose::from_parts(
        Vector::new(rng.random_range(2.0..6.0), rng.random_range(-3.0..3.0), 0.5).into(),
        Rotation::from_scaled_axis(random_unit_vector(&mut rng) * rng.random_range(0.0..std::f64::consts::PI)),
    );
    let view = UnitVector::new_normalize(random_unit_vector(&mut rng)); // direction the sensor looks along, stone frame
    let raw = sample_surface(mesh, 12_000, &mut rng);
    let normals = raw.normals.as_ref().unwrap();
    let mut pts: Vec<Point> = Vec::new();
    for (p, n) in raw.points.iter().zip(normals) {
        if n.dot(&view) < -0.05 {
            pts.push(p + view.into_inner() * (0.01 * gauss(&mut rng))); // range noise along the ray
        }
    }
    let b = mesh.aabb().unwrap();
    let outliers = pts.len() / 9; // 10 % of the final cloud
    for _ in 0..outliers {
        pts.push(Point::new(
            rng.random_range(b.min.x - 0.3..b.max.x + 0.3),
            rng.random_range(b.min.y - 0.3..b.max.y + 0.3),
            rng.random_range(b.min.z - 0.3..b.max.z + 0.3),
        ));
    }
    let scan = PointCloud { points: pts.iter().map(|p| t_world_stone * p).collect(), normals: None, labels: None };
    let truth = t_world_stone.inverse(); // T_stone_world
    let offset = Pose::from_parts(
        (random_unit_vector(&mut rng) * rng.random_range(0.0..0.15)).into(),
        Rotation::from_scaled_axis(random_unit_vector(&mut rng) * rng.random_range(0.0..15f64.to_radians())),
    );
    let initial = offset * truth;
    let r = match method {
        Method::PointToPlane => point_to_plane(&scan, &model, &index, &initial, &IcpParams::default()).unwrap(),
        Method::Gicp => {
            let down = cairn_skills::perception::cloud::voxel_downsample(&scan, 0.02).unwrap();
            let scov = cairn_skills::perception::gicp::cloud_covariances(&down, 10).unwrap();
            let tcov = cairn_skills::perception::gicp::cloud_covariances(&model, 10).unwrap();
            cairn_skills::perception::gicp::gicp(&down, &scov, &model, &tcov, &index, &initial, &IcpParams::default())
                .unwrap()
        }
    };
    let e = r.t_target_source * truth.inverse();
    (e.translation.vector.norm(), e.rotation.angle(), r.fitness)
}

fn real_meshes() -> Vec<TriMesh> {
    // As the root crate's tests find them: `CAIRN_REAL_STONES`, else beside the project.
    let dir = std::env::var_os("CAIRN_REAL_STONES")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/stones/real-18"));
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e} (set CAIRN_REAL_STONES to the real-18 folder)", dir.display()))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "obj"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| {
            let (m, _) = repair(&mesh::read(f).unwrap(), &RepairOptions::default()).unwrap();
            let c = m.aabb().unwrap().center();
            let m = m.transformed(&Pose::translation(-c.x, -c.y, -c.z));
            let s = 1.1 / m.longest_side();
            m.scaled(s)
        })
        .collect()
}

#[test]
fn recovers_known_transforms_in_95_percent_of_cases() {
    let mut meshes: Vec<TriMesh> = (0..16)
        .map(|s| boulder(format!("b{s}").parse().unwrap(), 100 + s, &BoulderParams::default()).unwrap().mesh().clone())
        .collect();
    meshes.extend(real_meshes());
    assert_eq!(meshes.len(), 32);
    let mut good = 0;
    let mut worst = (0.0f64, 0.0f64);
    for (i, m) in meshes.iter().enumerate() {
        let (dt, dr, fitness) = case(m, 7 + i as u64);
        if dt < 0.01 && dr < 0.5f64.to_radians() {
            good += 1;
        } else {
            eprintln!("case {i}: {:.1} mm, {:.2}°, fitness {fitness:.2}", dt * 1e3, dr.to_degrees());
        }
        worst = (worst.0.max(dt), worst.1.max(dr));
    }
    eprintln!(
        "{good} of {} within 1 cm and 0.5°; worst {:.1} mm, {:.2}°",
        meshes.len(),
        worst.0 * 1e3,
        worst.1.to_degrees()
    );
    assert!(good * 100 >= 95 * meshes.len(), "{good} of {}", meshes.len());
}

#[test]
fn gicp_recovers_known_transforms_too() {
    let mut good = 0;
    let n = 12;
    for s in 0..n {
        let m = boulder(format!("g{s}").parse().unwrap(), 300 + s, &BoulderParams::default()).unwrap();
        let (dt, dr, _) = case_with(m.mesh(), 70 + s, Method::Gicp);
        if dt < 0.01 && dr < 0.5f64.to_radians() {
            good += 1;
        } else {
            eprintln!("gicp case {s}: {:.1} mm, {:.2}°", dt * 1e3, dr.to_degrees());
        }
    }
    assert!(good >= 11, "{good} of {n}"); // 11 of 12 is the closest to 95 % that 12 cases allow
}

#[test]
fn bad_input_is_a_typed_error() {
    let m = boulder("b".parse().unwrap(), 1, &BoulderParams::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let model = sample_surface(m.mesh(), 500, &mut rng);
    let index = PointIndex::new(&model.points).unwrap();
    let empty = PointCloud::default();
    assert!(point_to_plane(&empty, &model, &index, &Pose::identity(), &IcpParams::default()).is_err());
    let nan = PointCloud { points: vec![Point::new(f64::NAN, 0.0, 0.0); 50], normals: None, labels: None };
    assert!(point_to_plane(&nan, &model, &index, &Pose::identity(), &IcpParams::default()).is_err());
    let no_normals = PointCloud { normals: None, ..model.clone() };
    assert!(point_to_plane(&model, &no_normals, &index, &Pose::identity(), &IcpParams::default()).is_err());
    let far = model.transformed(&Pose::translation(100.0, 0.0, 0.0));
    assert!(point_to_plane(&far, &model, &index, &Pose::identity(), &IcpParams::default()).is_err());
}

mod property {
    use super::*;
    use proptest::prelude::*;
    use std::sync::OnceLock;

    fn fixture() -> &'static (PointCloud, PointIndex, PointCloud) {
        static F: OnceLock<(PointCloud, PointIndex, PointCloud)> = OnceLock::new();
        F.get_or_init(|| {
            let stone = boulder("p".parse().unwrap(), 31, &BoulderParams::default()).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            let model = sample_surface(stone.mesh(), 12_000, &mut rng);
            let index = PointIndex::new(&model.points).unwrap();
            let scan = PointCloud { normals: None, ..sample_surface(stone.mesh(), 3000, &mut rng) };
            (model, index, scan)
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 24,
            failure_persistence: Some(Box::new(proptest::test_runner::FileFailurePersistence::Direct("tests/proptest-regressions/icp.txt"))),
            ..ProptestConfig::default()
        })]

        /// ICP recovers any transform within its basin (12°, 0.12 m) of a full view.
        #[test]
        fn recovers_a_known_transform(axis in proptest::array::uniform3(-1.0f64..1.0), angle in 0.0f64..12.0,
                                      dir in proptest::array::uniform3(-1.0f64..1.0), dist in 0.0f64..0.12) {
            let (model, index, scan) = fixture();
            let unit = |v: [f64; 3]| Vector::from(v).try_normalize(1e-6).unwrap_or_else(Vector::x);
            let offset = Pose::from_parts((unit(dir) * dist).into(), Rotation::from_scaled_axis(unit(axis) * angle.to_radians()));
            let r = point_to_plane(scan, model, index, &offset, &IcpParams::default()).unwrap();
            prop_assert!(r.t_target_source.translation.vector.norm() < 0.005, "{}", r.t_target_source);
            prop_assert!(r.t_target_source.rotation.angle() < 0.3f64.to_radians());
            prop_assert!(r.fitness > 0.95);
        }
    }
}

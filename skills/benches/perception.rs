//! Perception speed: register a 12k-point partial scan to a 20k-point model (model normals
//! from the mesh, its kd-tree built once) from an 8° / 7 cm error — timed: scan voxel
//! downsampling, scan normals, registration; normals for 100k points; a 5 cm radius query.
//!
//! Run: `cargo bench -p cairn-skills --bench perception`. It writes the clouds it registers to
//! `target/tmp/perception-bench/` (see [`write_clouds`]) so that `scripts/bench-baselines` can
//! time Open3D and small_gicp on the very same data.

use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Rotation, UnitVector, Vector};
use cairn_drivers::mesh::sample::sample_surface;
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_skills::perception::cloud::{Orientation, estimate_normals, voxel_downsample};
use cairn_skills::perception::icp::{IcpParams, point_to_plane};
use cairn_skills::perception::index::PointIndex;
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn clouds() -> (PointCloud, PointCloud, Pose) {
    let stone = boulder("bench".parse().unwrap_or_else(|e| panic!("{e}")), 3, &BoulderParams::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let model = sample_surface(stone.mesh(), 20_000, &mut rng);
    let view = UnitVector::new_normalize(Vector::new(1.0, 0.3, -0.5));
    let raw = sample_surface(stone.mesh(), 26_000, &mut rng);
    let normals = raw.normals.clone().unwrap_or_default();
    let mut pts: Vec<Point> = raw
        .points
        .iter()
        .zip(&normals)
        .filter(|(_, n)| n.dot(&view) < -0.05)
        .map(|(p, _)| p + view.into_inner() * rng.random_range(-0.01..0.01))
        .collect();
    pts.truncate(12_000);
    let truth = t_model_scan().inverse();
    let scan = PointCloud { points: pts.iter().map(|p| truth * p).collect(), normals: None, labels: None };
    let offset = Pose::from_parts(
        (Vector::new(1.0, 1.0, 0.0).normalize() * 0.07).into(),
        Rotation::from_scaled_axis(Vector::new(0.0, 0.0, 1.0) * 8f64.to_radians()),
    );
    let initial = offset * truth.inverse();
    if let Err(e) = write_clouds(&model, &scan, &initial, &truth.inverse()) {
        eprintln!("could not write the benchmark clouds: {e}");
    }
    (model, scan, initial)
}

/// Writes `model.txt` (x y z nx ny nz per line), `scan.txt` (x y z), `initial.txt` and
/// `truth.txt` (4×4 row-major `T_model_scan`) for the baseline script.
fn write_clouds(model: &PointCloud, scan: &PointCloud, initial: &Pose, truth: &Pose) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("perception-bench");
    std::fs::create_dir_all(&dir)?;
    let mut m = String::new();
    let normals = model.normals.as_deref().unwrap_or_default();
    for (p, n) in model.points.iter().zip(normals) {
        let _ = writeln!(m, "{} {} {} {} {} {}", p.x, p.y, p.z, n.x, n.y, n.z);
    }
    std::fs::write(dir.join("model.txt"), m)?;
    let s: String = scan.points.iter().map(|p| format!("{} {} {}\n", p.x, p.y, p.z)).collect();
    std::fs::write(dir.join("scan.txt"), s)?;
    let matrix = |t: &Pose| {
        let h = t.to_homogeneous();
        (0..4).map(|r| format!("{} {} {} {}\n", h[(r, 0)], h[(r, 1)], h[(r, 2)], h[(r, 3)])).collect::<String>()
    };
    std::fs::write(dir.join("initial.txt"), matrix(initial))?;
    std::fs::write(dir.join("truth.txt"), matrix(truth))
}

/// Rotation (degrees) and translation (metres) between an estimate and the truth.
fn error(estimate: &Pose, truth: &Pose) -> (f64, f64) {
    let d = estimate * truth.inverse();
    (d.rotation.angle().to_degrees(), d.translation.vector.norm())
}

/// The true `T_model_scan` of [`clouds`].
fn t_model_scan() -> Pose {
    Pose::from_parts(Vector::new(4.0, -1.0, 0.5).into(), Rotation::from_euler_angles(0.3, -0.2, 1.1)).inverse()
}

fn registration(c: &mut Criterion) {
    let (model, scan, initial) = clouds();
    let index = PointIndex::new(&model.points).unwrap_or_else(|| panic!("empty model"));
    let params = IcpParams::default();
    let mut g = c.benchmark_group("register_12k_to_20k");
    g.bench_function("downsample_2cm", |b| b.iter(|| voxel_downsample(black_box(&scan), 0.02).map(|c| c.len())));
    let down = voxel_downsample(&scan, 0.02).unwrap_or_default();
    g.bench_function("scan_normals_k10", |b| {
        b.iter(|| estimate_normals(black_box(&down), 10, Orientation::Towards(Point::origin())).map(|c| c.len()))
    });
    g.bench_function("icp_point_to_plane", |b| {
        b.iter(|| point_to_plane(black_box(&down), &model, &index, &initial, &params).map(|r| r.fitness))
    });
    let tcov = cairn_skills::perception::gicp::cloud_covariances(&model, 10).unwrap_or_default();
    g.bench_function("gicp_with_scan_covariances", |b| {
        b.iter(|| {
            let scov = cairn_skills::perception::gicp::cloud_covariances(black_box(&down), 10).unwrap_or_default();
            cairn_skills::perception::gicp::gicp(&down, &scov, &model, &tcov, &index, &initial, &params)
                .map(|r| r.fitness)
        })
    });
    g.bench_function("all_three", |b| {
        b.iter(|| {
            let d = voxel_downsample(black_box(&scan), 0.02).unwrap_or_default();
            let d = estimate_normals(&d, 10, Orientation::Towards(Point::origin())).unwrap_or_default();
            point_to_plane(&d, &model, &index, &initial, &params).map(|r| r.fitness)
        })
    });
    g.finish();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let stone = boulder("big".parse().unwrap_or_else(|e| panic!("{e}")), 4, &BoulderParams::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let big = PointCloud { normals: None, ..sample_surface(stone.mesh(), 100_000, &mut rng) };
    c.bench_function("normals_100k_k10", |b| {
        b.iter(|| estimate_normals(black_box(&big), 10, Orientation::Outward).map(|c| c.len()))
    });
    // A map-like cloud: 100k points over 8 m × 8 m of ground (about 12 points in 5 cm).
    let ground: Vec<Point> = (0..100_000)
        .map(|_| Point::new(rng.random_range(0.0..8.0), rng.random_range(0.0..8.0), rng.random_range(-0.01..0.01)))
        .collect();
    let gindex = PointIndex::new(&ground).unwrap_or_else(|| panic!("empty"));
    let queries: Vec<Point> = ground.iter().step_by(997).copied().collect();
    c.bench_function("radius_query_5cm_100k_map", |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % queries.len();
            gindex.within(black_box(&queries[k]), 0.05).len()
        })
    });
    let hits: usize = queries.iter().map(|q| gindex.within(q, 0.05).len()).sum();
    eprintln!("radius 5 cm: {:.1} hits on average", hits as f64 / queries.len() as f64);
    let truth = t_model_scan();
    let d = voxel_downsample(&scan, 0.02).unwrap_or_default();
    let d = estimate_normals(&d, 10, Orientation::Towards(Point::origin())).unwrap_or_default();
    if let Ok(r) = point_to_plane(&d, &model, &index, &initial, &params) {
        let (deg, m) = error(&r.t_target_source, &truth);
        eprintln!(
            "cairn point-to-plane: scan {} points after 2 cm voxels; {} iterations, fitness {:.3}, rmse {:.4} m; \
             error {deg:.4}° {:.2} mm (from {:.1}° {:.0} mm)",
            d.len(),
            r.iterations,
            r.fitness,
            r.rmse,
            m * 1e3,
            error(&initial, &truth).0,
            error(&initial, &truth).1 * 1e3
        );
    }
    let scov = cairn_skills::perception::gicp::cloud_covariances(&down, 10).unwrap_or_default();
    if let Ok(r) = cairn_skills::perception::gicp::gicp(&down, &scov, &model, &tcov, &index, &initial, &params) {
        let (deg, m) = error(&r.t_target_source, &truth);
        eprintln!(
            "cairn GICP: {} iterations, fitness {:.3}; error {deg:.4}° {:.2} mm",
            r.iterations,
            r.fitness,
            m * 1e3
        );
    }
}

criterion_group!(benches, registration);
criterion_main!(benches);

//! Perception speed: register a 12k-point partial scan to a 20k-point model (model normals
//! from the mesh, its kd-tree built once) from an 8° / 7 cm error — timed: scan voxel
//! downsampling, scan normals, registration; normals for 100k points; a 5 cm radius query.
//!
//! Run: `cargo bench -p cairn-skills --bench perception`.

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
    let raw = sample_surface(stone.mesh(), 24_000, &mut rng);
    let normals = raw.normals.clone().unwrap_or_default();
    let mut pts: Vec<Point> = raw
        .points
        .iter()
        .zip(&normals)
        .filter(|(_, n)| n.dot(&view) < -0.05)
        .map(|(p, _)| p + view.into_inner() * rng.random_range(-0.01..0.01))
        .collect();
    pts.truncate(12_000);
    let truth = Pose::from_parts(Vector::new(4.0, -1.0, 0.5).into(), Rotation::from_euler_angles(0.3, -0.2, 1.1));
    let scan = PointCloud { points: pts.iter().map(|p| truth * p).collect(), normals: None, labels: None };
    let offset = Pose::from_parts(
        (Vector::new(1.0, 1.0, 0.0).normalize() * 0.07).into(),
        Rotation::from_scaled_axis(Vector::new(0.0, 0.0, 1.0) * 8f64.to_radians()),
    );
    (model, scan, offset * truth.inverse())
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
    let r = point_to_plane(&down, &model, &index, &initial, &params);
    if let Ok(r) = r {
        eprintln!(
            "downsampled scan {} points; ICP {} iterations, fitness {:.3}, rmse {:.4}",
            down.len(),
            r.iterations,
            r.fitness,
            r.rmse
        );
    }
}

criterion_group!(benches, registration);
criterion_main!(benches);

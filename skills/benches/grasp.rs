//! Grasp planning speed on the workload: a procedural boulder placed in a wall course
//! between two neighbours on flat ground, 2000 samples × 10 orientations × 3 openings, the
//! planning cloud at 2 cm voxels; lying at a pick site on open ground. Timed: the planning
//! cloud, detection, the learned classifier's stage alone (grasp images and one batched ONNX
//! Runtime call for every detected hypothesis; the scalars alone, what the shipped model
//! takes), centring every detected grasp between the jaws, and the whole plan with each
//! classifier — the learned one also with the CNN over grasp images as the baseline. The
//! paper: 16.08 s on an 8-thread Xeon E3-1505M.
//!
//! Run: `. .cairn/env && cargo bench -p cairn-skills --bench grasp` (ONNX Runtime from
//! scripts/setup). (Under `cargo test` / nextest, where this runs once as a smoke test in the
//! debug profile, it plans from 200 samples.)

use cairn_drivers::geometry::{Point, Pose, Vector};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::stone::Stone;
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_skills::grasp::cells::PointCells;
use cairn_skills::grasp::centre::{Surroundings, centred};
use cairn_skills::grasp::detect::{DetectParams, detect};
use cairn_skills::grasp::hull::{W6, epsilon, hull};
use cairn_skills::grasp::image::ImageSource;
use cairn_skills::grasp::learned::GraspNet;
use cairn_skills::grasp::plan::{Classifier, Models, PickSite, PlanParams, plan_grasps};
use cairn_skills::grasp::scene::{CloudParams, planning_cloud};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::sync::Arc;

fn stone(seed: u64) -> Stone {
    boulder(format!("g{seed}").parse().unwrap_or_else(|e| panic!("{e}")), seed, &BoulderParams::default())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The lowest point of `s` lies on z = 0 at `xy`.
fn resting(s: &Stone, x: f64, y: f64) -> Pose {
    let low = s.mesh().vertices().iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
    Pose::translation(x, y, -low)
}

fn ground(cx: f64, cy: f64) -> Vec<Point> {
    (0..181)
        .flat_map(|i| (0..181).map(move |k| Point::new(cx - 1.8 + i as f64 * 0.02, cy - 1.8 + k as f64 * 0.02, 0.0)))
        .collect()
}

fn bench(c: &mut Criterion) {
    let g = MachineDescription::heap().unwrap_or_else(|e| panic!("{e}")).gripper;
    let target = stone(11);
    let (left, right) = (stone(12), stone(13));
    let place = resting(&target, 0.0, 0.0);
    let gap = 0.05;
    let side = |s: &Stone| s.extents().y / 2.0;
    let lp = resting(&left, 0.0, side(&target) + side(&left) + gap);
    let rp = resting(&right, 0.0, -(side(&target) + side(&right) + gap));
    let map = ground(0.0, 0.0);
    let neighbours = [(&left, lp), (&right, rp)];
    let pick_pose = resting(&target, 5.0, 2.0);
    let pick_cloud = ground(5.0, 2.0);
    let pick = PickSite { pose: pick_pose, obstacles: &pick_cloud, ground: Some(0.0) };
    let samples = if cfg!(debug_assertions) { 200 } else { 2000 };
    let params = PlanParams { detect: DetectParams { samples, ..DetectParams::default() }, ..PlanParams::default() };
    let cloud = planning_cloud(&target, &place, &map, &neighbours, None, &CloudParams::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut group = c.benchmark_group("grasp_planning");
    group.sample_size(10);
    group.bench_function("planning_cloud", |b| {
        b.iter(|| black_box(planning_cloud(&target, &place, &map, &neighbours, None, &params.cloud)))
    });
    group.bench_function("detection_2000x10x3", |b| {
        b.iter(|| black_box(detect(&cloud.target, &cloud.obstacles, Some(&cloud.forbidden), &g, &params.detect)))
    });
    let net = Arc::new(GraspNet::shipped().unwrap_or_else(|e| panic!("{e}")));
    let learned = PlanParams { classifier: Classifier::Learned(net.clone()), ..params.clone() };
    let cascade = PlanParams { classifier: Classifier::Cascade { net: net.clone(), sieve: 0.1 }, ..params.clone() };
    let d = detect(&cloud.target, &cloud.obstacles, Some(&cloud.forbidden), &g, &params.detect)
        .unwrap_or_else(|e| panic!("{e}"));
    let models = Models::for_hypotheses(&d.kept, &g, params.detect.jaws);
    let cells = PointCells::new(&cloud.target.points).unwrap_or_else(|| panic!("no target points"));
    let src = ImageSource::for_plan(&cloud, &cells, &target, &g);
    // Into a batch kept from call to call, as the classifier keeps one from plan to plan.
    let mut kept = src.batch(&d.kept, |h| models.of(h));
    group.bench_function("grasp_images", |b| {
        b.iter(|| {
            src.fill(&mut kept, &d.kept, |h| models.of(h), true);
            black_box(kept.images.len())
        })
    });
    // The scalars alone, what a model without images takes (the shipped one).
    group.bench_function("grasp_scalars", |b| {
        b.iter(|| {
            src.fill(&mut kept, &d.kept, |h| models.of(h), false);
            black_box(kept.extras.len())
        })
    });
    // Centring between the jaws (a plan centres only its force-closed grasps; here every
    // detected one, for a steady figure).
    let obstacle_cells = PointCells::new(&cloud.obstacles);
    let around = Surroundings {
        target: (&cloud.target.points, &cells),
        obstacles: (&cloud.obstacles, obstacle_cells.as_ref()),
        forbidden: Some(&cloud.forbidden),
        clearance: params.detect.clearance,
    };
    group.bench_function("centring_every_detected", |b| {
        b.iter(|| black_box(d.kept.iter().filter_map(|h| Some(centred(h, models.of(h)?, &around))).count()))
    });
    let batch = src.batch(&d.kept, |h| models.of(h));
    group.bench_function("learned_inference", |b| b.iter(|| black_box(net.probabilities(&batch))));
    group.bench_function("plan_learned", |b| {
        b.iter(|| black_box(plan_grasps(&target, &place, &map, &neighbours, None, &pick, &g, &learned)))
    });
    // The baseline: the CNN over grasp images and the scalars (skills/models/).
    let cnn = Arc::new(GraspNet::from_file(&cnn_model()).unwrap_or_else(|e| panic!("{e}")));
    group.bench_function("learned_inference_cnn", |b| b.iter(|| black_box(cnn.probabilities(&batch))));
    let with_images = PlanParams { classifier: Classifier::Learned(cnn.clone()), ..params.clone() };
    group.bench_function("plan_learned_cnn", |b| {
        b.iter(|| black_box(plan_grasps(&target, &place, &map, &neighbours, None, &pick, &g, &with_images)))
    });
    group.bench_function("plan_cascade", |b| {
        b.iter(|| black_box(plan_grasps(&target, &place, &map, &neighbours, None, &pick, &g, &cascade)))
    });
    group.bench_function("plan_analytic", |b| {
        b.iter(|| black_box(plan_grasps(&target, &place, &map, &neighbours, None, &pick, &g, &params)))
    });
    // The analytic test's hull on an antipodal grasp's wrenches: 4 contacts per jaw on
    // opposite faces, 8-edge cones at mu 0.5, torques over a 0.4 m radius of gyration.
    let wrenches = box_grasp_wrenches();
    // The whole hull (what the epsilon used to cost: the baseline) and the epsilon from the
    // part of it near the origin (what the test runs).
    group.bench_function("wrench_hull_64", |b| b.iter(|| black_box(hull(black_box(&wrenches)).map(|f| f.len()))));
    group.bench_function("wrench_epsilon_64", |b| b.iter(|| black_box(epsilon(black_box(&wrenches)))));
    group.finish();
    // The counts and per-stage times of one plan each, for the record.
    for (name, p) in
        [("learned", &learned), ("learned CNN", &with_images), ("cascade", &cascade), ("analytic", &params)]
    {
        if let Ok(plan) = plan_grasps(&target, &place, &map, &neighbours, None, &pick, &g, p) {
            eprintln!("{name} ({} hypotheses classified):", d.kept.len());
            for s in &plan.stages {
                eprintln!("{:>15}: {:6} in {:?}", s.name, s.count, s.time);
            }
            eprintln!("detection dropped (start collides, foreign, too few, beyond plane): {:?}", plan.dropped);
        }
    }
}

/// The CNN shipped beside the default model.
fn cnn_model() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/grasp_closure_cnn.onnx")
}

fn box_grasp_wrenches() -> Vec<W6> {
    let mut out = Vec::new();
    for (side, ny) in [(0.3, -1.0), (-0.3, 1.0)] {
        for (x, z) in [(-0.1, -0.15), (0.12, -0.1), (-0.08, 0.14), (0.1, 0.12)] {
            let (p, n) = (Vector::new(x, side, z), Vector::new(0.0, ny, 0.0));
            let t1 = n.cross(&Vector::x()).normalize();
            let t2 = n.cross(&t1);
            for e in 0..8 {
                let a = std::f64::consts::TAU * e as f64 / 8.0;
                let f = (n + (t1 * a.cos() + t2 * a.sin()) * 0.5).normalize();
                let tau = p.cross(&f) / 0.4;
                out.push(W6::from_column_slice(&[f.x, f.y, f.z, tau.x, tau.y, tau.z]));
            }
        }
    }
    out
}

criterion_group!(benches, bench);
criterion_main!(benches);

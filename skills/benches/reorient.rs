//! A whole stone plan that needs reorientation (issue target: under 1 s on this machine,
//! grasp planning for both grasps included): the first of the generated scenes (seeds 2–13)
//! whose stone cannot be placed directly, planned at the default settings (2000 samples per
//! grasp plan). Also one direct plan for comparison.
//!
//! Run: `. .cairn/env && cargo bench -p cairn-skills --bench reorient`. (Under `cargo test`
//! in the debug profile, it plans from 200 samples.)

use cairn_drivers::machine::MachineDescription;
use cairn_drivers::scene::{SceneParams, generate};
use cairn_skills::grasp::case::{GraspCase, case_from_scene};
use cairn_skills::grasp::detect::DetectParams;
use cairn_skills::grasp::plan::PlanParams;
use cairn_skills::reorient::{ReorientParams, StonePlan, plan_stone};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

type Seeded = Option<(u64, GraspCase)>;

fn bench(c: &mut Criterion) {
    let m = MachineDescription::heap().unwrap_or_else(|e| panic!("{e}"));
    let samples = if cfg!(debug_assertions) { 200 } else { 2000 };
    let p = ReorientParams {
        grasp: PlanParams { detect: DetectParams { samples, ..DetectParams::default() }, ..PlanParams::default() },
        ..ReorientParams::default()
    };
    // The first seed of each kind, and its case.
    let (mut reorient, mut direct): (Seeded, Seeded) = (None, None);
    // Seeds 2 (reoriented) and 13 (direct) first, as they planned when this was written.
    for seed in [2, 13].into_iter().chain(3..=12) {
        let scene = generate(&SceneParams { seed, ..SceneParams::default() }).unwrap_or_else(|e| panic!("{e}"));
        let Ok(case) = case_from_scene(&scene, None) else { continue };
        match plan_stone(&case, &m, &ReorientParams { seed, ..p.clone() }) {
            Ok(StonePlan::Reorient(_)) if reorient.is_none() => reorient = Some((seed, case)),
            Ok(StonePlan::Direct(_)) if direct.is_none() => direct = Some((seed, case)),
            _ => {}
        }
        if reorient.is_some() && direct.is_some() {
            break;
        }
    }
    let mut g = c.benchmark_group("stone_plan");
    g.sample_size(10);
    for (name, found) in [("reorientation", &reorient), ("direct", &direct)] {
        let Some((seed, case)) = found else {
            eprintln!("no {name} case among seeds 2-13");
            continue;
        };
        let p = ReorientParams { seed: *seed, ..p.clone() };
        g.bench_function(format!("{name}_seed{seed}"), |b| b.iter(|| black_box(plan_stone(case, &m, &p).is_ok())));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

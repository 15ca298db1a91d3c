//! Inverse kinematics and settling speed (issue targets: IK under 5 µs per pose, settling one
//! stone until asleep under 20 ms).
//!
//! Run: `cargo bench -p cairn-skills --bench kinematics`.

use cairn_drivers::format::scenario::Terrain;
use cairn_drivers::geometry::Pose;
use cairn_drivers::machine::{JointState, MachineDescription};
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_skills::kinematics::ArmIk;
use cairn_skills::physics::{SettleParams, settle};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let m = MachineDescription::heap().unwrap_or_else(|e| panic!("{e}"));
    let fk = m.kinematics().unwrap_or_else(|e| panic!("{e}"));
    let ik = ArmIk::new(&m).unwrap_or_else(|e| panic!("{e}"));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let limits = fk.limits();
    // Reachable poses: FK of random states within the limits.
    let poses: Vec<Pose> = (0..1000)
        .map(|_| {
            let q: Vec<f64> = limits
                .iter()
                .map(|l| {
                    let [lo, hi] = l.unwrap_or([-3.1, 3.1]);
                    rng.random_range(lo + 0.02..hi - 0.02)
                })
                .collect();
            fk.tcp_pose(&JointState(q)).unwrap_or_else(|e| panic!("{e}"))
        })
        .collect();
    let mut g = c.benchmark_group("kinematics");
    g.bench_function("ik_first_solution_per_pose", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % poses.len();
            black_box(ik.first(&poses[i]))
        })
    });
    g.bench_function("ik_all_solutions_per_pose", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % poses.len();
            black_box(ik.solve(&poses[i]))
        })
    });
    g.bench_function("fk_tcp_per_pose", |b| {
        let q = JointState(vec![0.3, -0.4, 1.2, 0.6, 0.8, 0.1, 0.5]);
        b.iter(|| black_box(fk.tcp_pose(&q)))
    });
    let stone = boulder("b".parse().unwrap_or_else(|e| panic!("{e}")), 4, &BoulderParams::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let flat = Terrain::Flat { height: 0.0 };
    let low = stone.mesh().vertices().iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
    let release = Pose::translation(0.0, 0.0, 0.05 - low);
    g.sample_size(20);
    g.bench_function("settle_one_stone", |b| {
        b.iter(|| black_box(settle(&stone, &release, &flat, &[], &SettleParams::default())))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! The simulator's speed and the wire's throughput.
//!
//! - `sim_step_10_stones`: one 240 Hz physics step of the simulated machine among ten
//!   boulders of a generated dump (awake, just dropped), and settled (asleep);
//! - `cloud_100k_encode` / `_decode`: a 100k-point PointCloud2 to CDR bytes and back;
//! - then, printed: joint states at 50 Hz and a 100k-point cloud at 10 Hz over a loopback zenoh
//!   session for 5 s, with latency percentiles (send to receive, same process).
//!
//! Run: `cargo bench -p cairn-drivers --bench sim`.

use cairn_drivers::geometry::Point;
use cairn_drivers::link::{LinkConfig, free_loopback_endpoint};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::scene::{SceneParams, generate};
use cairn_drivers::sim::machine::SimMachine;
use cairn_drivers::sim::{carry_pose, world::PHYSICS_DT, world_stones};
use cairn_drivers::wire::ros::{Header, JointState, PointCloud2};
use cairn_drivers::wire::{decode, encode};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;

fn machine_among_ten() -> SimMachine {
    let scene =
        generate(&SceneParams { seed: 3, course_stones: 1, extra_loose: 9, prebuilt: false, ..SceneParams::default() })
            .unwrap_or_else(|e| panic!("{e}"));
    let stones = world_stones(&scene.scenario.world, &scene.catalog).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(stones.len(), 10);
    SimMachine::new(
        MachineDescription::heap().unwrap_or_else(|e| panic!("{e}")),
        carry_pose(),
        &Default::default(),
        &stones,
        PHYSICS_DT,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn sim(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim_step_10_stones");
    let mut m = machine_among_ten();
    let mut t = 0.0;
    let mut said = Vec::new();
    g.bench_function("awake", |b| {
        b.iter(|| {
            // Re-drop now and then so that the stones stay awake.
            t += PHYSICS_DT;
            m.step(t, false, &mut said);
        })
    });
    let mut m = machine_among_ten();
    for k in 0..(20.0 / PHYSICS_DT) as usize {
        m.step(k as f64 * PHYSICS_DT, false, &mut said);
    }
    let mut t = 20.0;
    g.bench_function("settled", |b| {
        b.iter(|| {
            t += PHYSICS_DT;
            m.step(t, false, &mut said);
        })
    });
    g.finish();
}

fn cloud(c: &mut Criterion) {
    let pts: Vec<Point> = (0..100_000).map(|i| Point::new(i as f64 * 1e-4, (i % 7) as f64, 0.5)).collect();
    let msg = PointCloud2::from_points(Header::new(1.0, "arm"), &pts);
    let bytes = encode(&msg);
    c.bench_function("cloud_100k_encode", |b| b.iter(|| encode(black_box(&msg)).len()));
    c.bench_function("cloud_100k_decode", |b| {
        b.iter(|| decode::<PointCloud2>(black_box(&bytes)).map(|m| m.data.len()))
    });
}

/// Streams for 5 s over loopback and prints latency percentiles per stream.
fn loopback() {
    let ep = free_loopback_endpoint().unwrap_or_else(|e| panic!("{e}"));
    let a = LinkConfig::listening(&ep).open().unwrap_or_else(|e| panic!("{e}"));
    let b = LinkConfig::connecting(&ep).open().unwrap_or_else(|e| panic!("{e}"));
    let start = Instant::now();
    let lat: Arc<Mutex<[Vec<f64>; 2]>> = Arc::new(Mutex::new([Vec::new(), Vec::new()]));
    let mut subs = Vec::new();
    for (k, key) in ["bench/joints", "bench/cloud"].into_iter().enumerate() {
        let l = lat.clone();
        subs.push(
            b.declare_subscriber(key)
                .callback(move |s| {
                    let bytes = s.payload().to_bytes();
                    let sent = if k == 0 {
                        decode::<JointState>(&bytes).map(|m| m.header.stamp.as_secs()).ok()
                    } else {
                        decode::<PointCloud2>(&bytes).map(|m| m.header.stamp.as_secs()).ok()
                    };
                    if let (Some(t), Ok(mut l)) = (sent, l.lock()) {
                        l[k].push(start.elapsed().as_secs_f64() - t);
                    }
                })
                .wait()
                .unwrap_or_else(|e| panic!("{e}")),
        );
    }
    std::thread::sleep(Duration::from_millis(500));
    let joints = a.declare_publisher("bench/joints").wait().unwrap_or_else(|e| panic!("{e}"));
    let clouds = a
        .declare_publisher("bench/cloud")
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    let pts: Vec<Point> = (0..100_000).map(|i| Point::new(i as f64 * 1e-4, (i % 7) as f64, 0.5)).collect();
    let names: Vec<String> =
        ["turn", "boom", "dipper", "tele", "ee_pitch", "ee_roll", "ee_yaw"].map(String::from).to_vec();
    for tick in 0..250 {
        let due = Duration::from_millis(500 + 20 * tick);
        if let Some(w) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(w);
        }
        let now = start.elapsed().as_secs_f64();
        let js = JointState {
            header: Header::new(now, "base"),
            name: names.clone(),
            position: vec![0.1; 7],
            ..Default::default()
        };
        let _ = joints.put(encode(&js)).wait();
        if tick % 5 == 0 {
            let now = start.elapsed().as_secs_f64();
            let _ = clouds.put(encode(&PointCloud2::from_points(Header::new(now, "arm"), &pts))).wait();
        }
    }
    std::thread::sleep(Duration::from_millis(500));
    let l = lat.lock().map(|l| l.clone()).unwrap_or_default();
    for (name, sent, mut v) in [("joint states 50 Hz", 250, l[0].clone()), ("100k cloud 10 Hz", 50, l[1].clone())] {
        v.sort_by(f64::total_cmp);
        let p = |q: f64| v.get(((v.len() as f64 - 1.0) * q).round() as usize).map_or(f64::NAN, |x| x * 1e3);
        eprintln!(
            "loopback {name}: {}/{sent} received; latency p50 {:.2} ms, p90 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            v.len(),
            p(0.5),
            p(0.9),
            p(0.99),
            p(1.0)
        );
    }
}

fn all(c: &mut Criterion) {
    sim(c);
    cloud(c);
    loopback();
}

criterion_group!(benches, all);
criterion_main!(benches);

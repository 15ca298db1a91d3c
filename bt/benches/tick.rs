//! Tick overhead and loading, on the trees BehaviorTree.CPP 4.10 was measured on (release,
//! static, trees created from XML, `tickExactlyOnce` in a loop): about 215, 185 and 280 ns
//! per node-tick, and 2.4 ms to create a 1000-node tree, on this kind of machine.
//!
//! Run: `cargo bench -p cairn-bt --bench tick`. Criterion reports node-ticks per second as
//! throughput; ns per node-tick = 1e9 / that figure.

use cairn_bt::{ManualClock, Registry, Status, Tree, TreeFile};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::sync::Arc;

fn build(yaml: &str, reg: &Registry) -> Tree {
    let f = TreeFile::parse(yaml, "bench.yaml", reg).unwrap_or_else(|e| panic!("{e}"));
    f.build(reg, None, Arc::new(ManualClock::at(0.0))).unwrap_or_else(|e| panic!("{e}"))
}

/// A Sequence of `n` synchronous always-success actions.
pub fn sequence_yaml(n: usize) -> String {
    let mut y = String::from("trees:\n  T:\n    root:\n      Sequence:\n");
    for _ in 0..n {
        y += "        - AlwaysSuccess\n";
    }
    y
}

/// A `depth`-deep nest of ReactiveSequences, each an AlwaysSuccess then the next level, over
/// a leaf that stays Running.
pub fn reactive_nest_yaml(depth: usize) -> String {
    fn nest(depth: usize, indent: usize) -> String {
        if depth == 0 {
            return "TestAction: {results: [running]}\n".to_owned();
        }
        let pad = " ".repeat(indent + 2);
        format!("ReactiveSequence:\n{pad}- AlwaysSuccess\n{pad}- {}", nest(depth - 1, indent + 4))
    }
    format!("trees:\n  T:\n    root:\n      {}", nest(depth, 6))
}

/// A Parallel (success_count -1) of `n` synchronous always-success actions.
pub fn parallel_yaml(n: usize) -> String {
    let mut y =
        String::from("trees:\n  T:\n    root:\n      Parallel:\n        success_count: -1\n        children:\n");
    for _ in 0..n {
        y += "          - AlwaysSuccess\n";
    }
    y
}

fn ticks(c: &mut Criterion) {
    let reg = Registry::new();
    let cases = [
        ("sequence_1000", sequence_yaml(1000), 1001u64, Status::Success),
        ("reactive_nest_10", reactive_nest_yaml(10), 21, Status::Running),
        ("parallel_100", parallel_yaml(100), 101, Status::Success),
    ];
    let mut g = c.benchmark_group("node_tick");
    for (name, yaml, node_ticks, want) in cases {
        let mut tree = build(&yaml, &reg);
        let before: u64 = tree.nodes().map(|n| n.ticks).sum();
        assert_eq!(tree.tick_once().ok(), Some(want));
        let after: u64 = tree.nodes().map(|n| n.ticks).sum();
        assert_eq!(after - before, node_ticks, "{name}: node-ticks per tick");
        g.throughput(Throughput::Elements(node_ticks));
        g.bench_function(name, |b| b.iter(|| black_box(tree.tick_once().ok())));
    }
    g.finish();
}

fn load(c: &mut Criterion) {
    let reg = Registry::new();
    let yaml = sequence_yaml(999);
    c.bench_function("load_validate_build_1000_nodes", |b| {
        b.iter(|| {
            let f = TreeFile::parse(black_box(&yaml), "bench.yaml", &reg).ok();
            f.and_then(|f| f.build(&reg, None, Arc::new(ManualClock::at(0.0))).ok()).map(|t| t.len())
        })
    });
}

fn parse_only(c: &mut Criterion) {
    let reg = Registry::new();
    let yaml = sequence_yaml(999);
    c.bench_function("load_validate_1000_nodes", |b| {
        b.iter(|| TreeFile::parse(black_box(&yaml), "bench.yaml", &reg).map(|f| f.node_count()).ok())
    });
}

fn yaml_only(c: &mut Criterion) {
    let yaml = sequence_yaml(999);
    c.bench_function("load_yaml_only_1000_nodes", |b| b.iter(|| cairn_bt::yaml::parse(black_box(&yaml)).is_ok()));
    c.bench_function("load_granit_events_1000_nodes", |b| {
        b.iter(|| serde_saphyr::granit_parser::Parser::new_from_str(black_box(&yaml)).count())
    });
    c.bench_function("load_serde_saphyr_json_value_1000_nodes", |b| {
        b.iter(|| serde_saphyr::from_str::<serde_json::Value>(black_box(&yaml)).is_ok())
    });
}

criterion_group!(benches, ticks, load, parse_only, yaml_only);
criterion_main!(benches);

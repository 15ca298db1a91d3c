//! Ticks the benchmark trees many times and checks their results: a fixed workload for
//! instruction counts (`valgrind --tool=callgrind`), which unlike wall time are repeatable on
//! a shared machine. `cargo run --release -p cairn-bt --example tick_nest -- 20000`

use cairn_bt::{ManualClock, Registry, Status, TreeFile};
use std::sync::Arc;

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(20_000);
    fn nest(depth: usize, indent: usize) -> String {
        if depth == 0 {
            return "TestAction: {results: [running]}\n".to_owned();
        }
        let pad = " ".repeat(indent + 2);
        format!("ReactiveSequence:\n{pad}- AlwaysSuccess\n{pad}- {}", nest(depth - 1, indent + 4))
    }
    let reg = Registry::new();
    let yaml = format!("trees:\n  T:\n    root:\n      {}", nest(10, 6));
    let file = TreeFile::parse(&yaml, "nest.yaml", &reg).unwrap_or_else(|e| panic!("{e}"));
    let mut tree = file.build(&reg, None, Arc::new(ManualClock::at(0.0))).unwrap_or_else(|e| panic!("{e}"));
    for _ in 0..n {
        assert_eq!(tree.tick_once().ok(), Some(Status::Running));
    }
    let node_ticks: u64 = tree.nodes().map(|x| x.ticks).sum();
    assert_eq!(node_ticks, 21 * n as u64);
    println!("{n} ticks, {node_ticks} node-ticks");
}

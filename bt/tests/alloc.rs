//! Ticking a running tree allocates nothing: counted by a global allocator wrapper.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use cairn_bt::{ManualClock, Registry, TreeFile};
use std::sync::Arc;

fn tree(yaml: &str) -> cairn_bt::Tree {
    let reg = Registry::new();
    let f = TreeFile::parse(yaml, "alloc.yaml", &reg).unwrap();
    f.build(&reg, None, Arc::new(ManualClock::at(0.0))).unwrap()
}

#[test]
fn ticking_allocates_nothing() {
    let mut trees = vec![
        tree(&format!("trees:\n  T:\n    root:\n      Sequence:\n{}", "        - AlwaysSuccess\n".repeat(1000))),
        tree(
            "trees:\n  T:\n    root:\n      ReactiveSequence:\n        - TestCondition: {results: [success]}\n        - Parallel:\n            - TestAction: {results: [running]}\n            - Retry: {num_attempts: -1, child: AlwaysFailure}\n            - Timeout: {seconds: 1000, child: {TestAction: {results: [running]}}}\n            - Repeat: {num_cycles: -1, child: {Sleep: {seconds: 0.0}}}\n",
        ),
        tree(
            "trees:\n  T:\n    root:\n      Parallel:\n        success_count: -1\n        children:\n          - SequenceWithMemory: [AlwaysSuccess, AlwaysSuccess]\n          - Fallback: [AlwaysFailure, AlwaysSuccess]\n          - Delay: {seconds: 0.5, child: AlwaysSuccess}\n          - RunOnce: {child: AlwaysSuccess}\n          - Inverter: [AlwaysFailure]\n",
        ),
    ];
    for t in &mut trees {
        for _ in 0..3 {
            t.tick_once().unwrap(); // warm up: scripts parsed, first starts made
        }
    }
    let info = allocation_counter::measure(|| {
        for t in &mut trees {
            for _ in 0..100 {
                let _ = t.tick_once();
            }
        }
    });
    assert_eq!(info.count_total, 0, "{info:?}");
}

#[test]
fn the_counter_sees_allocations() {
    // So that the test above cannot pass by counting nothing.
    let info = allocation_counter::measure(|| {
        std::hint::black_box(vec![0u8; 64]);
    });
    assert!(info.count_total >= 1);
    let mut t = tree("trees:\n  T:\n    root:\n      TestAction: {results: [running]}\n");
    // The first tick of a TestAction parses its script: that allocates, and is seen.
    let info = allocation_counter::measure(|| {
        let _ = t.tick_once();
    });
    assert!(info.count_total >= 1);
}

//! cairn-bt's integration tests: conformance with BehaviorTree.CPP 4 (one file per node
//! type, tick by tick), loading and validation, async actions and the runner.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

mod conformance;
mod loading;
mod runtime;
mod substitution;

use cairn_bt::{ManualClock, Registry, Status, Tree, TreeFile};
use std::sync::Arc;

/// A tree under test, on a clock the test moves.
pub struct Harness {
    /// The tree.
    pub tree: Tree,
    /// Its clock.
    pub clock: ManualClock,
}

/// Builds the only (or main) tree of `yaml` with the built-in and test nodes.
pub fn harness(yaml: &str) -> Harness {
    harness_with(yaml, &Registry::new())
}

/// As [`harness`], with a given registry.
pub fn harness_with(yaml: &str, reg: &Registry) -> Harness {
    let file = TreeFile::parse(yaml, "test.yaml", reg).unwrap_or_else(|e| panic!("{e}"));
    let clock = ManualClock::at(0.0);
    let tree = file.build(reg, None, Arc::new(clock.clone())).unwrap_or_else(|e| panic!("{e}"));
    Harness { tree, clock }
}

/// A one-tree file with `root` as its root node (YAML, indented by 6).
pub fn one(root: &str) -> String {
    let body: String = root.lines().map(|l| format!("      {l}\n")).collect();
    format!("trees:\n  T:\n    root:\n{body}")
}

impl Harness {
    /// Ticks once.
    pub fn tick(&mut self) -> Status {
        self.tree.tick_once().unwrap_or_else(|e| panic!("{e}"))
    }
    /// Status of the node at `path`.
    pub fn status(&self, path: &str) -> Status {
        self.info(path).0
    }
    /// Times the node at `path` was ticked.
    pub fn ticks(&self, path: &str) -> u64 {
        self.info(path).1
    }
    /// Times the node at `path` was halted while running.
    pub fn halts(&self, path: &str) -> u64 {
        self.info(path).2
    }
    fn info(&self, path: &str) -> (Status, u64, u64) {
        let n = self.tree.node(path).unwrap_or_else(|| {
            let all: Vec<String> = self.tree.nodes().map(|n| n.path.to_owned()).collect();
            panic!("no node `{path}`; nodes: {all:?}")
        });
        (n.status, n.ticks, n.halts)
    }
    /// Moves the clock forward.
    pub fn advance(&self, dt: f64) {
        self.clock.advance(dt);
    }
}

//! Conformance with BehaviorTree.CPP 4, tick by tick, one file per node type. Each test
//! states the BT.CPP behaviour it pins (from its `gtest_*.cpp` and `controls/*.cpp`).

mod decorators;
mod fallback;
mod leaves;
mod parallel;
mod parallel_all;
mod reactive_fallback;
mod reactive_sequence;
mod run_once;
mod sequence;
mod sequence_with_memory;
mod subtree;
mod timing;

//! Conformance with BehaviorTree.CPP 4, tick by tick, one file per node type. Each test
//! states the BT.CPP behaviour it pins (from its `gtest_*.cpp` and `controls/*.cpp`).

mod always;
mod delay;
mod fallback;
mod force;
mod inverter;
mod keep_running;
mod parallel;
mod parallel_all;
mod reactive_fallback;
mod reactive_sequence;
mod repeat;
mod retry;
mod run_once;
mod sequence;
mod sequence_with_memory;
mod set_blackboard;
mod sleep;
mod subtree;
mod test_nodes;
mod timeout;

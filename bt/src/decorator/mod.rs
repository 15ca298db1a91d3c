//! Decorators: nodes with exactly one child. One file per node type; each has `info()` and
//! `tick()`. Semantics follow BehaviorTree.CPP 4 (`decorators/*.cpp`); time is in seconds of
//! the tree's clock.

pub(crate) mod delay;
pub(crate) mod force;
pub(crate) mod inverter;
pub(crate) mod keep_running;
pub(crate) mod loop_list;
pub(crate) mod loop_range;
pub(crate) mod looping;
pub(crate) mod precondition;
pub(crate) mod repeat;
pub(crate) mod retry;
pub(crate) mod run_once;
pub(crate) mod subtree;
pub(crate) mod timeout;

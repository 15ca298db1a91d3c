//! Controls: nodes with one or more children. One file per node type; each has `info()`
//! (its manifest) and `tick()`. Semantics follow BehaviorTree.CPP 4 (`controls/*.cpp`), and
//! `tests/conformance/` pins them tick by tick.

pub(crate) mod async_fallback;
pub(crate) mod async_sequence;
pub(crate) mod fallback;
pub(crate) mod if_then_else;
pub(crate) mod ordered;
pub(crate) mod parallel;
pub(crate) mod parallel_all;
pub(crate) mod reactive;
pub(crate) mod reactive_fallback;
pub(crate) mod reactive_sequence;
pub(crate) mod sequence;
pub(crate) mod sequence_with_memory;
pub(crate) mod switch;
pub(crate) mod while_do_else;

//! Conformance with BehaviorTree.CPP 4, tick by tick, one file per node type (and one for
//! the condition attributes). Each test states the BT.CPP behaviour it pins.

mod always;
mod async_fallback;
mod async_sequence;
mod conditions;
mod delay;
mod fallback;
mod force;
mod if_then_else;
mod inverter;
mod keep_running;
mod loop_list;
mod loop_range;
mod parallel;
mod parallel_all;
mod precondition;
mod reactive_fallback;
mod reactive_sequence;
mod repeat;
mod retry;
mod run_once;
mod script;
mod sequence;
mod sequence_with_memory;
mod set_blackboard;
mod sleep;
mod subtree;
mod switch;
mod test_nodes;
mod timeout;
mod unset_blackboard;
mod while_do_else;

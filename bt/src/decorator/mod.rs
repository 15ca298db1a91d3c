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

/// The state of Delay and Timeout: a duration port and the deadline of the current run.
#[derive(Debug, Clone)]
pub(crate) struct Deadline {
    pub seconds: crate::port::Input<f64>,
    pub deadline: Option<f64>,
}

impl Deadline {
    pub(crate) fn new(b: &crate::registry::Build<'_>) -> Result<Deadline, String> {
        Ok(Deadline { seconds: b.input("seconds")?, deadline: None })
    }
}

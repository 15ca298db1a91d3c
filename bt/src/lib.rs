//! # cairn-bt: the behaviour-tree engine
//!
//! Knows nothing of excavators. The engine itself (YAML trees, the BehaviorTree.CPP 4 node
//! set, async actions, `validate` and `tick`) is built by the behaviour-tree issues; this
//! crate holds its place in the workspace so that the dependency direction
//! `cairn → skills → drivers, bt` is fixed from the start.

/// The status a node returns when ticked, as in BehaviorTree.CPP 4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// Not started, or reset after finishing or being halted.
    Idle,
    /// Started and not yet finished.
    Running,
    /// Finished and succeeded.
    Success,
    /// Finished and failed.
    Failure,
    /// Not executed because a precondition said so.
    Skipped,
}

impl Status {
    /// Whether the status is Success or Failure.
    pub fn is_completed(self) -> bool {
        matches!(self, Status::Success | Status::Failure)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn completed_statuses() {
        assert!(Status::Success.is_completed());
        assert!(Status::Failure.is_completed());
        assert!(!Status::Running.is_completed());
        assert!(!Status::Skipped.is_completed());
    }
}

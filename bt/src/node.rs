//! What a leaf node is: a synchronous action (returns Success or Failure in one tick) or a
//! stateful asynchronous one (`on_start`, `on_running`, `on_halted`). The engine owns every
//! status change: it calls `on_start` when the node is ticked from Idle, `on_running` while
//! it runs, and `on_halted` exactly once when a running node is halted. A node never returns
//! Idle. Rust futures and worker threads are adapters over the stateful kind
//! ([`crate::action::future`], [`crate::action::worker`]).

use crate::blackboard::Blackboard;
use crate::status::Status;
use crate::wake::WakeSignal;

/// A leaf's failure to run at all (a port it cannot read, a broken invariant). It stops the
/// tick with a [`crate::RuntimeError`] naming the node. A skill that merely fails returns
/// `Ok(Status::Failure)` instead.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct NodeError(pub String);

/// What a leaf's callbacks return.
pub type NodeResult = Result<Status, NodeError>;

/// What a leaf sees while it is ticked: the blackboard, the clock, the wake-up signal.
pub struct Ctx<'a> {
    pub(crate) bb: &'a mut Blackboard,
    pub(crate) now: f64,
    pub(crate) wake: &'a WakeSignal,
    pub(crate) wake_at: &'a mut Option<f64>,
}

impl<'a> Ctx<'a> {
    /// A context over parts (for testing a leaf without a tree).
    pub fn new(bb: &'a mut Blackboard, now: f64, wake: &'a WakeSignal, wake_at: &'a mut Option<f64>) -> Self {
        Ctx { bb, now, wake, wake_at }
    }

    /// The tree's clock reading at the start of this tick, seconds.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// The blackboard.
    pub fn blackboard(&self) -> &Blackboard {
        self.bb
    }

    /// The blackboard, to write.
    pub fn blackboard_mut(&mut self) -> &mut Blackboard {
        self.bb
    }

    /// Asks for the next tick to come at once.
    pub fn request_tick(&self) {
        self.wake.raise();
    }

    /// Asks for a tick no later than clock time `t` (a deadline, e.g. of a Sleep).
    pub fn wake_at(&mut self, t: f64) {
        *self.wake_at = Some(self.wake_at.map_or(t, |w| w.min(t)));
    }

    /// The wake-up signal, for threads and futures that finish later.
    pub fn wake_signal(&self) -> WakeSignal {
        self.wake.clone()
    }
}

/// An action or condition that completes in one tick: Success or Failure (Running is an error).
pub trait SyncAction: Send {
    /// Does the work.
    fn tick(&mut self, ctx: &mut Ctx<'_>) -> NodeResult;
}

impl<F: FnMut(&mut Ctx<'_>) -> NodeResult + Send> SyncAction for F {
    fn tick(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        self(ctx)
    }
}

/// An action that runs over several ticks.
pub trait StatefulAction: Send {
    /// Ticked from Idle: start the work. Return Running to continue, or finish at once.
    fn on_start(&mut self, ctx: &mut Ctx<'_>) -> NodeResult;
    /// Ticked while Running.
    fn on_running(&mut self, ctx: &mut Ctx<'_>) -> NodeResult;
    /// Halted while Running: stop the work. Called exactly once per halt.
    fn on_halted(&mut self, ctx: &mut Ctx<'_>);
}

/// A built leaf, as the engine drives it.
pub enum Leaf {
    /// Completes in one tick.
    Sync(Box<dyn SyncAction>),
    /// Runs over several ticks.
    Stateful(Box<dyn StatefulAction>),
}

impl Leaf {
    /// A synchronous leaf.
    pub fn sync(a: impl SyncAction + 'static) -> Self {
        Leaf::Sync(Box::new(a))
    }
    /// A stateful leaf.
    pub fn stateful(a: impl StatefulAction + 'static) -> Self {
        Leaf::Stateful(Box::new(a))
    }
}

//! Long computation off the tick: the node returns Running while a worker thread computes
//! (grasp planning can take a second), and a halt cancels the job cooperatively.
//!
//! ```
//! use cairn_bt::action::worker::Worker;
//! use cairn_bt::{Leaf, Status};
//!
//! // Sum 1..=n on a thread; the job polls `cancel` to stop early when halted.
//! let leaf = Leaf::stateful(Worker::new(
//!     |_ctx| Ok(Box::new(|cancel: &cairn_bt::action::worker::Cancel| {
//!         (1..=1000u64).take_while(|_| !cancel.is_cancelled()).sum::<u64>()
//!     })),
//!     |_ctx, sum| Ok(if sum == 500_500 { Status::Success } else { Status::Failure }),
//! ));
//! # drop(leaf);
//! ```

use crate::node::{Ctx, NodeError, NodeResult, StatefulAction};
use crate::status::Status;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Set when the node is halted; jobs should poll it and return early.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// Whether the job should stop.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }
}

/// A job: runs on the worker thread.
pub type Job<T> = Box<dyn FnOnce(&Cancel) -> T + Send>;

type Start<T> = Box<dyn FnMut(&mut Ctx<'_>) -> Result<Job<T>, NodeError> + Send>;
type Finish<T> = Box<dyn FnMut(&mut Ctx<'_>, T) -> NodeResult + Send>;

/// A stateful action that runs a job on a thread: `start` reads the ports and makes the job,
/// `finish` writes the result and decides the status.
pub struct Worker<T: Send + 'static> {
    start: Start<T>,
    finish: Finish<T>,
    running: Option<(Cancel, Arc<Mutex<Option<T>>>)>,
}

impl<T: Send + 'static> Worker<T> {
    /// A worker action.
    pub fn new(
        start: impl FnMut(&mut Ctx<'_>) -> Result<Job<T>, NodeError> + Send + 'static,
        finish: impl FnMut(&mut Ctx<'_>, T) -> NodeResult + Send + 'static,
    ) -> Self {
        Worker { start: Box::new(start), finish: Box::new(finish), running: None }
    }

    fn poll(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        let done = match &self.running {
            Some((_, slot)) => slot.lock().map_err(|_| NodeError("worker thread panicked".into()))?.take(),
            None => return Err(NodeError("worker is not running".into())),
        };
        match done {
            Some(v) => {
                self.running = None;
                (self.finish)(ctx, v)
            }
            None => Ok(Status::Running),
        }
    }
}

impl<T: Send + 'static> StatefulAction for Worker<T> {
    fn on_start(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        let job = (self.start)(ctx)?;
        let cancel = Cancel::default();
        let slot = Arc::new(Mutex::new(None));
        let (c, s, wake) = (cancel.clone(), slot.clone(), ctx.wake_signal());
        std::thread::Builder::new()
            .name("cairn-bt-worker".into())
            .spawn(move || {
                let v = job(&c);
                if !c.is_cancelled() {
                    if let Ok(mut g) = s.lock() {
                        *g = Some(v);
                    }
                    wake.raise();
                }
            })
            .map_err(|e| NodeError(format!("cannot start a worker thread: {e}")))?;
        self.running = Some((cancel, slot));
        self.poll(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        self.poll(ctx)
    }

    fn on_halted(&mut self, _ctx: &mut Ctx<'_>) {
        if let Some((cancel, _)) = self.running.take() {
            cancel.0.store(true, Ordering::Release);
        }
    }
}

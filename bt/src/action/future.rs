//! Async actions written as Rust futures: the engine polls the future once per tick, its
//! waker asks for the next tick, and a halt drops (cancels) it.
//!
//! ```
//! use cairn_bt::action::future::FutureAction;
//! use cairn_bt::{Leaf, Status};
//!
//! let leaf = Leaf::stateful(FutureAction::new(|_ctx| Ok(Box::pin(async { Ok(Status::Success) }))));
//! # drop(leaf);
//! ```

use crate::node::{Ctx, NodeError, NodeResult, StatefulAction};
use crate::status::Status;
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll, Waker};

/// A boxed future yielding a node result.
pub type NodeFuture = Pin<Box<dyn Future<Output = NodeResult> + Send>>;

type Make = Box<dyn FnMut(&mut Ctx<'_>) -> Result<NodeFuture, NodeError> + Send>;

/// A stateful action driven by a future made at start.
pub struct FutureAction {
    make: Make,
    running: Option<(NodeFuture, Waker)>,
}

impl FutureAction {
    /// An action whose run is the future `make` returns (it may read ports first).
    pub fn new(make: impl FnMut(&mut Ctx<'_>) -> Result<NodeFuture, NodeError> + Send + 'static) -> Self {
        FutureAction { make: Box::new(make), running: None }
    }

    fn poll(&mut self) -> NodeResult {
        let Some((fut, waker)) = &mut self.running else {
            return Err(NodeError("future is not running".into()));
        };
        let mut cx = Context::from_waker(waker);
        match fut.as_mut().poll(&mut cx) {
            Poll::Ready(r) => {
                self.running = None;
                r
            }
            Poll::Pending => Ok(Status::Running),
        }
    }
}

impl StatefulAction for FutureAction {
    fn on_start(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        let fut = (self.make)(ctx)?;
        let waker = Waker::from(Arc::new(ctx.wake_signal()));
        self.running = Some((fut, waker));
        self.poll()
    }
    fn on_running(&mut self, _ctx: &mut Ctx<'_>) -> NodeResult {
        self.poll()
    }
    fn on_halted(&mut self, _ctx: &mut Ctx<'_>) {
        self.running = None;
    }
}

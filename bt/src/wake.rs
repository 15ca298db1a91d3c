//! The wake-up signal: a node (a finished worker, a woken future, a loop that yielded) asks
//! for the next tick to come now rather than at the next period.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

/// A shareable "tick me now" flag with a condition variable for the runner to wait on.
#[derive(Debug, Clone, Default)]
pub struct WakeSignal {
    inner: Arc<(AtomicBool, Mutex<()>, Condvar)>,
}

impl WakeSignal {
    /// Asks for an immediate tick.
    pub fn raise(&self) {
        let (flag, m, cv) = &*self.inner;
        flag.store(true, Ordering::Release);
        let _guard = m.lock();
        cv.notify_all();
    }

    /// Whether a tick was asked for.
    pub fn is_raised(&self) -> bool {
        self.inner.0.load(Ordering::Acquire)
    }

    /// Clears the flag, returning whether it was raised.
    pub fn take(&self) -> bool {
        self.inner.0.swap(false, Ordering::AcqRel)
    }

    /// Waits up to `d` for the signal.
    pub fn wait_timeout(&self, d: Duration) {
        let (flag, m, cv) = &*self.inner;
        let Ok(guard) = m.lock() else { return };
        if flag.load(Ordering::Acquire) {
            return;
        }
        let _ = cv.wait_timeout_while(guard, d, |_| !flag.load(Ordering::Acquire));
    }
}

impl std::task::Wake for WakeSignal {
    fn wake(self: Arc<Self>) {
        self.raise();
    }
    fn wake_by_ref(self: &Arc<Self>) {
        self.raise();
    }
}

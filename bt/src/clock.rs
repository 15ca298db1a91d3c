//! The clock the engine asks for time. Wall time by default; in simulation, time fed from
//! outside (a driver's clock key), so that Timeout, Delay and Sleep follow simulated time.

use crate::wake::WakeSignal;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// A monotonic clock in seconds.
pub trait Clock: Send + Sync {
    /// Seconds since the clock's epoch.
    fn now(&self) -> f64;
    /// Blocks until `now() >= t` or `wake` is raised, whichever comes first.
    fn wait_until(&self, t: f64, wake: &WakeSignal);
}

/// Wall time since the clock was made.
#[derive(Debug, Clone)]
pub struct WallClock {
    start: Instant,
}

impl Default for WallClock {
    fn default() -> Self {
        WallClock { start: Instant::now() }
    }
}

impl Clock for WallClock {
    fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
    fn wait_until(&self, t: f64, wake: &WakeSignal) {
        let dt = t - self.now();
        if dt > 0.0 {
            wake.wait_timeout(Duration::from_secs_f64(dt));
        }
    }
}

/// Time set from outside: a simulator's clock, or a test's.
#[derive(Debug, Clone, Default)]
pub struct ManualClock {
    inner: Arc<(Mutex<f64>, Condvar)>,
}

impl ManualClock {
    /// A clock at `t` seconds.
    pub fn at(t: f64) -> Self {
        let c = ManualClock::default();
        c.set(t);
        c
    }

    /// Sets the time (it never goes back: an earlier `t` is ignored).
    pub fn set(&self, t: f64) {
        let (m, cv) = &*self.inner;
        if let Ok(mut now) = m.lock()
            && t > *now
        {
            *now = t;
        }
        cv.notify_all();
    }

    /// Moves time forward by `dt` seconds.
    pub fn advance(&self, dt: f64) {
        let t = self.now() + dt.max(0.0);
        self.set(t);
    }
}

impl Clock for ManualClock {
    fn now(&self) -> f64 {
        self.inner.0.lock().map_or(0.0, |t| *t)
    }
    fn wait_until(&self, t: f64, wake: &WakeSignal) {
        let (m, cv) = &*self.inner;
        let Ok(mut now) = m.lock() else { return };
        while *now < t && !wake.is_raised() {
            match cv.wait_timeout(now, Duration::from_millis(2)) {
                Ok((g, _)) => now = g,
                Err(_) => return,
            }
        }
    }
}

//! Ground truth from the simulator, for evaluation only: the report's pose errors and the
//! standing check read it; no skill does.

use cairn_drivers::geometry::Pose;
use cairn_drivers::link::{Session, Wait};
use cairn_drivers::wire::keys::Keys;
use cairn_drivers::wire::messages::{Truth, decode_versioned};
use std::sync::{Arc, Mutex};

/// The latest truth the simulator published.
pub struct TruthWatch {
    latest: Arc<Mutex<Option<Truth>>>,
    _sub: cairn_drivers::link::Subscriber,
}

impl TruthWatch {
    /// Subscribes to `machine`'s truth key.
    pub fn new(session: &Session, machine: &str) -> Result<TruthWatch, String> {
        let keys = Keys::new(machine).map_err(|e| e.to_string())?;
        let latest = Arc::new(Mutex::new(None));
        let l = latest.clone();
        let sub = session
            .declare_subscriber(keys.truth())
            .callback(move |s| {
                if let Ok(t) = decode_versioned::<Truth>(&s.payload().to_bytes())
                    && let Ok(mut g) = l.lock()
                {
                    *g = Some(t);
                }
            })
            .wait()
            .map_err(|e| e.to_string())?;
        Ok(TruthWatch { latest, _sub: sub })
    }

    /// The latest truth, if any arrived.
    pub fn latest(&self) -> Option<Truth> {
        self.latest.lock().ok().and_then(|g| g.clone())
    }

    /// The true pose of stone `id` and whether it is in the jaws.
    pub fn pose(&self, id: &str) -> Option<(Pose, bool)> {
        let t = self.latest()?;
        let s = t.stones.iter().find(|s| s.id == id)?;
        Some((s.pose.to_pose().ok()?, s.in_jaws))
    }
}

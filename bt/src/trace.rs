//! The JSON-lines transition log: one object per status change,
//! `{"tick":T,"node":"path","from":"idle","to":"running"}` (a halt adds `"halted":true`), one
//! per tick end `{"tick":T,"root":"running"}` (with counts: every node's path, status, ticks
//! and halts), and the result line `{"tick":T,"result":"success"}` written by the caller.

use crate::status::Status;
use crate::tree::{Observer, Transition, Tree};
use serde_json::json;
use std::io::Write;

/// Writes transitions as JSON lines.
pub struct JsonTrace<W: Write + Send> {
    out: W,
    counts: bool,
    time: bool,
}

impl<W: Write + Send> JsonTrace<W> {
    /// A trace to `out`; with `counts`, every tick-end line carries every node's counters;
    /// with `time`, transitions carry the clock time.
    pub fn new(out: W, counts: bool, time: bool) -> Self {
        JsonTrace { out, counts, time }
    }
}

impl<W: Write + Send> Observer for JsonTrace<W> {
    fn on_transition(&mut self, t: &Transition<'_>) {
        let mut v = json!({"tick": t.tick, "node": t.path, "from": t.from.as_str(), "to": t.to.as_str()});
        if t.halted {
            v["halted"] = json!(true);
        }
        if self.time {
            v["time"] = json!(t.time);
        }
        let _ = writeln!(self.out, "{v}");
    }

    fn on_tick_end(&mut self, tree: &Tree, root: Status) {
        let mut v = json!({"tick": tree.tick_count(), "root": root.as_str()});
        if self.counts {
            v["nodes"] = tree
                .nodes()
                .map(|n| json!({"node": n.path, "status": n.status.as_str(), "ticks": n.ticks, "halts": n.halts}))
                .collect();
        }
        let _ = writeln!(self.out, "{v}");
        let _ = self.out.flush();
    }
}

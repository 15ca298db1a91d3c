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

/// A terminal view of the tree after every tick, in the spirit of py_trees' display: one
/// line per node, indented by depth, with its status and counters.
pub struct WatchView<W: Write + Send> {
    out: W,
}

impl<W: Write + Send> WatchView<W> {
    /// A view writing to `out`.
    pub fn new(out: W) -> Self {
        WatchView { out }
    }
}

fn marker(s: Status) -> &'static str {
    match s {
        Status::Idle => "[ ]",
        Status::Running => "[*]",
        Status::Success => "[✓]",
        Status::Failure => "[✗]",
        Status::Skipped => "[-]",
    }
}

impl<W: Write + Send> Observer for WatchView<W> {
    fn on_transition(&mut self, _t: &Transition<'_>) {}

    fn on_tick_end(&mut self, tree: &Tree, root: Status) {
        let _ = writeln!(
            self.out,
            "── tick {}  t = {:.3} s  root {}",
            tree.tick_count(),
            tree.clock().now(),
            root.as_str()
        );
        for (i, n) in tree.nodes().enumerate() {
            let seg = n.path.rsplit('/').next().unwrap_or(n.path);
            let label = if seg.starts_with(n.type_name) { seg.to_owned() } else { format!("{seg} ({})", n.type_name) };
            let _ = writeln!(
                self.out,
                "{:indent$}{} {label}  ·{} ticks{}",
                "",
                marker(n.status),
                n.ticks,
                if n.halts > 0 { format!(", {} halts", n.halts) } else { String::new() },
                indent = 2 + 2 * tree.depth(i)
            );
        }
        let _ = self.out.flush();
    }
}

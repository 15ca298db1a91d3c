//! Timeout: ticks its child until `seconds` of the tree's clock have passed since it
//! started; then halts the child and fails.

use crate::registry::{Category, NodeTypeInfo, input};
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("Timeout", Category::Decorator, "Fails, halting its child, if it runs longer than `seconds`.")
        .port(input::<f64>("seconds", "Time allowed, seconds of the tree's clock."))
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let (deadline, started) = match &t.slots[id].kind {
        Kind::Timeout(s) => match s.deadline {
            Some(d) => (d, true),
            None => (t.now + t.read_float(id, &s.seconds)?, false),
        },
        _ => return Err(t.error(id, "not a Timeout")),
    };
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    if started && t.now >= deadline {
        set_deadline(t, id, None);
        t.halt_node(c);
        return Ok(Status::Failure);
    }
    set_deadline(t, id, Some(deadline));
    let s = t.tick_node(c)?;
    if s.is_completed() {
        set_deadline(t, id, None);
        t.halt_node(c);
    } else {
        t.wake_at = Some(t.wake_at.map_or(deadline, |w| w.min(deadline)));
    }
    Ok(s)
}

fn set_deadline(t: &mut Tree, id: usize, d: Option<f64>) {
    if let Kind::Timeout(s) = &mut t.slots[id].kind {
        s.deadline = d;
    }
}

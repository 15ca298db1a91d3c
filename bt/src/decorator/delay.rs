//! Delay: waits `seconds` of the tree's clock (returning Running), then ticks its child and
//! returns what it returns.

use crate::registry::{Category, NodeTypeInfo, input};
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("Delay", Category::Decorator, "Waits `seconds` before ticking its child.")
        .port(input::<f64>("seconds", "Wait, seconds of the tree's clock."))
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let deadline = match &t.slots[id].kind {
        Kind::Delay(s) => match s.deadline {
            Some(d) => d,
            None => t.now + t.read_float(id, &s.seconds)?,
        },
        _ => return Err(t.error(id, "not a Delay")),
    };
    t.set_status(id, Status::Running);
    if let Kind::Delay(s) = &mut t.slots[id].kind {
        s.deadline = Some(deadline);
    }
    if t.now < deadline {
        t.wake_at = Some(t.wake_at.map_or(deadline, |w| w.min(deadline)));
        return Ok(Status::Running);
    }
    let c = t.child(id, 0);
    let s = t.tick_node(c)?;
    if s.is_completed() {
        if let Kind::Delay(st) = &mut t.slots[id].kind {
            st.deadline = None;
        }
        t.halt_node(c);
    }
    Ok(s)
}

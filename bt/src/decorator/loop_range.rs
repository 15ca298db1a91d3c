//! LoopRange: runs its child for each integer from `from` (inclusive) to `to` (exclusive)
//! by `step`, writing it to `value`; one run per tick, Failure at the first failure, Success
//! at the end (an empty range succeeds at once).

use crate::port::{Input, Output};
use crate::registry::{Build, Category, NodeTypeInfo, input, output};
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};

/// The range and where the loop is.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub from: Input<i64>,
    pub to: Input<i64>,
    pub step: Input<i64>,
    pub value: Output<i64>,
    /// (next value, end, step, child running), while a run is under way.
    pub at: Option<(i64, i64, i64, bool)>,
}

impl State {
    pub(crate) fn new(b: &Build<'_>) -> Result<State, String> {
        Ok(State {
            from: b.input("from")?,
            to: b.input("to")?,
            step: b.input("step")?,
            value: b.output("value")?,
            at: None,
        })
    }
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("LoopRange", Category::Decorator, "Runs its child for each integer of from..to, one per tick.")
        .port(input::<i64>("from", "First value.").with_default(0i64))
        .port(input::<i64>("to", "End (exclusive)."))
        .port(input::<i64>("step", "Increment (not 0; negative counts down).").with_default(1i64))
        .port(output::<i64>("value", "Where each value is written."))
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let Kind::LoopRange(st) = &t.slots[id].kind else { return Err(t.error(id, "not a LoopRange")) };
    let (mut next, end, step, mut running) = match st.at {
        Some(a) => a,
        None => {
            let step = t.read_int(id, &st.step)?;
            if step == 0 {
                return Err(t.error(id, "`step` must not be 0"));
            }
            (t.read_int(id, &st.from)?, t.read_int(id, &st.to)?, step, false)
        }
    };
    let entry = st.value.entry;
    let more = |v: i64| if step > 0 { v < end } else { v > end };
    if !running {
        if !more(next) {
            set(t, id, None);
            return Ok(Status::Success);
        }
        if let Some(e) = entry {
            t.bb.set(e, crate::value::Value::Int(next));
        }
        next = next.saturating_add(step);
    }
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    let s = t.tick_node(c)?;
    running = s == Status::Running;
    if s.is_completed() {
        t.halt_node(c);
    }
    if s == Status::Failure {
        set(t, id, None);
        return Ok(Status::Failure);
    }
    if !running && !more(next) {
        set(t, id, None);
        return Ok(Status::Success);
    }
    set(t, id, Some((next, end, step, running)));
    Ok(Status::Running)
}

fn set(t: &mut Tree, id: usize, at: Option<(i64, i64, i64, bool)>) {
    if let Kind::LoopRange(s) = &mut t.slots[id].kind {
        s.at = at;
    }
}

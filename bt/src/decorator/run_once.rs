//! RunOnce: ticks its child until it finishes once; afterwards returns Skipped (or, with
//! `then_skip: false`, the child's result) without ticking it.

use crate::registry::{Build, Category, NodeTypeInfo, input};
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};

/// The result of the one run, once it happened.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub then_skip: crate::port::Input<bool>,
    pub result: Option<Status>,
}

impl State {
    pub(crate) fn new(b: &Build<'_>) -> Result<State, String> {
        Ok(State { then_skip: b.input("then_skip")?, result: None })
    }
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("RunOnce", Category::Decorator, "Runs its child to completion once; afterwards it is skipped.")
        .port(
            input::<bool>("then_skip", "After the run, return Skipped (true) or the child's result (false).")
                .with_default(true),
        )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let (then_skip, result) = match &t.slots[id].kind {
        Kind::RunOnce(s) => (s.then_skip.read(&t.bb).map_err(|e| t.error(id, e.0))?, s.result),
        _ => return Err(t.error(id, "not a RunOnce")),
    };
    if let Some(r) = result {
        return Ok(if then_skip { Status::Skipped } else { r });
    }
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    let s = t.tick_node(c)?;
    if s.is_completed() {
        if let Kind::RunOnce(st) = &mut t.slots[id].kind {
            st.result = Some(s);
        }
        t.halt_node(c);
    }
    Ok(s)
}

//! Switch: compares `variable` with each of `cases` (numbers by value, strings by text, enum
//! labels by their value) and ticks the matching child; the last child is the default. It
//! is reactive: the match is re-evaluated every tick, and a change halts the child that ran.

use crate::port::Input;
use crate::registry::{Build, Category, NodeTypeInfo, input, port};
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};
use crate::value::{PortType, Value};
use std::sync::Arc;

/// The cases and the running branch.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub variable: Input<Value>,
    pub cases: Input<Arc<[Value]>>,
    pub running: Option<u32>,
}

impl State {
    pub(crate) fn new(b: &Build<'_>) -> Result<State, String> {
        Ok(State { variable: b.input("variable")?, cases: b.input("cases")?, running: None })
    }
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "Switch",
        Category::Control,
        "Ticks the child whose case equals `variable`; the last child is the default.",
    )
    .children(1, usize::MAX)
    .port(port("variable", crate::port::PortDir::In, PortType::Any, "The value to switch on."))
    .port(input::<Arc<[Value]>>("cases", "One value per child but the last (the default)."))
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let (value, cases, running) = match &t.slots[id].kind {
        Kind::Switch(s) => {
            let v = s.variable.read(&t.bb).ok(); // no value: the default
            let c = s.cases.read(&t.bb).map_err(|e| t.error(id, e.0))?;
            (v, c, s.running)
        }
        _ => return Err(t.error(id, "not a Switch")),
    };
    let n = t.child_count(id);
    if cases.len() + 1 != n as usize {
        return Err(t.error(
            id,
            format!("{} cases need {} children (the last is the default), found {n}", cases.len(), cases.len() + 1),
        ));
    }
    let pick =
        value.and_then(|v| cases.iter().position(|c| crate::script::loose_eq(&v, c))).map_or(n - 1, |i| i as u32);
    t.set_status(id, Status::Running);
    if let Some(r) = running.filter(|r| *r != pick) {
        let c = t.child(id, r);
        t.halt_node(c);
    }
    let c = t.child(id, pick);
    let s = t.tick_node(c)?;
    let running = if s == Status::Running {
        Some(pick)
    } else {
        t.reset_children(id);
        None
    };
    if let Kind::Switch(st) = &mut t.slots[id].kind {
        st.running = running;
    }
    Ok(s)
}

//! Precondition: ticks its child only if the script `if` holds when the child is to start
//! (not re-checked while it runs); otherwise returns `else` (default failure).

use crate::registry::{Build, Category, NodeTypeInfo, input, port};
use crate::script::Compiled;
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};
use crate::value::PortType;
use std::sync::Arc;

/// The compiled condition and whether the child runs.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub condition: Arc<Compiled>,
    pub otherwise: Status,
    pub running: bool,
}

impl State {
    pub(crate) fn new(b: &Build<'_>) -> Result<State, String> {
        let otherwise = match b.raw("else")? {
            crate::port::Binding::Literal(crate::value::Value::Str(s)) => {
                Status::parse(s).filter(|s| *s != Status::Idle).ok_or_else(|| format!("`else: {s}` is not a status"))?
            }
            _ => Status::Failure,
        };
        Ok(State { condition: b.script("if")?, otherwise, running: false })
    }
}

fn status_check(v: &crate::value::Value) -> Result<(), String> {
    match v {
        crate::value::Value::Str(s) if matches!(Status::parse(s), Some(st) if st != Status::Idle) => Ok(()),
        other => Err(format!("`{other}` is not one of running, success, failure, skipped")),
    }
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new(
        "Precondition",
        Category::Decorator,
        "Runs its child only if the script `if` holds when it starts.",
    )
    .port(port("if", crate::port::PortDir::In, PortType::Script, "The condition (a script)."))
    .port(
        input::<Arc<str>>("else", "Status to return when the condition is false.")
            .with_default("failure")
            .checked(status_check),
    )
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let (cond, otherwise, running) = match &t.slots[id].kind {
        Kind::Precondition(s) => (s.condition.clone(), s.otherwise, s.running),
        _ => return Err(t.error(id, "not a Precondition")),
    };
    if !running {
        let ok = cond.eval_bool(&mut t.bb).map_err(|m| t.error(id, format!("`if`: {m}")))?;
        if !ok {
            return Ok(otherwise);
        }
    }
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    let s = t.tick_node(c)?;
    if s.is_completed() {
        t.halt_node(c);
    }
    if let Kind::Precondition(st) = &mut t.slots[id].kind {
        st.running = s == Status::Running;
    }
    Ok(s)
}

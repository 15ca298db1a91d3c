//! Loop: runs its child once per item of the list `items`, writing the item to `value`
//! before each run. It returns Running after each item (one item per tick) and Failure as
//! soon as the child fails; when the items are exhausted it succeeds — and an empty list
//! gives `if_empty` (default success). Unlike BT.CPP's LoopNode it reads the list rather than
//! consuming a shared queue: the blackboard value is left as it was.

use crate::port::{Input, Output};
use crate::registry::{Build, Category, NodeTypeInfo, input, port};
use crate::status::Status;
use crate::tree::{Fault, Kind, Tree};
use crate::value::{PortType, Value};
use std::sync::Arc;

/// The list being walked.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub items: Input<Arc<[Value]>>,
    pub value: Output<Value>,
    pub if_empty: Status,
    pub list: Option<Arc<[Value]>>,
    pub next: usize,
    pub child_running: bool,
}

impl State {
    pub(crate) fn new(b: &Build<'_>) -> Result<State, String> {
        let if_empty = match b.raw("if_empty")? {
            crate::port::Binding::Literal(Value::Str(s)) => Status::parse(s).unwrap_or(Status::Success),
            _ => Status::Success,
        };
        Ok(State {
            items: b.input("items")?,
            value: b.output("value")?,
            if_empty,
            list: None,
            next: 0,
            child_running: false,
        })
    }
}

pub(crate) fn info() -> NodeTypeInfo {
    NodeTypeInfo::new("Loop", Category::Decorator, "Runs its child for each item of a list, one item per tick.")
        .port(input::<Arc<[Value]>>("items", "The list to walk."))
        .port(port("value", crate::port::PortDir::Out, PortType::Any, "Where each item is written."))
        .port(input::<Arc<str>>("if_empty", "Status when the list is empty.").with_default("success"))
}

pub(crate) fn tick(t: &mut Tree, id: usize) -> Result<Status, Fault> {
    let Kind::Loop(st) = &t.slots[id].kind else { return Err(t.error(id, "not a Loop")) };
    let mut st: State = (**st).clone();
    if t.status_of(id) == Status::Idle || st.list.is_none() {
        st.list = Some(st.items.read(&t.bb).map_err(|e| t.error(id, e.0))?);
        st.next = 0;
        st.child_running = false;
    }
    let list = st.list.clone().unwrap_or_else(|| Arc::from(Vec::new()));
    if list.is_empty() {
        store(t, id, None);
        return Ok(st.if_empty);
    }
    if !st.child_running {
        if st.next >= list.len() {
            store(t, id, None);
            return Ok(Status::Success);
        }
        if let Some(e) = st.value.entry {
            t.bb.set(e, list[st.next].clone());
        }
        st.next += 1;
    }
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    let s = t.tick_node(c)?;
    st.child_running = s == Status::Running;
    if s.is_completed() {
        t.halt_node(c);
    }
    if s == Status::Failure {
        store(t, id, None);
        return Ok(Status::Failure);
    }
    let done = !st.child_running && st.next >= list.len();
    store(t, id, if done { None } else { Some(st) });
    Ok(if done { Status::Success } else { Status::Running })
}

fn store(t: &mut Tree, id: usize, st: Option<State>) {
    if let Kind::Loop(s) = &mut t.slots[id].kind {
        match st {
            Some(st) => **s = st,
            None => {
                s.list = None;
                s.next = 0;
                s.child_running = false;
            }
        }
    }
}

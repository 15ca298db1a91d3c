//! Scripted test nodes: a status per tick, so a tree's logic can be tested with no machine.
//!
//! - `TestAction {results: [running, running, success]}`: one status per tick it is ticked,
//!   the last repeated; a halt restarts the list.
//! - `TestCondition {results: [success, failure]}`: the same, synchronous, success/failure.
//!
//! The engine counts every node's ticks and halts; `cairn tick --counts` reports them.

use crate::node::{Ctx, Leaf, NodeError, NodeResult, StatefulAction, SyncAction};
use crate::registry::{Category, NodeTypeInfo, Registry, input};
use crate::status::Status;
use crate::value::Value;
use std::sync::Arc;

fn statuses(v: &Value, allowed: &[Status]) -> Result<Vec<Status>, String> {
    let Value::List(items) = v else {
        return Err("expected a list of statuses".into());
    };
    if items.is_empty() {
        return Err("the list is empty".into());
    }
    items
        .iter()
        .map(|i| match i {
            Value::Str(s) => match Status::parse(s) {
                Some(st) if allowed.contains(&st) => Ok(st),
                _ => Err(format!(
                    "`{s}` is not one of {}",
                    allowed.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                )),
            },
            other => Err(format!("`{other:?}` is not a status")),
        })
        .collect()
}

const ACTION: [Status; 4] = [Status::Running, Status::Success, Status::Failure, Status::Skipped];
const CONDITION: [Status; 3] = [Status::Success, Status::Failure, Status::Skipped];

fn default_results() -> Value {
    Value::List(Arc::from(vec![Value::str("success")]))
}

pub(crate) fn register(r: &mut Registry) {
    r.register(
        NodeTypeInfo::new(
            "TestAction",
            Category::Action,
            "Returns the scripted statuses, one per tick, the last repeated.",
        )
        .port(
            input::<Arc<[Value]>>("results", "Statuses per tick: running, success, failure, skipped.")
                .with_default(default_results())
                .checked(|v| statuses(v, &ACTION).map(drop)),
        ),
        |b| {
            let results = b.input::<Arc<[Value]>>("results")?;
            Ok(Leaf::stateful(TestAction { results, script: Vec::new(), next: 0 }))
        },
    );
    r.register(
        NodeTypeInfo::new(
            "TestCondition",
            Category::Condition,
            "Returns the scripted statuses, one per tick, the last repeated.",
        )
        .port(
            input::<Arc<[Value]>>("results", "Statuses per tick: success, failure, skipped.")
                .with_default(default_results())
                .checked(|v| statuses(v, &CONDITION).map(drop)),
        ),
        |b| {
            let results = b.input::<Arc<[Value]>>("results")?;
            Ok(Leaf::sync(TestCondition { results, script: Vec::new(), next: 0 }))
        },
    );
}

fn next(
    results: &crate::port::Input<Arc<[Value]>>,
    script: &mut Vec<Status>,
    next: &mut usize,
    ctx: &Ctx<'_>,
    allowed: &[Status],
) -> NodeResult {
    if script.is_empty() {
        *script = statuses(&Value::List(results.get(ctx)?), allowed).map_err(NodeError)?;
    }
    let s = script[(*next).min(script.len() - 1)];
    *next += 1;
    Ok(s)
}

struct TestAction {
    results: crate::port::Input<Arc<[Value]>>,
    script: Vec<Status>,
    next: usize,
}

impl StatefulAction for TestAction {
    fn on_start(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        next(&self.results, &mut self.script, &mut self.next, ctx, &ACTION)
    }
    fn on_running(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        next(&self.results, &mut self.script, &mut self.next, ctx, &ACTION)
    }
    fn on_halted(&mut self, _ctx: &mut Ctx<'_>) {
        self.next = 0;
    }
}

struct TestCondition {
    results: crate::port::Input<Arc<[Value]>>,
    script: Vec<Status>,
    next: usize,
}

impl SyncAction for TestCondition {
    fn tick(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        next(&self.results, &mut self.script, &mut self.next, ctx, &CONDITION)
    }
}

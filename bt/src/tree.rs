//! The engine: a built tree as a flat arena of nodes, ticked and halted by the rules of
//! BehaviorTree.CPP 4. Controls and decorators are engine-owned (one file each under
//! `control/` and `decorator/`); leaves are user code behind [`Leaf`].
//!
//! The engine alone changes a node's status: it sets Running when a control starts ticking
//! its children, records what each tick returns, resets children to Idle when their parent
//! finishes, and halts only Running nodes (calling `on_halted` exactly once). Ticking
//! allocates nothing once a tree runs.

use crate::blackboard::{Blackboard, Entry};
use crate::clock::Clock;
use crate::control;
use crate::decorator;
use crate::node::{Ctx, Leaf};
use crate::registry::{Category, Maker, NodeTypeInfo, Registry};
use crate::status::Status;
use crate::value::Value;
use crate::wake::WakeSignal;
use std::sync::Arc;

/// A failure to run the tree (not a node returning Failure): a leaf could not read a port, a
/// synchronous action returned Running, a node returned Idle. The tree is halted.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct RuntimeError {
    /// The node's path.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// A run-time error inside the engine, boxed so that the hot `Result`s stay two words.
pub(crate) type Fault = Box<RuntimeError>;

/// Built-in controls and decorators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Builtin {
    Sequence,
    SequenceWithMemory,
    ReactiveSequence,
    Fallback,
    ReactiveFallback,
    Parallel,
    ParallelAll,
    Inverter,
    ForceSuccess,
    ForceFailure,
    Retry,
    Repeat,
    KeepRunningUntilFailure,
    Timeout,
    Delay,
    RunOnce,
    SubTree,
    AsyncSequence,
    AsyncFallback,
    IfThenElse,
    WhileDoElse,
    Switch,
    Precondition,
    Loop,
    LoopRange,
}

pub(crate) fn register_builtins(r: &mut Registry) {
    for (info, b) in [
        (control::sequence::info(), Builtin::Sequence),
        (control::sequence_with_memory::info(), Builtin::SequenceWithMemory),
        (control::reactive_sequence::info(), Builtin::ReactiveSequence),
        (control::fallback::info(), Builtin::Fallback),
        (control::reactive_fallback::info(), Builtin::ReactiveFallback),
        (control::parallel::info(), Builtin::Parallel),
        (control::parallel_all::info(), Builtin::ParallelAll),
        (decorator::inverter::info(), Builtin::Inverter),
        (decorator::force::info_success(), Builtin::ForceSuccess),
        (decorator::force::info_failure(), Builtin::ForceFailure),
        (decorator::retry::info(), Builtin::Retry),
        (decorator::repeat::info(), Builtin::Repeat),
        (decorator::keep_running::info(), Builtin::KeepRunningUntilFailure),
        (decorator::timeout::info(), Builtin::Timeout),
        (decorator::delay::info(), Builtin::Delay),
        (decorator::run_once::info(), Builtin::RunOnce),
        (decorator::subtree::info(), Builtin::SubTree),
        (control::async_sequence::info(), Builtin::AsyncSequence),
        (control::async_fallback::info(), Builtin::AsyncFallback),
        (control::if_then_else::info(), Builtin::IfThenElse),
        (control::while_do_else::info(), Builtin::WhileDoElse),
        (control::switch::info(), Builtin::Switch),
        (decorator::precondition::info(), Builtin::Precondition),
        (decorator::loop_list::info(), Builtin::Loop),
        (decorator::loop_range::info(), Builtin::LoopRange),
    ] {
        r.add(info, Maker::Builtin(b));
    }
}

/// Per-node state of the built-in kinds.
pub(crate) enum Kind {
    Sequence(control::ordered::State),
    SequenceWithMemory(control::ordered::State),
    ReactiveSequence,
    Fallback(control::ordered::State),
    ReactiveFallback,
    Parallel(Box<control::parallel::State>),
    ParallelAll(Box<control::parallel_all::State>),
    Inverter,
    ForceSuccess,
    ForceFailure,
    Retry(Box<decorator::looping::State>),
    Repeat(Box<decorator::looping::State>),
    KeepRunningUntilFailure,
    Timeout(Box<decorator::Deadline>),
    Delay(Box<decorator::Deadline>),
    RunOnce(Box<decorator::run_once::State>),
    SubTree,
    AsyncSequence(control::ordered::State),
    AsyncFallback(control::ordered::State),
    IfThenElse(u32),
    WhileDoElse,
    Switch(Box<control::switch::State>),
    Precondition(Box<decorator::precondition::State>),
    Loop(Box<decorator::loop_list::State>),
    LoopRange(Box<decorator::loop_range::State>),
    Leaf(Leaf),
}

pub(crate) struct Slot {
    pub status: Status,
    /// Condition scripts, indexed as [`crate::load::CONDITIONS`].
    pub conds: Option<Box<[Option<crate::script::Compiled>; 8]>>,
    pub kind: Kind,
    pub first: u32,
    pub count: u32,
    pub ticks: u64,
    pub halts: u64,
}

/// One status change, as observers see it.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// The tick number (1-based).
    pub tick: u64,
    /// Clock time at the start of the tick, seconds.
    pub time: f64,
    /// Node index (pre-order).
    pub node: usize,
    /// Node path.
    pub path: &'a str,
    /// Node type as written.
    pub type_name: &'a str,
    /// Status before.
    pub from: Status,
    /// Status after.
    pub to: Status,
    /// Whether the change comes from halting a running node.
    pub halted: bool,
}

/// A node's counters, for observers and tests.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo<'a> {
    /// Path.
    pub path: &'a str,
    /// Type as written.
    pub type_name: &'a str,
    /// Current status.
    pub status: Status,
    /// Times ticked.
    pub ticks: u64,
    /// Times halted while running.
    pub halts: u64,
}

/// Receives transitions; any number can be attached. With none, the tick pays one branch.
pub trait Observer: Send {
    /// A node changed status.
    fn on_transition(&mut self, t: &Transition<'_>);
    /// A tick ended with the root at `root`.
    fn on_tick_end(&mut self, _tree: &Tree, _root: Status) {}
}

/// A built tree, ready to tick.
pub struct Tree {
    pub(crate) slots: Vec<Slot>,
    pub(crate) children: Vec<u32>,
    /// Per child position: finished in the current run of its Parallel parent.
    pub(crate) done: Vec<bool>,
    pub(crate) bb: Blackboard,
    pub(crate) paths: Vec<String>,
    pub(crate) types: Vec<&'static str>,
    pub(crate) root_scope: Vec<(String, Entry)>,
    clock: Arc<dyn Clock>,
    pub(crate) wake: WakeSignal,
    pub(crate) now: f64,
    tick: u64,
    pub(crate) wake_at: Option<f64>,
    observers: Vec<Box<dyn Observer>>,
    halting: u32,
}

impl Tree {
    pub(crate) fn from_parts(
        slots: Vec<Slot>,
        children: Vec<u32>,
        bb: Blackboard,
        paths: Vec<String>,
        types: Vec<&'static str>,
        root_scope: Vec<(String, Entry)>,
        clock: Arc<dyn Clock>,
    ) -> Tree {
        let done = vec![false; children.len()];
        Tree {
            slots,
            children,
            done,
            bb,
            paths,
            types,
            root_scope,
            clock,
            wake: WakeSignal::default(),
            now: 0.0,
            tick: 0,
            wake_at: None,
            observers: Vec::new(),
            halting: 0,
        }
    }

    // ----- public API ---------------------------------------------------------------------

    /// Ticks the root once. Returns the root's status; on a [`RuntimeError`] the tree is halted.
    pub fn tick_once(&mut self) -> Result<Status, RuntimeError> {
        self.tick_root().map_err(|e| *e)
    }

    fn tick_root(&mut self) -> Result<Status, Fault> {
        self.tick += 1;
        let _span = tracing::trace_span!("tick", n = self.tick).entered();
        self.now = self.clock.now();
        self.wake.take();
        self.wake_at = None;
        let r = match self.tick_node(0) {
            Ok(s) => Ok(s),
            Err(e) => {
                self.halt_tree();
                Err(e)
            }
        };
        if !self.observers.is_empty() {
            let root = self.slots[0].status;
            let mut obs = std::mem::take(&mut self.observers);
            for o in &mut obs {
                o.on_tick_end(self, root);
            }
            self.observers = obs;
        }
        r
    }

    /// Halts every running node and resets the tree to Idle.
    pub fn halt_tree(&mut self) {
        self.halt_node(0);
    }

    /// The root's status.
    pub fn status(&self) -> Status {
        self.slots[0].status
    }

    /// Ticks so far.
    pub fn tick_count(&self) -> u64 {
        self.tick
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether the tree has no nodes (never true for a built tree).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Every node's path, type, status and counters, in pre-order.
    pub fn nodes(&self) -> impl Iterator<Item = NodeInfo<'_>> {
        self.slots.iter().enumerate().map(|(i, s)| NodeInfo {
            path: &self.paths[i],
            type_name: self.types[i],
            status: s.status,
            ticks: s.ticks,
            halts: s.halts,
        })
    }

    /// The node at `path`.
    pub fn node(&self, path: &str) -> Option<NodeInfo<'_>> {
        self.nodes().find(|n| n.path == path)
    }

    /// Depth of node `i` in the tree (root 0), for display.
    pub fn depth(&self, i: usize) -> usize {
        self.paths.get(i).map_or(0, |p| p.matches('/').count())
    }

    /// Attaches an observer.
    pub fn add_observer(&mut self, o: Box<dyn Observer>) {
        self.observers.push(o);
    }

    /// Detaches all observers.
    pub fn clear_observers(&mut self) {
        self.observers.clear();
    }

    /// Whether a node asked for an immediate re-tick.
    pub fn wake_requested(&self) -> bool {
        self.wake.is_raised()
    }

    /// The earliest clock time a node asked to be ticked at.
    pub fn next_deadline(&self) -> Option<f64> {
        self.wake_at
    }

    /// The wake-up signal (shared with workers and futures).
    pub fn wake_signal(&self) -> &WakeSignal {
        &self.wake
    }

    /// The clock.
    pub fn clock(&self) -> &Arc<dyn Clock> {
        &self.clock
    }

    /// The blackboard.
    pub fn blackboard(&self) -> &Blackboard {
        &self.bb
    }

    /// Sets a key of the root scope (a main-tree input), by name.
    pub fn set(&mut self, key: &str, v: Value) -> bool {
        match self.root_scope.iter().find(|(k, _)| k == key) {
            Some((_, e)) => {
                self.bb.set(*e, v);
                true
            }
            None => false,
        }
    }

    /// Reads a key of the root scope.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.root_scope.iter().find(|(k, _)| k == key).and_then(|(_, e)| self.bb.get(*e))
    }

    // ----- engine internals ---------------------------------------------------------------

    #[inline]
    pub(crate) fn child(&self, id: usize, i: u32) -> usize {
        self.children[(self.slots[id].first + i) as usize] as usize
    }

    #[inline]
    pub(crate) fn child_pos(&self, id: usize, i: u32) -> usize {
        (self.slots[id].first + i) as usize
    }

    #[inline]
    pub(crate) fn child_count(&self, id: usize) -> u32 {
        self.slots[id].count
    }

    #[inline]
    pub(crate) fn status_of(&self, id: usize) -> Status {
        self.slots[id].status
    }

    #[inline]
    pub(crate) fn set_status(&mut self, id: usize, s: Status) {
        let slot = &mut self.slots[id];
        let from = slot.status;
        if from != s {
            slot.status = s;
            if !self.observers.is_empty() {
                self.notify(id, from, s);
            }
        }
    }

    #[cold]
    fn notify(&mut self, id: usize, from: Status, to: Status) {
        let t = Transition {
            tick: self.tick,
            time: self.now,
            node: id,
            path: &self.paths[id],
            type_name: self.types[id],
            from,
            to,
            halted: self.halting > 0 && to == Status::Idle && from == Status::Running,
        };
        for o in &mut self.observers {
            o.on_transition(&t);
        }
    }

    /// The positions of `id`'s children in `children` (and `done`).
    #[inline]
    pub(crate) fn child_range(&self, id: usize) -> std::ops::Range<usize> {
        let s = &self.slots[id];
        s.first as usize..(s.first + s.count) as usize
    }

    #[cold]
    pub(crate) fn error(&self, id: usize, message: impl Into<String>) -> Fault {
        Box::new(RuntimeError { path: self.paths[id].clone(), message: message.into() })
    }

    /// Ticks node `id` and records its new status.
    pub(crate) fn tick_node(&mut self, id: usize) -> Result<Status, Fault> {
        if self.slots[id].conds.is_some() {
            return self.tick_with_conditions(id);
        }
        self.tick_plain(id)
    }

    /// BT.CPP's pre- and post-conditions around a tick: `failure_if`, `success_if`, `skip_if`
    /// are checked when the node starts (Idle or Skipped); `while` then too and on every tick
    /// while it runs (false halts it: Skipped); `on_success` / `on_failure` / `post` run when
    /// it finishes.
    fn tick_with_conditions(&mut self, id: usize) -> Result<Status, Fault> {
        let status = self.slots[id].status;
        let pre = self.pre_conditions(id, status)?;
        let s = match pre {
            Some(s) => {
                self.slots[id].ticks += 1;
                self.set_status(id, s);
                s
            }
            None => self.tick_plain(id)?,
        };
        let post: &[usize] = match s {
            Status::Success => &[4, 7],
            Status::Failure => &[5, 7],
            _ => &[],
        };
        for &k in post {
            self.run_condition(id, k)?;
        }
        Ok(s)
    }

    fn run_condition(&mut self, id: usize, k: usize) -> Result<Option<bool>, Fault> {
        let Tree { slots, bb, paths, .. } = self;
        let Some(c) = slots[id].conds.as_ref().and_then(|c| c[k].as_ref()) else { return Ok(None) };
        let r = if k < 4 { c.eval_bool(bb).map(Some) } else { c.eval(bb).map(|_| None) };
        r.map_err(|m| {
            Box::new(RuntimeError {
                path: paths[id].clone(),
                message: format!("`{}`: {m}", crate::load::CONDITIONS[k]),
            })
        })
    }

    fn pre_conditions(&mut self, id: usize, status: Status) -> Result<Option<Status>, Fault> {
        if matches!(status, Status::Idle | Status::Skipped) {
            for (k, result) in [(0, Status::Failure), (1, Status::Success), (2, Status::Skipped)] {
                if self.run_condition(id, k)? == Some(true) {
                    return Ok(Some(result));
                }
            }
            if self.run_condition(id, 3)? == Some(false) {
                return Ok(Some(Status::Skipped));
            }
        } else if status == Status::Running && self.run_condition(id, 3)? == Some(false) {
            self.halt_node(id);
            return Ok(Some(Status::Skipped));
        }
        Ok(None)
    }

    fn tick_plain(&mut self, id: usize) -> Result<Status, Fault> {
        self.slots[id].ticks += 1;
        let span =
            tracing::trace_span!("node", path = %self.paths[id], kind = self.types[id], status = tracing::field::Empty);
        let _entered = span.enter();
        let s = match &self.slots[id].kind {
            Kind::Sequence(_) => control::sequence::tick(self, id)?,
            Kind::SequenceWithMemory(_) => control::sequence_with_memory::tick(self, id)?,
            Kind::ReactiveSequence => control::reactive_sequence::tick(self, id)?,
            Kind::Fallback(_) => control::fallback::tick(self, id)?,
            Kind::ReactiveFallback => control::reactive_fallback::tick(self, id)?,
            Kind::Parallel(_) => control::parallel::tick(self, id)?,
            Kind::ParallelAll(_) => control::parallel_all::tick(self, id)?,
            Kind::Inverter => decorator::inverter::tick(self, id)?,
            Kind::ForceSuccess => decorator::force::tick(self, id, Status::Success)?,
            Kind::ForceFailure => decorator::force::tick(self, id, Status::Failure)?,
            Kind::Retry(_) => decorator::retry::tick(self, id)?,
            Kind::Repeat(_) => decorator::repeat::tick(self, id)?,
            Kind::KeepRunningUntilFailure => decorator::keep_running::tick(self, id)?,
            Kind::Timeout(_) => decorator::timeout::tick(self, id)?,
            Kind::Delay(_) => decorator::delay::tick(self, id)?,
            Kind::RunOnce(_) => decorator::run_once::tick(self, id)?,
            Kind::SubTree => decorator::subtree::tick(self, id)?,
            Kind::AsyncSequence(_) => control::async_sequence::tick(self, id)?,
            Kind::AsyncFallback(_) => control::async_fallback::tick(self, id)?,
            Kind::IfThenElse(_) => control::if_then_else::tick(self, id)?,
            Kind::WhileDoElse => control::while_do_else::tick(self, id)?,
            Kind::Switch(_) => control::switch::tick(self, id)?,
            Kind::Precondition(_) => decorator::precondition::tick(self, id)?,
            Kind::Loop(_) => decorator::loop_list::tick(self, id)?,
            Kind::LoopRange(_) => decorator::loop_range::tick(self, id)?,
            Kind::Leaf(_) => self.tick_leaf(id)?,
        };
        if s == Status::Idle {
            return Err(self.error(id, "a node returned Idle"));
        }
        span.record("status", s.as_str());
        self.set_status(id, s);
        Ok(s)
    }

    fn tick_leaf(&mut self, id: usize) -> Result<Status, Fault> {
        let prev = self.slots[id].status;
        let Tree { slots, bb, wake, wake_at, now, .. } = self;
        let mut ctx = Ctx { bb, now: *now, wake, wake_at };
        let r = match &mut slots[id].kind {
            Kind::Leaf(Leaf::Sync(a)) => match a.tick(&mut ctx) {
                Ok(Status::Running) => Err("a synchronous action returned Running".to_owned()),
                other => other.map_err(|e| e.0),
            },
            Kind::Leaf(Leaf::Stateful(a)) => match prev {
                Status::Running => a.on_running(&mut ctx).map_err(|e| e.0),
                Status::Success | Status::Failure => Ok(prev),
                _ => a.on_start(&mut ctx).map_err(|e| e.0),
            },
            _ => Err("not a leaf".to_owned()),
        };
        r.map_err(|m| self.error(id, m))
    }

    /// Halts `id` if it runs (recursively, `on_halted` once per running leaf), or resets it
    /// to Idle if it finished. BT.CPP's `haltChild` + `resetStatus`.
    pub(crate) fn halt_node(&mut self, id: usize) {
        match self.slots[id].status {
            Status::Idle => {}
            Status::Running => {
                self.slots[id].halts += 1;
                self.halting += 1;
                self.halt_kind(id);
                self.reset_children(id);
                self.set_status(id, Status::Idle);
                self.halting -= 1;
                if self.slots[id].conds.is_some() {
                    // A halt cannot fail; a broken `on_halted` script is reported by tracing.
                    if let Err(e) = self.run_condition(id, 6) {
                        tracing::warn!(node = %e.path, "{}", e.message);
                    }
                }
            }
            _ => self.set_status(id, Status::Idle),
        }
    }

    fn halt_kind(&mut self, id: usize) {
        let Tree { slots, bb, wake, wake_at, now, done, .. } = self;
        let slot = &mut slots[id];
        match &mut slot.kind {
            Kind::Leaf(Leaf::Stateful(a)) => {
                let mut ctx = Ctx { bb, now: *now, wake, wake_at };
                a.on_halted(&mut ctx);
            }
            Kind::Sequence(s) | Kind::Fallback(s) | Kind::AsyncSequence(s) | Kind::AsyncFallback(s) => {
                *s = Default::default()
            }
            Kind::IfThenElse(b) => *b = 0,
            Kind::Switch(s) => s.running = None,
            Kind::Precondition(s) => s.running = false,
            Kind::Loop(s) => {
                s.list = None;
                s.next = 0;
                s.child_running = false;
            }
            Kind::LoopRange(s) => s.at = None,
            // As in BT.CPP 4, a halted SequenceWithMemory keeps its place.
            Kind::SequenceWithMemory(_) => {}
            Kind::Parallel(s) => {
                s.successes = 0;
                s.failures = 0;
                done[slot.first as usize..(slot.first + slot.count) as usize].fill(false);
            }
            Kind::ParallelAll(s) => {
                s.failures = 0;
                done[slot.first as usize..(slot.first + slot.count) as usize].fill(false);
            }
            Kind::Retry(s) | Kind::Repeat(s) => s.count = 0,
            Kind::Timeout(s) => s.deadline = None,
            Kind::Delay(s) => s.deadline = None,
            _ => {}
        }
    }

    /// Halts running children and resets finished ones (BT.CPP's `resetChildren`).
    pub(crate) fn reset_children(&mut self, id: usize) {
        for pos in self.child_range(id) {
            let c = self.children[pos] as usize;
            self.halt_node(c);
        }
    }

    /// Halts every child but the one at index `keep`.
    pub(crate) fn halt_other_children(&mut self, id: usize, keep: u32) {
        let range = self.child_range(id);
        let keep = range.start + keep as usize;
        for pos in range {
            if pos != keep {
                let c = self.children[pos] as usize;
                self.halt_node(c);
            }
        }
    }

    /// Reads a built-in's integer port.
    pub(crate) fn read_int(&self, id: usize, input: &crate::port::Input<i64>) -> Result<i64, Fault> {
        input.read(&self.bb).map_err(|e| self.error(id, e.0))
    }

    /// Reads a built-in's float port.
    pub(crate) fn read_float(&self, id: usize, input: &crate::port::Input<f64>) -> Result<f64, Fault> {
        input.read(&self.bb).map_err(|e| self.error(id, e.0))
    }
}

/// Creates the state of a built-in from its manifest and bindings.
pub(crate) fn builtin_kind(b: Builtin, build: &crate::registry::Build<'_>) -> Result<Kind, String> {
    Ok(match b {
        Builtin::Sequence => Kind::Sequence(Default::default()),
        Builtin::SequenceWithMemory => Kind::SequenceWithMemory(Default::default()),
        Builtin::ReactiveSequence => Kind::ReactiveSequence,
        Builtin::Fallback => Kind::Fallback(Default::default()),
        Builtin::ReactiveFallback => Kind::ReactiveFallback,
        Builtin::Parallel => Kind::Parallel(Box::new(control::parallel::State::new(build)?)),
        Builtin::ParallelAll => Kind::ParallelAll(Box::new(control::parallel_all::State::new(build)?)),
        Builtin::Inverter => Kind::Inverter,
        Builtin::ForceSuccess => Kind::ForceSuccess,
        Builtin::ForceFailure => Kind::ForceFailure,
        Builtin::Retry => Kind::Retry(Box::new(decorator::looping::State::new(build, "num_attempts")?)),
        Builtin::Repeat => Kind::Repeat(Box::new(decorator::looping::State::new(build, "num_cycles")?)),
        Builtin::KeepRunningUntilFailure => Kind::KeepRunningUntilFailure,
        Builtin::Timeout => Kind::Timeout(Box::new(decorator::Deadline::new(build)?)),
        Builtin::Delay => Kind::Delay(Box::new(decorator::Deadline::new(build)?)),
        Builtin::RunOnce => Kind::RunOnce(Box::new(decorator::run_once::State::new(build)?)),
        Builtin::SubTree => Kind::SubTree,
        Builtin::AsyncSequence => Kind::AsyncSequence(Default::default()),
        Builtin::AsyncFallback => Kind::AsyncFallback(Default::default()),
        Builtin::IfThenElse => Kind::IfThenElse(0),
        Builtin::WhileDoElse => Kind::WhileDoElse,
        Builtin::Switch => Kind::Switch(Box::new(control::switch::State::new(build)?)),
        Builtin::Precondition => Kind::Precondition(Box::new(decorator::precondition::State::new(build)?)),
        Builtin::Loop => Kind::Loop(Box::new(decorator::loop_list::State::new(build)?)),
        Builtin::LoopRange => Kind::LoopRange(Box::new(decorator::loop_range::State::new(build)?)),
    })
}

/// The category implied by a manifest, for child-count checks.
pub(crate) fn children_allowed(info: &NodeTypeInfo) -> (usize, usize) {
    if info.name == "SubTree" {
        return (0, 0); // its child is the tree it names
    }
    if let Some(r) = info.child_range {
        return r;
    }
    match info.category {
        Category::Action | Category::Condition => (0, 0),
        Category::Decorator => (1, 1),
        Category::Control => (1, usize::MAX),
    }
}

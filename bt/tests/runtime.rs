//! Async actions (stateful, worker threads, futures), halting, run-time errors, the runner.

use crate::{harness_with, one};
use cairn_bt::action::future::FutureAction;
use cairn_bt::action::worker::{Cancel, Job, Worker};
use cairn_bt::runner::{RunEnd, RunOptions, run};
use cairn_bt::{
    Category, Ctx, Leaf, NodeResult, NodeTypeInfo, Registry, StatefulAction, Status, TreeFile, WallClock,
    registry::input,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

struct Counting {
    starts: Arc<AtomicUsize>,
    halts: Arc<AtomicUsize>,
}

impl StatefulAction for Counting {
    fn on_start(&mut self, _: &mut Ctx<'_>) -> NodeResult {
        self.starts.fetch_add(1, Ordering::SeqCst);
        Ok(Status::Running)
    }
    fn on_running(&mut self, _: &mut Ctx<'_>) -> NodeResult {
        Ok(Status::Running)
    }
    fn on_halted(&mut self, _: &mut Ctx<'_>) {
        self.halts.fetch_add(1, Ordering::SeqCst);
    }
}

#[test]
fn on_halted_is_called_exactly_once_and_only_for_running_nodes() {
    let (starts, halts) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let mut reg = Registry::new();
    let (s, h) = (starts.clone(), halts.clone());
    reg.register(NodeTypeInfo::new("Forever", Category::Action, "runs"), move |_| {
        Ok(Leaf::stateful(Counting { starts: s.clone(), halts: h.clone() }))
    });
    let mut t =
        harness_with(&one("ReactiveSequence:\n  - TestCondition: {results: [success, failure]}\n  - Forever"), &reg);
    assert_eq!(t.tick(), Status::Running);
    assert_eq!(t.tick(), Status::Failure); // condition fails: Forever halted
    t.tree.halt_tree(); // nothing runs: no second on_halted
    assert_eq!(starts.load(Ordering::SeqCst), 1);
    assert_eq!(halts.load(Ordering::SeqCst), 1);
}

#[test]
fn worker_threads_run_off_the_tick_and_halts_cancel_them() {
    let mut reg = Registry::new();
    reg.register(
        NodeTypeInfo::new("Sum", Category::Action, "sums 1..=n on a thread").port(input::<i64>("n", "how far")),
        |b| {
            let n = b.input::<i64>("n")?;
            Ok(Leaf::stateful(Worker::new(
                move |ctx: &mut Ctx<'_>| {
                    let n = n.get(ctx)?;
                    let job: Job<i64> = Box::new(move |cancel: &Cancel| {
                        let mut s = 0;
                        for i in 1..=n {
                            if cancel.is_cancelled() {
                                return -1;
                            }
                            if n > 1000 {
                                std::thread::sleep(Duration::from_micros(50));
                            }
                            s += i;
                        }
                        s
                    });
                    Ok(job)
                },
                |_, s| Ok(if s == 5050 { Status::Success } else { Status::Failure }),
            )))
        },
    );
    let file = TreeFile::parse(&one("Sum: {n: 100}"), "w.yaml", &reg).unwrap();
    let mut tree = file.build(&reg, None, Arc::new(WallClock::default())).unwrap();
    let end = run(&mut tree, RunOptions { period: 0.5, max_ticks: Some(100) }).unwrap();
    assert_eq!(end, RunEnd::Finished(Status::Success));
    // The worker's wake-up made the tick come long before the 0.5 s period.
    assert!(tree.clock().now() < 0.4, "{}", tree.clock().now());
    let file = TreeFile::parse(&one("Sum: {n: 100000}"), "w.yaml", &reg).unwrap();
    let mut tree = file.build(&reg, None, Arc::new(WallClock::default())).unwrap();
    assert_eq!(tree.tick_once().unwrap(), Status::Running);
    tree.halt_tree();
    assert_eq!(tree.status(), Status::Idle);
}

#[test]
fn futures_are_polled_per_tick_and_their_waker_asks_for_a_tick() {
    struct YieldOnce(bool);
    impl std::future::Future for YieldOnce {
        type Output = NodeResult;
        fn poll(mut self: std::pin::Pin<&mut Self>, cx: &mut std::task::Context<'_>) -> std::task::Poll<NodeResult> {
            if self.0 {
                std::task::Poll::Ready(Ok(Status::Success))
            } else {
                self.0 = true;
                cx.waker().wake_by_ref();
                std::task::Poll::Pending
            }
        }
    }
    let mut reg = Registry::new();
    reg.register(NodeTypeInfo::new("Async", Category::Action, "a future"), |_| {
        Ok(Leaf::stateful(FutureAction::new(|_| Ok(Box::pin(YieldOnce(false))))))
    });
    let mut t = harness_with(&one("Async"), &reg);
    assert_eq!(t.tick(), Status::Running);
    assert!(t.tree.wake_requested());
    assert_eq!(t.tick(), Status::Success);
}

#[test]
fn run_time_errors_name_the_node_and_halt_the_tree() {
    let mut reg = Registry::new();
    reg.register(NodeTypeInfo::new("Liar", Category::Action, "sync but says running"), |_| {
        Ok(Leaf::sync(|_: &mut Ctx<'_>| Ok(Status::Running)))
    });
    let mut t = harness_with(&one("Sequence:\n  - TestAction: {results: [success]}\n  - Liar: {name: liar}"), &reg);
    let e = t.tree.tick_once().unwrap_err();
    assert_eq!(e.to_string(), "Sequence[0]/liar: a synchronous action returned Running");
    assert_eq!(t.tree.status(), Status::Idle);
    // Reading an input that was declared but never set.
    let yaml = "trees:\n  T:\n    inputs: {pause: float}\n    root:\n      Sleep: {seconds: $pause}\n";
    let mut t = harness_with(yaml, &Registry::new());
    let e = t.tree.tick_once().unwrap_err();
    assert!(e.to_string().contains("blackboard key `pause` is not set"), "{e}");
}

#[test]
fn the_runner_ticks_at_its_period_on_the_clock() {
    let reg = Registry::new();
    let file = TreeFile::parse(&one("Sleep: {seconds: 0.1}"), "s.yaml", &reg).unwrap();
    let mut tree = file.build(&reg, None, Arc::new(WallClock::default())).unwrap();
    let end = run(&mut tree, RunOptions { period: 0.02, max_ticks: None }).unwrap();
    assert_eq!(end, RunEnd::Finished(Status::Success));
    let t = tree.clock().now();
    assert!((0.1..0.3).contains(&t), "{t}");
    assert!(tree.tick_count() <= 8, "{}", tree.tick_count());
    let file = TreeFile::parse(&one("TestAction: {results: [running]}"), "s.yaml", &reg).unwrap();
    let mut tree = file.build(&reg, None, Arc::new(WallClock::default())).unwrap();
    let end = run(&mut tree, RunOptions { period: 0.001, max_ticks: Some(5) }).unwrap();
    assert_eq!(end, RunEnd::TickLimit);
    assert_eq!(tree.node("TestAction[0]").unwrap().halts, 1);
}

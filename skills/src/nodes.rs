//! The skills as behaviour-tree nodes. Each node is thin: it reads its ports, runs one
//! [`Site`] method — on a worker thread when it moves the machine or plans, so the tick never
//! blocks — and writes its ports. Halting a running node stops the machine. The manifests
//! register without a site (so trees validate with no machine present); building a tree
//! needs the `Arc<Site>` resource.

use crate::excavator::Cancelled;
use crate::wall::site::{Grasps, Reorientation, Site};
use cairn_bt::action::worker::{Cancel, Worker};
use cairn_bt::port::PortSpec;
use cairn_bt::registry::{Build, Category, NodeTypeInfo, Registry};
use cairn_bt::value::{FromValue, IntoValue, PortType, Value};
use cairn_bt::{Ctx, Leaf, NodeError, NodeResult, PortDir, Status};
use cairn_drivers::stone::StoneId;
use std::sync::Arc;

impl FromValue for Grasps {
    const TYPE: PortType = PortType::Named("Grasps");
    fn from_value(v: &Value) -> Option<Self> {
        v.downcast_ref::<Grasps>().cloned()
    }
}

impl IntoValue for Grasps {
    fn into_value(self) -> Value {
        Value::any("Grasps", self)
    }
}

impl FromValue for Reorientation {
    const TYPE: PortType = PortType::Named("Reorientation");
    fn from_value(v: &Value) -> Option<Self> {
        v.downcast_ref::<Reorientation>().cloned()
    }
}

impl IntoValue for Reorientation {
    fn into_value(self) -> Value {
        Value::any("Reorientation", self)
    }
}

fn stone_port() -> PortSpec {
    PortSpec::input::<Arc<str>>("stone", "The stone's catalog id.")
}

fn error_port() -> PortSpec {
    PortSpec::output::<Arc<str>>("error", "Why the skill failed (written on failure).")
}

fn grasps_in() -> PortSpec {
    PortSpec::typed("grasps", PortDir::In, PortType::Named("Grasps"), "The ranked grasps and which is next.")
}

fn reorientation_in() -> PortSpec {
    PortSpec::typed("reorientation", PortDir::In, PortType::Named("Reorientation"), "The reorientation plan.")
}

fn stone_id(ctx: &Ctx<'_>, port: &cairn_bt::Input<Arc<str>>) -> Result<StoneId, NodeError> {
    let s = port.get(ctx)?;
    s.parse::<StoneId>().map_err(|e| NodeError(format!("`{s}` is not a stone id: {e}")))
}

type Work<T> = Box<dyn FnOnce(&Site, Cancelled<'_>) -> T + Send>;

/// A node whose work runs on a worker: `start` reads the ports into the work, `finish`
/// writes the result; a halt cancels the work and stops the machine.
fn on_worker<T: Send + 'static>(
    site: Arc<Site>,
    skill: &'static str,
    mut start: impl FnMut(&mut Ctx<'_>) -> Result<(Option<StoneId>, Work<T>), NodeError> + Send + 'static,
    finish: impl FnMut(&mut Ctx<'_>, T) -> NodeResult + Send + 'static,
) -> Leaf {
    Leaf::stateful(Worker::new(
        move |ctx| {
            let (stone, work) = start(ctx)?;
            let site = site.clone();
            Ok(Box::new(move |cancel: &Cancel| {
                let _machine = site.take_machine();
                site.doing(skill, stone.as_ref());
                let cancelled = || cancel.is_cancelled();
                let r = work(&site, &cancelled);
                if cancel.is_cancelled() {
                    site.stop();
                }
                r
            }) as cairn_bt::action::worker::Job<T>)
        },
        finish,
    ))
}

/// Finishes a `Result<(), String>` skill: Success, or Failure with the reason on `error`.
fn done(
    error: cairn_bt::Output<Arc<str>>,
    skill: &'static str,
) -> impl FnMut(&mut Ctx<'_>, Result<(), String>) -> NodeResult {
    move |ctx, r| match r {
        Ok(()) => Ok(Status::Success),
        Err(e) => {
            tracing::info!(skill, "failed: {e}");
            error.set(ctx, Arc::from(e.as_str()));
            Ok(Status::Failure)
        }
    }
}

fn site(b: &Build<'_>) -> Result<Arc<Site>, String> {
    b.resource::<Site>()
}

/// A skill's work on the machine.
type MachineWork = fn(&Site, Cancelled<'_>) -> Result<(), String>;
/// A skill's work on one stone.
type StoneWork = fn(&Site, &StoneId, Cancelled<'_>) -> Result<(), String>;

/// Registers a node whose work needs only the machine: an `error` port, Success or Failure.
fn machine_skill(r: &mut Registry, info: NodeTypeInfo, skill: &'static str, work: MachineWork) {
    r.register(info.port(error_port()), move |b| {
        let error = b.output::<Arc<str>>("error")?;
        Ok(on_worker(
            site(b)?,
            skill,
            move |_| Ok((None, Box::new(move |s: &Site, c: Cancelled<'_>| work(s, c)) as Work<_>)),
            done(error, skill),
        ))
    });
}

/// Registers a planning node: plans for the stone its `stone` port names and writes the
/// plan to the output port `out`; fails with the reason on `error`.
fn planner_skill<T: IntoValue + Send + 'static>(
    r: &mut Registry,
    info: NodeTypeInfo,
    skill: &'static str,
    out: PortSpec,
    plan: fn(&Site, &StoneId) -> Result<T, String>,
) {
    let out_name = out.name;
    r.register(info.port(stone_port()).port(out).port(error_port()), move |b| {
        let (stone, error) = (b.input::<Arc<str>>("stone")?, b.output::<Arc<str>>("error")?);
        let out = b.output::<T>(out_name)?;
        Ok(on_worker(
            site(b)?,
            skill,
            move |ctx| {
                let id = stone_id(ctx, &stone)?;
                Ok((Some(id.clone()), Box::new(move |s: &Site, _: Cancelled<'_>| plan(s, &id)) as Work<_>))
            },
            move |ctx, r: Result<T, String>| match r {
                Ok(v) => {
                    out.set(ctx, v);
                    Ok(Status::Success)
                }
                Err(e) => {
                    tracing::info!(skill, "failed: {e}");
                    error.set(ctx, Arc::from(e.as_str()));
                    Ok(Status::Failure)
                }
            },
        ))
    });
}

/// Registers a node that carries out a step of the reorientation plan on its
/// `reorientation` port.
fn reorientation_skill(
    r: &mut Registry,
    info: NodeTypeInfo,
    skill: &'static str,
    work: fn(&Site, &Reorientation, Cancelled<'_>) -> Result<(), String>,
) {
    r.register(info.port(reorientation_in()).port(error_port()), move |b| {
        let (plan, error) = (b.input::<Reorientation>("reorientation")?, b.output::<Arc<str>>("error")?);
        Ok(on_worker(
            site(b)?,
            skill,
            move |ctx| {
                let p = plan.get(ctx)?;
                Ok((Some(p.stone.clone()), Box::new(move |s: &Site, c: Cancelled<'_>| work(s, &p, c)) as Work<_>))
            },
            done(error, skill),
        ))
    });
}

/// Registers a node whose work is on the stone its `stone` port names.
fn stone_skill(r: &mut Registry, info: NodeTypeInfo, skill: &'static str, work: StoneWork) {
    r.register(info.port(stone_port()).port(error_port()), move |b| {
        let (stone, error) = (b.input::<Arc<str>>("stone")?, b.output::<Arc<str>>("error")?);
        Ok(on_worker(
            site(b)?,
            skill,
            move |ctx| {
                let id = stone_id(ctx, &stone)?;
                Ok((Some(id.clone()), Box::new(move |s: &Site, c: Cancelled<'_>| work(s, &id, c)) as Work<_>))
            },
            done(error, skill),
        ))
    });
}

/// Registers the skill nodes and their port types.
pub fn register(r: &mut Registry) {
    r.register_type("Grasps");
    r.register_type("Reorientation");
    let action = |name, what| NodeTypeInfo::new(name, Category::Action, what);
    let condition = |name, what| NodeTypeInfo::new(name, Category::Condition, what);

    r.register(
        action("NextStone", "The next stone of the wall plan still to place; fails when none is left.")
            .port(PortSpec::output::<Arc<str>>("stone", "The stone's catalog id.")),
        |b| {
            let s = site(b)?;
            let out = b.output::<Arc<str>>("stone")?;
            Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| match s.next_stone() {
                Some(id) => {
                    out.set(ctx, Arc::from(id.as_str()));
                    Ok(Status::Success)
                }
                None => Ok(Status::Failure),
            }))
        },
    );
    r.register(
        action(
            "Defer",
            "Puts a stone perception has not found behind the other pending stones, once (moving them may \
             uncover it); fails when it was found, was put back before, or no other stone waits.",
        )
        .port(stone_port())
        .port(PortSpec::input::<Arc<str>>("reason", "Why it is put back.").with_default("not found")),
        |b| {
            let s = site(b)?;
            let (stone, reason) = (b.input::<Arc<str>>("stone")?, b.input::<Arc<str>>("reason")?);
            Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| {
                let id = stone_id(ctx, &stone)?;
                Ok(if s.defer(&id, &reason.get(ctx)?) { Status::Success } else { Status::Failure })
            }))
        },
    );
    r.register(
        action("MarkFailed", "Gives up on a stone: the report lists it as failed with the reason; succeeds.")
            .port(stone_port())
            .port(PortSpec::input::<Arc<str>>("reason", "Why.").with_default("no reason given")),
        |b| {
            let s = site(b)?;
            let (stone, reason) = (b.input::<Arc<str>>("stone")?, b.input::<Arc<str>>("reason")?);
            Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| {
                let id = stone_id(ctx, &stone)?;
                s.mark_failed(&id, &reason.get(ctx)?);
                Ok(Status::Success)
            }))
        },
    );
    machine_skill(
        r,
        action(
            "Scan",
            "Moves the arm through the scan views, captures every LiDAR, and makes the merged cloud the map.",
        ),
        "Scan",
        |s, c| s.scan(c),
    );
    stone_skill(
        r,
        action(
            "Localize",
            "Finds the stone in the map (identifying the dump's stones the first time) by ICP of its model.",
        ),
        "Localize",
        |s, id, _| s.localize(id),
    );
    planner_skill(
        r,
        action(
            "PlanGrasp",
            "Plans ranked grasps placing the stone from where it lies; fails with the reason when none survives.",
        ),
        "PlanGrasp",
        PortSpec::typed("grasps", PortDir::Out, PortType::Named("Grasps"), "The ranked grasps."),
        |s, id| s.plan_grasp(id),
    );
    r.register(condition("HasCollisionFreeGrasp", "Whether a planned grasp is left to try.").port(grasps_in()), |b| {
        let g = b.input::<Grasps>("grasps")?;
        Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| {
            Ok(if g.get(ctx).is_ok_and(|g| g.current().is_some()) { Status::Success } else { Status::Failure })
        }))
    });
    r.register(
        action("NextGrasp", "Moves on to the next-ranked grasp; fails when none is left.").port(PortSpec::typed(
            "grasps",
            PortDir::InOut,
            PortType::Named("Grasps"),
            "The ranked grasps.",
        )),
        |b| {
            let (input, out) = (b.input::<Grasps>("grasps")?, b.output::<Grasps>("grasps")?);
            Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| {
                let mut g = input.get(ctx)?;
                g.next += 1;
                let left = g.current().is_some();
                out.set(ctx, g);
                Ok(if left { Status::Success } else { Status::Failure })
            }))
        },
    );
    r.register(
        action("ExecuteGrasp", "Opens, approaches by the current grasp, closes, lifts a little and verifies the hold.")
            .port(grasps_in())
            .port(error_port()),
        |b| {
            let s = site(b)?;
            let (g, error) = (b.input::<Grasps>("grasps")?, b.output::<Arc<str>>("error")?);
            Ok(on_worker(
                s,
                "ExecuteGrasp",
                move |ctx| {
                    let g = g.get(ctx)?;
                    Ok((
                        Some(g.stone.clone()),
                        Box::new(move |s: &Site, c: Cancelled<'_>| s.execute_grasp(&g, c)) as Work<_>,
                    ))
                },
                done(error, "ExecuteGrasp"),
            ))
        },
    );
    r.register(condition("IsHolding", "Whether the jaws hold a stone as they closed on it."), |b| {
        let s = site(b)?;
        Ok(Leaf::sync(move |_: &mut Ctx<'_>| Ok(if s.holding() { Status::Success } else { Status::Failure })))
    });
    r.register(
        condition(
            "DetectSlip",
            "Succeeds when the held stone slipped (load under half the expected, or the jaws moved 3 cm); records the slip and writes what was seen to `error`.",
        )
        .port(PortSpec::output::<Arc<str>>("error", "What the slip was (written when one is detected).")),
        |b| {
            let s = site(b)?;
            let error = b.output::<Arc<str>>("error")?;
            Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| {
                Ok(match s.detect_slip() {
                    Some(why) => {
                        error.set(ctx, Arc::from(why.as_str()));
                        Status::Success
                    }
                    None => Status::Failure,
                })
            }))
        },
    );
    machine_skill(
        r,
        action("InHandRefine", "Holds the stone before the cabin LiDARs and corrects how it sits in the jaws by ICP."),
        "InHandRefine",
        |s, c| s.in_hand_refine(c),
    );
    machine_skill(
        r,
        action(
            "Carry",
            "Carries the held stone to its pre-place pose (lift, transit, back along the placement direction); when no safe motion exists, sets it down and fails (an out-of-wall placement).",
        ),
        "Carry",
        |s, c| s.carry(c),
    );
    machine_skill(
        r,
        action(
            "Place",
            "From the pre-place pose: moves the stone into its slot along the placement direction, releases it, backs out.",
        ),
        "Place",
        |s, c| s.place(c),
    );
    stone_skill(
        r,
        condition(
            "IsPlaced",
            "Scans and localizes the stone: succeeds when it rests within 5 cm and 5° of its desired pose, or when it \
             rests in the wall out of tolerance (it is left there, given up with its error); fails when it fell off.",
        ),
        "IsPlaced",
        |s, id, c| s.is_placed(id, c),
    );
    stone_skill(
        r,
        action(
            "RelocalizeAfterSlip",
            "Lowers a slipping stone to the ground and opens (when one is held), then scans and localizes the stone again.",
        ),
        "RelocalizeAfterSlip",
        |s, id, c| {
            s.relocalize_after_slip(c)?;
            s.park(c)?;
            s.scan(c)?;
            s.localize(id)
        },
    );
    r.register(
        condition(
            "DriverAlive",
            "Whether the machine's driver is there (its liveliness token); fails the moment it goes away.",
        ),
        |b| {
            let s = site(b)?;
            Ok(Leaf::sync(move |_: &mut Ctx<'_>| Ok(if s.driver_alive() { Status::Success } else { Status::Failure })))
        },
    );
    r.register(
        action(
            "WaitForDriver",
            "Waits for the machine's driver to come back (restarted, perhaps from a snapshot); fails after the timeout.",
        )
        .port(PortSpec::input::<f64>("timeout", "How long to wait, s.").with_default(300.0))
        .port(error_port()),
        |b| {
            let (timeout, error) = (b.input::<f64>("timeout")?, b.output::<Arc<str>>("error")?);
            Ok(on_worker(
                site(b)?,
                "WaitForDriver",
                move |ctx| {
                    let t = std::time::Duration::from_secs_f64(timeout.get(ctx)?.clamp(0.0, 86_400.0));
                    Ok((None, Box::new(move |s: &Site, c: Cancelled<'_>| s.wait_for_driver(t, c)) as Work<_>))
                },
                done(error, "WaitForDriver"),
            ))
        },
    );
    machine_skill(
        r,
        action(
            "Recover",
            "After the driver came back: sets down what the jaws hold, parks, scans, and checks every stone is where \
             it was believed (a placed stone found elsewhere is pending again).",
        ),
        "Recover",
        |s, c| s.recover(c),
    );
    machine_skill(r, action("Park", "Moves the arm to its carry pose high above the site."), "Park", |s, c| s.park(c));
    planner_skill(
        r,
        action(
            "PlanReorientation",
            "Plans a reorientation through the flipping zone (Section IV): zone grasp, intermediate pose by settling, flip grasp.",
        ),
        "PlanReorientation",
        PortSpec::typed("reorientation", PortDir::Out, PortType::Named("Reorientation"), "The plan."),
        |s, id| s.plan_reorientation(id),
    );
    reorientation_skill(
        r,
        action(
            "MoveToFlippingZone",
            "Picks the stone by the plan's zone grasps and sets it down in the flipping zone.",
        ),
        "MoveToFlippingZone",
        |s, p, c| s.move_to_flipping_zone(p, c),
    );
    reorientation_skill(
        r,
        action(
            "Reorient",
            "In the flipping zone: grasps by the flip grasp, lifts, turns the stone and releases it at the intermediate pose.",
        ),
        "Reorient",
        |s, p, c| s.reorient(p, c),
    );
}

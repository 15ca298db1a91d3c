//! Built-in leaves: AlwaysSuccess, AlwaysFailure, SetBlackboard, Sleep, the scripted test
//! nodes, and the adapters for long work: worker threads and Rust futures.

pub mod future;
pub mod test_nodes;
pub mod worker;

use crate::node::{Ctx, Leaf, NodeResult, StatefulAction};
use crate::port::PortDir;
use crate::registry::{Category, NodeTypeInfo, Registry, input, port};
use crate::status::Status;
use crate::value::{PortType, Value};

pub(crate) fn register(r: &mut Registry) {
    r.register(NodeTypeInfo::new("AlwaysSuccess", Category::Action, "Succeeds."), |_| {
        Ok(Leaf::sync(|_: &mut Ctx<'_>| Ok(Status::Success)))
    });
    r.register(NodeTypeInfo::new("AlwaysFailure", Category::Action, "Fails."), |_| {
        Ok(Leaf::sync(|_: &mut Ctx<'_>| Ok(Status::Failure)))
    });
    r.register(
        NodeTypeInfo::new("SetBlackboard", Category::Action, "Writes `value` to the key given as `output_key`.")
            .port(port("value", PortDir::In, PortType::Any, "The value to write (a literal or a key)."))
            .port(port("output_key", PortDir::Out, PortType::Any, "The key to write, e.g. `$target`.").needed()),
        |b| {
            let value = b.input::<Value>("value")?;
            let out = b.output::<Value>("output_key")?;
            Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| {
                let v = value.get(ctx)?;
                out.set(ctx, v);
                Ok(Status::Success)
            }))
        },
    );
    r.register(
        NodeTypeInfo::new(
            "Sleep",
            Category::Action,
            "Returns Running for `seconds` of the tree's clock, then succeeds.",
        )
        .port(input::<f64>("seconds", "How long, seconds.")),
        |b| Ok(Leaf::stateful(Sleep { seconds: b.input("seconds")?, deadline: 0.0 })),
    );
    r.register(
        NodeTypeInfo::new("UnsetBlackboard", Category::Action, "Removes the value of the key given as `key`.")
            .port(port("key", PortDir::Out, PortType::Any, "The key to clear, e.g. `$target`.").needed()),
        |b| {
            let key = match b.raw("key")? {
                crate::port::Binding::Entry(e) => *e,
                _ => return Err("`key` names a blackboard key".into()),
            };
            Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| {
                ctx.blackboard_mut().unset(key);
                Ok(Status::Success)
            }))
        },
    );
    r.register(
        NodeTypeInfo::new("Script", Category::Action, "Runs a script (assignments with `:=` and `=`); succeeds.")
            .port(port("code", PortDir::In, PortType::Script, "The script.")),
        |b| {
            let code = b.script("code")?;
            Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| {
                code.eval(ctx.blackboard_mut()).map_err(crate::node::NodeError)?;
                Ok(Status::Success)
            }))
        },
    );
    r.register(
        NodeTypeInfo::new(
            "ScriptCondition",
            Category::Condition,
            "Succeeds when the script's value is true, else fails.",
        )
        .port(port("code", PortDir::In, PortType::Script, "The condition.")),
        |b| {
            let code = b.script("code")?;
            Ok(Leaf::sync(move |ctx: &mut Ctx<'_>| {
                let ok = code.eval_bool(ctx.blackboard_mut()).map_err(crate::node::NodeError)?;
                Ok(if ok { Status::Success } else { Status::Failure })
            }))
        },
    );
    test_nodes::register(r);
}

struct Sleep {
    seconds: crate::port::Input<f64>,
    deadline: f64,
}

impl StatefulAction for Sleep {
    fn on_start(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        let s = self.seconds.get(ctx)?;
        if !(s > 0.0) {
            return Ok(Status::Success);
        }
        self.deadline = ctx.now() + s;
        ctx.wake_at(self.deadline);
        Ok(Status::Running)
    }
    fn on_running(&mut self, ctx: &mut Ctx<'_>) -> NodeResult {
        if ctx.now() >= self.deadline {
            return Ok(Status::Success);
        }
        ctx.wake_at(self.deadline);
        Ok(Status::Running)
    }
    fn on_halted(&mut self, _ctx: &mut Ctx<'_>) {}
}

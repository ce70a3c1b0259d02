//! Leaves: the built-in actions and conditions, and the API for writing new ones.
//!
//! A stateful, non-blocking action implements [`StatefulAction`] (start / running / halted
//! callbacks, like BehaviorTree.CPP's `StatefulActionNode`) and is wrapped in [`Action`]; a
//! condition implements [`ConditionCheck`] and is wrapped in [`Condition`]. Long work goes to
//! a [`worker::Worker`] thread and the action stays `Running`: a tick must never block.

mod builtin;
pub mod script;
pub mod scripted;
pub mod worker;

pub use builtin::{AlwaysFailure, AlwaysSuccess, CheckExpr, SetBlackboard, UnsetBlackboard, Wait};

use crate::tree::node::{Behavior, Ctx, Halt, Status};
use crate::tree::ports::PortSpec;
use crate::tree::registry::{
    Category, Children, NodeKind, Registry, boxed, seconds_port, status_of,
};
use crate::tree::value::{STATUS_ENUM, Type, Value};
use scripted::{CallLog, Scripted};

/// A non-blocking action with a lifecycle.
pub trait StatefulAction: Send {
    /// Called on the first tick of a run. Returns Running, Success or Failure.
    fn on_start(&mut self, ctx: &mut Ctx) -> Status;
    /// Called on each later tick while the action is running.
    fn on_running(&mut self, ctx: &mut Ctx) -> Status;
    /// Called once per tick after a halt until it returns `Done`: bring the hardware to a
    /// safe state here (open the hand, stop the arm), taking as many ticks as needed.
    fn on_halted(&mut self, _ctx: &mut Ctx) -> Halt {
        Halt::Done
    }
}

/// Runs a [`StatefulAction`] as a tree node.
pub struct Action<A> {
    pub inner: A,
    running: bool,
}

impl<A: StatefulAction> Action<A> {
    pub fn new(inner: A) -> Self {
        Action {
            inner,
            running: false,
        }
    }
}

impl<A: StatefulAction> Behavior for Action<A> {
    #[inline]
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let s = if self.running {
            self.inner.on_running(ctx)
        } else {
            self.inner.on_start(ctx)
        };
        self.running = s == Status::Running;
        s
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        if !self.running {
            return Halt::Done;
        }
        let h = self.inner.on_halted(ctx);
        if h == Halt::Done {
            self.running = false;
        }
        h
    }
}

/// A condition: answers immediately, never runs.
pub trait ConditionCheck: Send {
    fn check(&mut self, ctx: &mut Ctx) -> bool;
}

/// Runs a [`ConditionCheck`] as a tree node.
pub struct Condition<C>(pub C);

impl<C: ConditionCheck> Behavior for Condition<C> {
    #[inline]
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if self.0.check(ctx) {
            Status::Success
        } else {
            Status::Failure
        }
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Halt {
        Halt::Done
    }
}

/// The built-in leaves.
pub(crate) fn register(r: &mut Registry) {
    use Category::Action as Act;
    use Children as C;
    r.register(NodeKind::new(
        "AlwaysSuccess",
        Act,
        C::None,
        "Succeeds.",
        |_| boxed(AlwaysSuccess),
    ));
    r.register(NodeKind::new(
        "AlwaysFailure",
        Act,
        C::None,
        "Fails.",
        |_| boxed(AlwaysFailure),
    ));
    r.register(
        NodeKind::new(
            "Wait",
            Act,
            C::None,
            "Runs for `seconds` of the tree's clock, then succeeds.",
            |a| boxed(Action::new(Wait::new(a.input("seconds")?))),
        )
        .port(seconds_port(
            "how long (a literal or a key, read when the wait starts)",
        ))
        .port_alias("msec", "seconds", 1e-3),
    );
    r.alias("Sleep", "Wait");
    r.register(
        NodeKind::new(
            "SetBlackboard",
            Act,
            C::None,
            "Writes `value` (a literal or `{another_key}`) to the blackboard key `key`; the key takes the value's type.",
            |a| boxed(SetBlackboard { value: a.input("value")?, key: a.output("key")? }),
        )
        .port(PortSpec::output("key", Type::Any, "the key to write, as \"{key}\""))
        .port(PortSpec::input("value", Type::Any, "the value to write"))
        .port_alias("output_key", "key", 1.0)
        .copying("key", "value"),
    );
    r.register(
        NodeKind::new(
            "UnsetBlackboard",
            Act,
            C::None,
            "Removes the value of the blackboard key `key` (later reads find it unset); succeeds.",
            |a| {
                let key = a.output("key")?;
                if key.slot().is_none() {
                    return Err("`key` names the key to clear, as \"{key}\"".into());
                }
                boxed(UnsetBlackboard { key })
            },
        )
        .port(PortSpec::output(
            "key",
            Type::Any,
            "the key to clear, as \"{key}\"",
        )),
    );
    r.register(
        NodeKind::new(
            "Condition",
            Category::Condition,
            C::None,
            "Succeeds when the condition over blackboard values holds, e.g. \"{grip_force} > 2.5 && !{dropped}\"; it may assign first (\"{n} += 1; {n} > 3\"), as BT.CPP's ScriptCondition.",
            |a| boxed(Condition(CheckExpr(a.expr("if")?))),
        )
        .port(PortSpec::input("if", Type::Expr, "the condition"))
        .port_alias("code", "if", 1.0),
    );
    r.alias("ScriptCondition", "Condition");
    script::register(r);
    r.register(
        NodeKind::new(
            "Scripted",
            Act,
            C::None,
            "Test leaf: plays back `results` one per tick (repeating the last) and takes `halt_ticks` ticks to halt; records its calls when the registry holds a CallLog.",
            |a| {
                let results = match a.literal::<Value>("results")? {
                    Value::Array(items) => items.iter().map(status_of).collect::<Vec<_>>(),
                    _ => return Err("`results` must be a list".into()),
                };
                if results.is_empty() {
                    return Err("`results` must not be empty".into());
                }
                let halt_ticks: i64 = a.literal("halt_ticks")?;
                let log = a.resources.get::<CallLog>().cloned();
                boxed(Scripted::new(a.name, results, halt_ticks.clamp(0, u32::MAX as i64) as u32, log))
            },
        )
        .port(PortSpec::literal("results", Type::Array(Box::new(Type::Enum(&STATUS_ENUM))), "results to return: Running, Success, Failure"))
        .port(PortSpec::literal("halt_ticks", Type::Int, "ticks a halt takes while running").with_default(1i64).with_range(0.0, 1e6)),
    );
}

//! `LoopInt`, `LoopDouble`, `LoopBool`, `LoopString`: run the child once per element of a
//! queue (BT.CPP's LoopNode).
//!
//! Each run takes the next element, writes it to `value` and ticks the child; one element
//! per tick, so a queue of N takes N + 1 ticks and ends with `if_empty` (Success by
//! default). A child that fails ends the loop with Failure; a running child is ticked
//! again without taking an element. A literal queue (`[1, 2, 3]`, in XML `1;2;3`) is
//! copied afresh for every run; a queue in a blackboard key is consumed: each element
//! taken is removed from the key, as BT.CPP's shared queue is.

use std::collections::VecDeque;

use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Node, Status};
use crate::tree::ports::{Input, Output, PortSpec};
use crate::tree::registry::{Category, Children, NodeKind, Registry};
use crate::tree::value::{STATUS_ENUM, Type, Value};

pub struct Loop {
    queue: Input<Value>,
    value: Output<Value>,
    if_empty: Status,
    child: [Node; 1],
    /// A literal queue's elements left in this run.
    left: VecDeque<Value>,
    /// A run is under way.
    active: bool,
    child_running: bool,
    finishing: Finishing,
}

impl Loop {
    pub fn new(queue: Input<Value>, value: Output<Value>, if_empty: Status, child: Node) -> Self {
        Loop {
            queue,
            value,
            if_empty,
            child: [child],
            left: VecDeque::new(),
            active: false,
            child_running: false,
            finishing: Finishing::default(),
        }
    }

    /// The next element: from the literal's copy, or taken out of the key.
    fn pop(&mut self, ctx: &mut Ctx) -> Result<Option<Value>, String> {
        let Some(slot) = self.queue.slot() else {
            return Ok(self.left.pop_front());
        };
        let (first, rest) = match ctx.bb.get(slot) {
            None => return Ok(None), // no queue: as BT.CPP, the loop is empty
            Some(Value::Array(items)) => match items.split_first() {
                None => return Ok(None),
                Some((first, rest)) => (first.clone(), Value::Array(rest.into())),
            },
            // A list of numbers from a file (LoopDouble).
            Some(Value::Vector(items)) => match items.split_first() {
                None => return Ok(None),
                Some((first, rest)) => (Value::Float(*first), Value::Vector(rest.into())),
            },
            Some(other) => return Err(format!("the queue holds {}", other.ty().with_article())),
        };
        ctx.bb.set(slot, rest).map_err(|e| e.to_string())?;
        Ok(Some(first))
    }

    fn end(&mut self, s: Status, ctx: &mut Ctx) -> Status {
        self.active = false;
        self.child_running = false;
        self.finishing.begin(s, &mut self.child, ctx)
    }
}

impl Behavior for Loop {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.child, ctx) {
            return s;
        }
        if !self.active {
            self.child_running = false;
            if let Ok(Value::Array(items)) = self.queue.value(ctx.bb)
                && self.queue.slot().is_none()
            {
                self.left = items.iter().cloned().collect();
            }
        }
        if !self.child_running {
            match self.pop(ctx) {
                Ok(Some(v)) => {
                    if let Err(e) = self.value.set(ctx.bb, v) {
                        tracing::warn!("Loop: {e}");
                        return self.end(Status::Failure, ctx);
                    }
                }
                Ok(None) => return self.end(self.if_empty, ctx),
                Err(e) => {
                    tracing::warn!("Loop: {e}");
                    return self.end(Status::Failure, ctx);
                }
            }
        }
        self.active = true;
        let s = self.child[0].tick(ctx);
        self.child_running = s == Status::Running;
        match s {
            Status::Failure => self.end(Status::Failure, ctx),
            Status::Running => Status::Running,
            // Done with this element: the next one on the next tick.
            _ => {
                self.child[0].halt(ctx);
                Status::Running
            }
        }
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        let h = self.finishing.halt(&mut self.child, ctx);
        if h == Halt::Done {
            self.active = false;
            self.child_running = false;
        }
        h
    }

    fn children(&self) -> &[Node] {
        &self.child
    }

    fn marks_running(&self) -> bool {
        true
    }
}

pub(crate) fn register(r: &mut Registry) {
    let kinds: [(&'static str, Type, &'static str); 4] = [
        (
            "LoopInt",
            Type::Int,
            "Runs its child once per int of `queue`, each written to `value` first; one per tick, then returns `if_empty`. Fails when the child fails. A queue in a key is consumed.",
        ),
        (
            "LoopDouble",
            Type::Float,
            "Runs its child once per number of `queue`, each written to `value` first; one per tick, then returns `if_empty`. Fails when the child fails. A queue in a key is consumed.",
        ),
        (
            "LoopBool",
            Type::Bool,
            "Runs its child once per bool of `queue`, each written to `value` first; one per tick, then returns `if_empty`. Fails when the child fails. A queue in a key is consumed.",
        ),
        (
            "LoopString",
            Type::Str,
            "Runs its child once per string of `queue`, each written to `value` first; one per tick, then returns `if_empty`. Fails when the child fails. A queue in a key is consumed.",
        ),
    ];
    for (name, ty, doc) in kinds {
        r.register(
            NodeKind::new(name, Category::Decorator, Children::One, doc, |a| {
                let if_empty = super::super::registry::status_of(&a.literal::<Value>("if_empty")?);
                let (queue, value) = (a.input("queue")?, a.output("value")?);
                let child = a
                    .children
                    .into_iter()
                    .next()
                    .ok_or("a loop needs a child")?;
                Ok(Box::new(Loop::new(queue, value, if_empty, child)))
            })
            .port(PortSpec::input(
                "queue",
                Type::Array(Box::new(ty.clone())),
                "the elements: a list, or a key holding one (consumed)",
            ))
            .port(PortSpec::output(
                "value",
                ty,
                "where each element is written before the child runs",
            ))
            .port(
                PortSpec::literal(
                    "if_empty",
                    Type::Enum(&STATUS_ENUM),
                    "the result once the queue is empty: Success, Failure or Skipped",
                )
                .with_default(Value::Enum(&STATUS_ENUM, 0)),
            ),
        );
    }
}

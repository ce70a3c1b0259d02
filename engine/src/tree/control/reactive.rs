//! `ReactiveSequence` and `ReactiveFallback`: re-check every child from the first, each tick.
//!
//! When a child is running, every other child is halted (so at most one child is active);
//! an earlier child that changes its mind preempts a later running one. Results are
//! reported only after the preempted children have finished halting.

use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Node, Status, halt_others};

pub struct Reactive {
    children: Vec<Node>,
    /// `Success` for ReactiveSequence (move on when a child succeeds), `Failure` for
    /// ReactiveFallback.
    advance_on: Status,
    finishing: Finishing,
}

impl Reactive {
    pub fn sequence(children: Vec<Node>) -> Self {
        Reactive {
            children,
            advance_on: Status::Success,
            finishing: Finishing::default(),
        }
    }
    pub fn fallback(children: Vec<Node>) -> Self {
        Reactive {
            children,
            advance_on: Status::Failure,
            finishing: Finishing::default(),
        }
    }
}

impl Behavior for Reactive {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.children, ctx) {
            return s;
        }
        for i in 0..self.children.len() {
            let s = self.children[i].tick(ctx);
            if s == Status::Running {
                halt_others(&mut self.children, i, ctx);
                return Status::Running;
            }
            if s != self.advance_on {
                return self.finishing.begin(s, &mut self.children, ctx);
            }
        }
        self.finishing
            .begin(self.advance_on, &mut self.children, ctx)
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        self.finishing.halt(&mut self.children, ctx)
    }

    fn children(&self) -> &[Node] {
        &self.children
    }
}

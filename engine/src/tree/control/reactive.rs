//! `ReactiveSequence` and `ReactiveFallback`: re-check every child from the first, each tick.
//!
//! When a child is running, every other child is halted (so at most one child is active);
//! an earlier child that changes its mind preempts a later running one. A preemption waits
//! for the halt: the preempting child had its one tick (that tick is how it preempted, as
//! in BehaviorTree.CPP), then no child is ticked until the preempted one is at rest: past
//! that one tick, the two never act together. Results are reported only after the
//! preempted children have finished halting.

use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Leaving, Node, Status};

pub struct Reactive {
    children: Vec<Node>,
    /// `Success` for ReactiveSequence (move on when a child succeeds), `Failure` for
    /// ReactiveFallback.
    advance_on: Status,
    /// A preempted child still halting.
    leaving: Leaving,
    finishing: Finishing,
}

impl Reactive {
    pub fn sequence(children: Vec<Node>) -> Self {
        Self::new(children, Status::Success)
    }
    pub fn fallback(children: Vec<Node>) -> Self {
        Self::new(children, Status::Failure)
    }
    fn new(children: Vec<Node>, advance_on: Status) -> Self {
        Reactive {
            children,
            advance_on,
            leaving: Leaving::default(),
            finishing: Finishing::default(),
        }
    }
}

impl Behavior for Reactive {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.children, ctx) {
            return s;
        }
        if !self.leaving.settled(&mut self.children, ctx) {
            return Status::Running;
        }
        let mut all_skipped = true;
        for i in 0..self.children.len() {
            let s = self.children[i].tick(ctx);
            all_skipped &= s == Status::Skipped;
            match s {
                Status::Running => {
                    for j in (0..self.children.len()).filter(|j| *j != i) {
                        self.leaving.leave(j, &mut self.children, ctx);
                    }
                    return Status::Running;
                }
                // Reset, so that it can be skipped (or run) afresh next tick, as BT.CPP does.
                Status::Skipped => {
                    if !self.leaving.leave(i, &mut self.children, ctx) {
                        return Status::Running;
                    }
                }
                s if s != self.advance_on => {
                    return self.finishing.begin(s, &mut self.children, ctx);
                }
                _ => {}
            }
        }
        let result = match all_skipped {
            true => Status::Skipped,
            false => self.advance_on,
        };
        self.finishing.begin(result, &mut self.children, ctx)
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        let h = self.finishing.halt(&mut self.children, ctx);
        if h == Halt::Done {
            self.leaving.clear();
        }
        h
    }

    fn children(&self) -> &[Node] {
        &self.children
    }

    fn marks_running(&self) -> bool {
        true
    }
}

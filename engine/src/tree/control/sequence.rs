//! `Sequence`, `SequenceWithMemory`, `Fallback`: run children in order.
//!
//! All three resume at the running child on the next tick (they are not reactive). They
//! differ in what ends them and what they remember after a failure: `Sequence` restarts
//! from the first child; `SequenceWithMemory` retries the failed child and skips those that
//! already succeeded, also after a halt (as BehaviorTree.CPP does). Like BT.CPP's, a
//! `SequenceWithMemory` gives the tick back after a child that started and succeeded in
//! the same tick (it returns Running and goes on with the next child on the next tick);
//! BT.CPP's `AsyncSequence` and `AsyncFallback` are Sequence and Fallback that do the same.

use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Node, Status};

/// Which result moves to the next child.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    Sequence { memory: bool },
    Fallback,
}

pub struct Ordered {
    children: Vec<Node>,
    current: usize,
    mode: Mode,
    /// Give the tick back after a child that started and finished in it (SequenceWithMemory,
    /// AsyncSequence, AsyncFallback).
    yields: bool,
    /// Children skipped in this run; when all were, the node is skipped too (BT.CPP).
    skipped: usize,
    /// A run is under way (the count of skipped children belongs to it).
    active: bool,
    finishing: Finishing,
}

impl Ordered {
    pub fn sequence(children: Vec<Node>) -> Self {
        Self::new(children, Mode::Sequence { memory: false })
    }
    pub fn sequence_with_memory(children: Vec<Node>) -> Self {
        Self::yielding(Self::new(children, Mode::Sequence { memory: true }))
    }
    pub fn fallback(children: Vec<Node>) -> Self {
        Self::new(children, Mode::Fallback)
    }
    /// BT.CPP's AsyncSequence: a Sequence that gives the tick back between children.
    pub fn async_sequence(children: Vec<Node>) -> Self {
        Self::yielding(Self::new(children, Mode::Sequence { memory: false }))
    }
    /// BT.CPP's AsyncFallback: a Fallback that gives the tick back between children.
    pub fn async_fallback(children: Vec<Node>) -> Self {
        Self::yielding(Self::new(children, Mode::Fallback))
    }
    fn new(children: Vec<Node>, mode: Mode) -> Self {
        Ordered {
            children,
            current: 0,
            mode,
            yields: false,
            skipped: 0,
            active: false,
            finishing: Finishing::default(),
        }
    }
    fn yielding(self) -> Self {
        Ordered {
            yields: true,
            ..self
        }
    }
}

impl Behavior for Ordered {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.children, ctx) {
            return s;
        }
        let (advance_on, end_with) = match self.mode {
            Mode::Sequence { .. } => (Status::Success, Status::Failure),
            Mode::Fallback => (Status::Failure, Status::Success),
        };
        if !self.active {
            self.skipped = 0;
        }
        self.active = true;
        while self.current < self.children.len() {
            let started_now = self.children[self.current].status() == Status::Idle;
            let s = self.children[self.current].tick(ctx);
            if s == Status::Running {
                return Status::Running;
            }
            if s == end_with {
                if self.mode != (Mode::Sequence { memory: true }) {
                    self.current = 0;
                }
                self.active = false;
                return self.finishing.begin(end_with, &mut self.children, ctx);
            }
            self.current += 1;
            if s == Status::Skipped {
                self.skipped += 1;
                continue;
            }
            if self.yields && started_now && self.current < self.children.len() {
                return Status::Running;
            }
        }
        self.current = 0;
        self.active = false;
        let result = match self.skipped == self.children.len() {
            true => Status::Skipped,
            false => advance_on,
        };
        self.finishing.begin(result, &mut self.children, ctx)
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        let h = self.finishing.halt(&mut self.children, ctx);
        if h == Halt::Done {
            self.active = false;
            if self.mode != (Mode::Sequence { memory: true }) {
                self.current = 0;
            }
        }
        h
    }

    fn marks_running(&self) -> bool {
        true
    }

    fn children(&self) -> &[Node] {
        &self.children
    }
}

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

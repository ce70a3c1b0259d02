//! Built-in leaves: AlwaysSuccess, AlwaysFailure, Wait, SetBlackboard, Condition.

use std::time::Duration;

use crate::tree::expr::Expr;
use crate::tree::node::{Behavior, Ctx, Halt, Status};
use crate::tree::ports::{Input, Output};
use crate::tree::value::Value;

use super::{ConditionCheck, StatefulAction};

pub struct AlwaysSuccess;
pub struct AlwaysFailure;

impl Behavior for AlwaysSuccess {
    #[inline]
    fn tick(&mut self, _: &mut Ctx) -> Status {
        Status::Success
    }
    fn halt(&mut self, _: &mut Ctx) -> Halt {
        Halt::Done
    }
}

impl Behavior for AlwaysFailure {
    #[inline]
    fn tick(&mut self, _: &mut Ctx) -> Status {
        Status::Failure
    }
    fn halt(&mut self, _: &mut Ctx) -> Halt {
        Halt::Done
    }
}

/// Runs for a duration of the tree's clock, then succeeds.
pub struct Wait {
    /// Seconds: a literal or a key, read when the wait starts.
    pub seconds: Input<f64>,
    duration: Duration,
    started: Duration,
}

impl Wait {
    pub fn new(seconds: Input<f64>) -> Self {
        Wait {
            seconds,
            duration: Duration::ZERO,
            started: Duration::ZERO,
        }
    }
}

impl StatefulAction for Wait {
    fn on_start(&mut self, ctx: &mut Ctx) -> Status {
        let seconds = match self.seconds.get(ctx.bb) {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("Wait: {e}");
                return Status::Failure;
            }
        };
        let Ok(duration) = Duration::try_from_secs_f64(seconds) else {
            tracing::warn!("Wait: {seconds} is not a duration in seconds");
            return Status::Failure;
        };
        self.duration = duration;
        self.started = ctx.now;
        self.on_running(ctx)
    }
    fn on_running(&mut self, ctx: &mut Ctx) -> Status {
        if ctx.now.saturating_sub(self.started) >= self.duration {
            Status::Success
        } else {
            Status::Running
        }
    }
}

/// Writes a value (a literal or another key's value) to a blackboard key.
pub struct SetBlackboard {
    pub value: Input<Value>,
    pub key: Output<Value>,
}

impl Behavior for SetBlackboard {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let written = match self.value.get(ctx.bb) {
            Ok(v) => self.key.set(ctx.bb, v).map_err(|e| e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        match written {
            Ok(()) => Status::Success,
            Err(e) => {
                tracing::warn!("SetBlackboard: {e}");
                Status::Failure
            }
        }
    }
    fn halt(&mut self, _: &mut Ctx) -> Halt {
        Halt::Done
    }
}

/// Removes a key's value; always succeeds.
pub struct UnsetBlackboard {
    pub key: Output<Value>,
}

impl Behavior for UnsetBlackboard {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.key.slot() {
            ctx.bb.unset(s);
        }
        Status::Success
    }
    fn halt(&mut self, _: &mut Ctx) -> Halt {
        Halt::Done
    }
}

/// Succeeds when its expression over blackboard values is true. An expression that cannot
/// be evaluated (a key not yet set) fails, with a warning naming the key.
pub struct CheckExpr(pub Expr);

impl ConditionCheck for CheckExpr {
    fn check(&mut self, ctx: &mut Ctx) -> bool {
        self.0.eval(ctx.bb).unwrap_or_else(|e| {
            tracing::warn!("Condition: {e}");
            false
        })
    }
}

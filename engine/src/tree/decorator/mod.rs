//! Decorators: nodes with one child that change its result or when it runs.
//!
//! Every decorator reports its result only once its child is back at rest, and when it
//! stops a running child (Timeout, Precondition) it waits for the child's halt to finish.

pub mod queue;
pub mod updated;

use std::time::Duration;

use crate::tree::expr::Expr;
use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Node, Status};
use crate::tree::ports::{Input, PortSpec};
use crate::tree::registry::{
    BuildArgs, Category, Children, NodeKind, Registry, boxed, one, seconds_port, status_of,
};
use crate::tree::value::{STATUS_ENUM, Type, Value};

/// What a decorator does with its child's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// Swap Success and Failure.
    Inverter,
    ForceSuccess,
    ForceFailure,
    /// Re-run the child after a failure, up to `attempts` runs in all (-1 = forever).
    /// As in BehaviorTree.CPP, a run that started in this tick ends the tick (Running);
    /// after a run that began in an earlier tick, the next one starts in this tick.
    Retry,
    /// Re-run the child after a success, `cycles` runs in all (-1 = forever); when to
    /// start the next run as for `Retry`.
    Repeat,
    /// Re-run the child after every success; fail when it fails.
    KeepRunningUntilFailure,
    /// Fail (halting the child) when the child has run longer than its `seconds`.
    Timeout,
    /// Wait `seconds` before starting the child.
    Delay,
    /// Run the child once; afterwards return Success (`then_skip`) or its remembered result.
    RunOnce {
        then_skip: bool,
    },
}

/// The number a decorator reads (Retry's attempts, Timeout's seconds): a literal or a
/// blackboard key, as in BehaviorTree.CPP. Counts are read on every check, durations when
/// the timer starts.
pub enum Param {
    None,
    Count(Input<i64>),
    Seconds(Input<f64>),
}

pub struct Decorator {
    kind: Kind,
    param: Param,
    child: [Node; 1],
    /// Runs counted by Retry/Repeat.
    count: i64,
    /// When Timeout/Delay started, and the duration it read then.
    started: Option<(Duration, Duration)>,
    /// RunOnce's remembered result (survives halts: once means once).
    once: Option<Status>,
    finishing: Finishing,
}

impl Decorator {
    pub fn new(kind: Kind, child: Node) -> Self {
        Self::with_param(kind, Param::None, child)
    }

    pub fn with_param(kind: Kind, param: Param, child: Node) -> Self {
        Decorator {
            kind,
            param,
            child: [child],
            count: 0,
            started: None,
            once: None,
            finishing: Finishing::default(),
        }
    }

    fn finish(&mut self, s: Status, ctx: &mut Ctx) -> Status {
        self.count = 0;
        self.started = None;
        self.finishing.begin(s, &mut self.child, ctx)
    }

    /// The count (`-1`: no limit), or why it cannot be had.
    fn count(&self, ctx: &Ctx) -> Result<i64, String> {
        let Param::Count(c) = &self.param else {
            return Err("no count".into());
        };
        match c.get(ctx.bb) {
            Ok(n) if n >= -1 => Ok(n),
            Ok(n) => Err(format!("the count is {n}; -1 (no limit) or more")),
            Err(e) => Err(e.to_string()),
        }
    }

    /// The duration, or why it cannot be had.
    fn duration(&self, ctx: &Ctx) -> Result<Duration, String> {
        let Param::Seconds(s) = &self.param else {
            return Err("no duration".into());
        };
        let s = s.get(ctx.bb).map_err(|e| e.to_string())?;
        Duration::try_from_secs_f64(s).map_err(|_| format!("{s} is not a duration in seconds"))
    }

    /// Fails the node with a reason (a count or duration its key could not give).
    fn refuse(&mut self, why: &str, ctx: &mut Ctx) -> Status {
        tracing::warn!("{:?}: {why}", self.kind);
        self.finish(Status::Failure, ctx)
    }

    /// Resets the finished child so it starts afresh next tick, and keeps running.
    fn again(&mut self, ctx: &mut Ctx) -> Status {
        self.child[0].halt(ctx);
        Status::Running
    }

    /// Retry and Repeat: runs the child until a run ends with `until` or `limit` runs
    /// (-1: no limit) are done. A child that started its run in this tick gets no second
    /// start in it, so a child that finishes at once cannot spin inside one tick.
    fn repeat(&mut self, until: Status, ctx: &mut Ctx) -> Status {
        let otherwise = match until {
            Status::Success => Status::Failure,
            _ => Status::Success,
        };
        loop {
            let limit = match self.count(ctx) {
                Ok(n) => n,
                Err(e) => return self.refuse(&e, ctx),
            };
            if limit >= 0 && self.count >= limit {
                return self.finish(otherwise, ctx);
            }
            let started_now = self.child[0].status() == Status::Idle;
            let s = self.child[0].tick(ctx);
            if s == Status::Running {
                return s;
            }
            if s == until || s == Status::Skipped {
                return self.finish(s, ctx);
            }
            self.count += 1;
            if limit >= 0 && self.count >= limit {
                return self.finish(otherwise, ctx);
            }
            if started_now {
                return self.again(ctx);
            }
            self.child[0].halt(ctx);
        }
    }
}

impl Behavior for Decorator {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.child, ctx) {
            return s;
        }
        match self.kind {
            Kind::Timeout | Kind::Delay => {
                let (start, limit) = match self.started {
                    Some(running) => running,
                    None => match self.duration(ctx) {
                        Ok(d) => *self.started.insert((ctx.now, d)),
                        Err(e) => return self.refuse(&e, ctx),
                    },
                };
                let elapsed = ctx.now.saturating_sub(start);
                match self.kind {
                    Kind::Timeout if elapsed >= limit => {
                        return self.finish(Status::Failure, ctx);
                    }
                    Kind::Delay if elapsed < limit => return Status::Running,
                    _ => {}
                }
            }
            Kind::RunOnce { then_skip } => {
                if let Some(r) = self.once {
                    return if then_skip { Status::Skipped } else { r };
                }
            }
            Kind::Retry => return self.repeat(Status::Success, ctx),
            Kind::Repeat => return self.repeat(Status::Failure, ctx),
            _ => {}
        }
        let s = self.child[0].tick(ctx);
        if s == Status::Running {
            return s;
        }
        let result = match (self.kind, s) {
            // A skipped child: the decorator is skipped too, but KeepRunningUntilFailure
            // keeps running (BT.CPP); RunOnce has not run yet.
            (Kind::KeepRunningUntilFailure, Status::Skipped) => return self.again(ctx),
            (_, Status::Skipped) => Status::Skipped,
            (Kind::Inverter, Status::Success) => Status::Failure,
            (Kind::Inverter, _) => Status::Success,
            (Kind::ForceSuccess, _) => Status::Success,
            (Kind::ForceFailure, _) => Status::Failure,
            (Kind::KeepRunningUntilFailure, Status::Success) => return self.again(ctx),
            (Kind::RunOnce { .. }, s) => {
                self.once = Some(s);
                s
            }
            (_, s) => s,
        };
        self.finish(result, ctx)
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        let h = self.finishing.halt(&mut self.child, ctx);
        if h == Halt::Done {
            self.count = 0;
            self.started = None;
        }
        h
    }

    fn children(&self) -> &[Node] {
        &self.child
    }

    /// As BT.CPP's decorators, but a RunOnce that skips a later run stays Idle.
    fn marks_running(&self) -> bool {
        !matches!(self.kind, Kind::RunOnce { .. }) || self.once.is_none()
    }
}

/// `Precondition`: tick the child if a condition holds; otherwise return `otherwise`.
///
/// As in BehaviorTree.CPP, the condition is checked before the child starts, and a child
/// that started runs to its end. With `recheck` it is checked on every tick: if it turns
/// false while the child is running, the child is halted and `otherwise` is returned once
/// it is at rest. A condition that cannot be evaluated (a key not yet set) counts as
/// false, with a warning.
pub struct Precondition {
    condition: Expr,
    otherwise: Status,
    recheck: bool,
    child: [Node; 1],
    finishing: Finishing,
}

impl Precondition {
    pub fn new(condition: Expr, otherwise: Status, recheck: bool, child: Node) -> Self {
        Precondition {
            condition,
            otherwise,
            recheck,
            child: [child],
            finishing: Finishing::default(),
        }
    }
}

impl Behavior for Precondition {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.child, ctx) {
            return s;
        }
        let started = self.child[0].status() != Status::Idle;
        let holds = (started && !self.recheck)
            || self.condition.eval(ctx.bb).unwrap_or_else(|e| {
                tracing::warn!("Precondition: {e}; treating the condition as false");
                false
            });
        if !holds {
            return self.finishing.begin(self.otherwise, &mut self.child, ctx);
        }
        let s = self.child[0].tick(ctx);
        if s == Status::Running {
            return s;
        }
        self.finishing.begin(s, &mut self.child, ctx)
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        self.finishing.halt(&mut self.child, ctx)
    }

    fn children(&self) -> &[Node] {
        &self.child
    }
}

/// The decorators.
pub(crate) fn register(r: &mut Registry) {
    use Category::Decorator as Deco;
    use Children as C;
    let deco = |name, doc, kind: fn(&BuildArgs) -> Result<Kind, String>| {
        NodeKind::new(name, Deco, C::One, doc, move |a| {
            let k = kind(&a)?;
            boxed(Decorator::new(k, one(a.children)))
        })
    };
    // A count of runs, as Retry and Repeat take it.
    let runs_port = |name| {
        PortSpec::input(
            name,
            Type::Int,
            "runs in all, -1 for no limit (a literal or a key)",
        )
        .with_range(-1.0, f64::INFINITY)
    };
    // Decorators with a count or a duration: a literal or a blackboard key (as in BT.CPP).
    let counted = |name, doc, kind: Kind, port: &'static str| {
        NodeKind::new(name, Deco, C::One, doc, move |a| {
            let param = match kind {
                Kind::Retry | Kind::Repeat => Param::Count(a.input(port)?),
                _ => Param::Seconds(a.input(port)?),
            };
            boxed(Decorator::with_param(kind, param, one(a.children)))
        })
    };
    r.register(deco(
        "Inverter",
        "Swaps its child's Success and Failure.",
        |_| Ok(Kind::Inverter),
    ));
    r.register(deco(
        "ForceSuccess",
        "Succeeds whenever its child finishes.",
        |_| Ok(Kind::ForceSuccess),
    ));
    r.register(deco(
        "ForceFailure",
        "Fails whenever its child finishes.",
        |_| Ok(Kind::ForceFailure),
    ));
    r.register(
        counted(
            "Retry",
            "Re-runs its child after a failure, up to `attempts` runs in all; fails when they are used up. A run that started and failed in one tick is retried on the next tick, one that began earlier at once.",
            Kind::Retry,
            "attempts",
        )
        .port(runs_port("attempts"))
        .port_alias("num_attempts", "attempts", 1.0),
    );
    r.alias("RetryUntilSuccessful", "Retry");
    r.register(
        counted(
            "Repeat",
            "Re-runs its child after each success, `cycles` runs in all; fails as soon as the child fails. When the next run starts as for Retry.",
            Kind::Repeat,
            "cycles",
        )
        .port(runs_port("cycles"))
        .port_alias("num_cycles", "cycles", 1.0),
    );
    r.register(deco(
        "KeepRunningUntilFailure",
        "Re-runs its child after every success and stays Running; fails when the child fails.",
        |_| Ok(Kind::KeepRunningUntilFailure),
    ));
    r.register(
        counted(
            "Timeout",
            "Fails, halting its child, once the child has run for `seconds` of the tree's clock.",
            Kind::Timeout,
            "seconds",
        )
        .port(seconds_port(
            "time limit (a literal or a key, read when the timer starts)",
        ))
        .port_alias("msec", "seconds", 1e-3),
    );
    r.register(
        counted(
            "Delay",
            "Waits `seconds` of the tree's clock (Running), then runs its child.",
            Kind::Delay,
            "seconds",
        )
        .port(seconds_port(
            "time to wait (a literal or a key, read when the wait starts)",
        ))
        .port_alias("delay_msec", "seconds", 1e-3),
    );
    r.register(
        deco(
            "RunOnce",
            "Runs its child to completion once; afterwards returns Skipped (`then_skip`, as BT.CPP) or the remembered result, without ticking it.",
            |a| Ok(Kind::RunOnce { then_skip: a.literal("then_skip")? }),
        )
        .port(PortSpec::literal("then_skip", Type::Bool, "after the first run return Skipped instead of the remembered result").with_default(true)),
    );
    r.register(
        NodeKind::new(
            "Precondition",
            Deco,
            C::One,
            "Checks the condition `if` before its child starts (as BehaviorTree.CPP): while it holds the child runs to its end; otherwise returns `else`. With `recheck: true` the condition is checked on every tick and a running child is halted when it turns false.",
            |a| {
                let otherwise = status_of(&a.literal::<Value>("else")?);
                let recheck = a.literal::<bool>("recheck")?;
                boxed(Precondition::new(a.expr("if")?, otherwise, recheck, one(a.children)))
            },
        )
        .port(PortSpec::input("if", Type::Expr, "condition over blackboard keys, e.g. \"{force} < 5.0\""))
        .port(PortSpec::literal("else", Type::Enum(&STATUS_ENUM), "result while the condition is false: Failure, Success, Running or Skipped").with_default(Value::Enum(&STATUS_ENUM, 1)))
        .port(PortSpec::literal("recheck", Type::Bool, "check the condition on every tick, halting the running child when it turns false").with_default(false)),
    );

    queue::register(r);
    updated::register(r);
}

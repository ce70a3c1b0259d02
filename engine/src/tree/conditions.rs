//! BehaviorTree.CPP's pre- and post-condition attributes, accepted on any node.
//!
//! Pre-conditions are checked when the node is about to start (it is Idle), in BT.CPP's
//! order; the first that fires gives the node's result without ticking it:
//! `_failureIf` (Failure), `_successIf` (Success), `_skipIf` (Skipped), and `_while`
//! (Skipped when false). While the node runs only `_while` is checked: when it turns
//! false the node is halted and, once at rest, returns Skipped.
//!
//! Post-conditions are scripts: `_onSuccess` or `_onFailure`, then `_post`, run when the
//! node finishes (also when a pre-condition gave the result), and `_onHalted` when a halt
//! of a running node completes. They see what the node wrote and cannot change its result.
//! A pre-condition that cannot be evaluated (a key not yet set) fails the node, with the
//! reason in the log (BT.CPP throws out of the tick).

use std::sync::LazyLock;

use super::blackboard::Blackboard;
use super::expr::Expr;
use super::node::Status;
use super::ports::PortSpec;
use super::value::Type;

/// The attributes, as ports any node accepts.
pub static PORTS: LazyLock<[PortSpec; 8]> = LazyLock::new(|| {
    let cond = |name, doc| PortSpec::input(name, Type::Expr, doc);
    let script = |name, doc| PortSpec::input(name, Type::Script, doc);
    [
        cond(
            "_failureIf",
            "before the node starts: when true, it fails without running",
        ),
        cond(
            "_successIf",
            "before the node starts: when true, it succeeds without running",
        ),
        cond(
            "_skipIf",
            "before the node starts: when true, it is skipped",
        ),
        cond(
            "_while",
            "checked before the node starts and while it runs: when false it is skipped (halted first if running)",
        ),
        script("_onSuccess", "script run when the node succeeds"),
        script("_onFailure", "script run when the node fails"),
        script(
            "_onHalted",
            "script run when a halt of the running node completes",
        ),
        script(
            "_post",
            "script run when the node succeeds or fails, after `_onSuccess`/`_onFailure`",
        ),
    ]
});

/// The attribute port called `name`, if it is one.
pub fn port(name: &str) -> Option<&'static PortSpec> {
    PORTS.iter().find(|p| p.name == name)
}

/// The compiled attributes of one node.
#[derive(Default, Clone, Debug)]
pub struct Conditions {
    failure_if: Option<Expr>,
    success_if: Option<Expr>,
    skip_if: Option<Expr>,
    while_true: Option<Expr>,
    on_success: Option<Expr>,
    on_failure: Option<Expr>,
    on_halted: Option<Expr>,
    post: Option<Expr>,
}

/// What the pre-conditions decide before a tick.
#[derive(Debug, PartialEq, Eq)]
pub enum Before {
    /// Tick the node.
    Tick,
    /// Return this result without ticking (Success, Failure or Skipped).
    Result(Status),
    /// `_while` turned false while running: halt, then Skipped.
    Halt,
}

impl Conditions {
    /// The attributes among `exprs` (a node's compiled conditions and scripts, by port);
    /// `None` when it has none.
    pub fn from_exprs(exprs: &[(&'static str, Expr)]) -> Option<Conditions> {
        let mut c = Conditions::default();
        let mut any = false;
        for (name, e) in exprs {
            let slot = match *name {
                "_failureIf" => &mut c.failure_if,
                "_successIf" => &mut c.success_if,
                "_skipIf" => &mut c.skip_if,
                "_while" => &mut c.while_true,
                "_onSuccess" => &mut c.on_success,
                "_onFailure" => &mut c.on_failure,
                "_onHalted" => &mut c.on_halted,
                "_post" => &mut c.post,
                _ => continue,
            };
            *slot = Some(e.clone());
            any = true;
        }
        any.then_some(c)
    }

    /// The pre-conditions for a node whose status is `status`.
    pub fn before(&self, status: Status, bb: &mut Blackboard) -> Before {
        match status {
            Status::Idle => {
                let fired = [
                    (&self.failure_if, Status::Failure),
                    (&self.success_if, Status::Success),
                    (&self.skip_if, Status::Skipped),
                ];
                for (cond, result) in fired {
                    match cond.as_ref().map(|c| holds(c, bb)) {
                        Some(Ok(true)) => return Before::Result(result),
                        Some(Err(())) => return Before::Result(Status::Failure),
                        _ => {}
                    }
                }
                match self.while_true.as_ref().map(|c| holds(c, bb)) {
                    Some(Ok(false)) => Before::Result(Status::Skipped),
                    Some(Err(())) => Before::Result(Status::Failure),
                    _ => Before::Tick,
                }
            }
            Status::Running => match self.while_true.as_ref().map(|c| holds(c, bb)) {
                Some(Ok(false) | Err(())) => Before::Halt,
                _ => Before::Tick,
            },
            _ => Before::Tick,
        }
    }

    /// The post-conditions of a result.
    pub fn after(&self, result: Status, bb: &mut Blackboard) {
        let specific = match result {
            Status::Success => &self.on_success,
            Status::Failure => &self.on_failure,
            _ => return,
        };
        run(specific, bb);
        run(&self.post, bb);
    }

    /// `_onHalted`, once a halt of a running node has completed.
    pub fn halted(&self, bb: &mut Blackboard) {
        run(&self.on_halted, bb);
    }
}

fn holds(c: &Expr, bb: &mut Blackboard) -> Result<bool, ()> {
    c.eval(bb)
        .map_err(|e| tracing::warn!("pre-condition: {e}; the node fails"))
}

fn run(script: &Option<Expr>, bb: &mut Blackboard) {
    if let Some(s) = script
        && let Err(e) = s.execute(bb)
    {
        tracing::warn!("post-condition script: {e}");
    }
}

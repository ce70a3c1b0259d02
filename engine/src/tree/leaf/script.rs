//! `Script`: runs statements that assign blackboard keys (BT.CPP's Script node).

use crate::tree::expr::Expr;
use crate::tree::node::{Behavior, Ctx, Halt, Status};
use crate::tree::ports::PortSpec;
use crate::tree::registry::{Category, Children, NodeKind, Registry};
use crate::tree::value::Type;

/// Runs its script once per tick and succeeds. A statement that cannot run (a key not yet
/// set, an integer overflow) fails the node with the reason; the statements before it
/// have run (BT.CPP throws out of the tick instead).
pub struct Script(pub Expr);

impl Behavior for Script {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        match self.0.execute(ctx.bb) {
            Ok(()) => Status::Success,
            Err(e) => {
                tracing::warn!("Script: {e}");
                Status::Failure
            }
        }
    }
    fn halt(&mut self, _: &mut Ctx) -> Halt {
        Halt::Done
    }
}

pub(crate) fn register(r: &mut Registry) {
    r.register(
        NodeKind::new(
            "Script",
            Category::Action,
            Children::None,
            "Runs `code`, statements separated by `;` that assign blackboard keys (`{n} += 1; {state} := 'open'`), and succeeds; fails if a statement cannot run (a key not set yet, an integer overflow).",
            |a| Ok(Box::new(Script(a.expr("code")?))),
        )
        .port(PortSpec::input("code", Type::Script, "the statements, e.g. \"{tries} += 1; {done} := {tries} >= 3\"")),
    );
}

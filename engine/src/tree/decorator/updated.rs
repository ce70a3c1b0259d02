//! `WasEntryUpdated`, `SkipUnlessUpdated`, `WaitValueUpdate`: act on whether a blackboard
//! key was written since the node last looked (BT.CPP's entry-updated nodes).
//!
//! "Written" counts every write, also of the same value, and the initial value counts as
//! one: the first look sees an update if the key was ever given a value.

use crate::tree::blackboard::{Blackboard, SlotId};
use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Node, Status};
use crate::tree::ports::PortSpec;
use crate::tree::registry::{Category, Children, NodeKind, Registry};
use crate::tree::value::{Type, Value};

/// The version of a key the node saw last.
struct Seen {
    slot: SlotId,
    version: u64,
}

impl Seen {
    fn new(slot: SlotId) -> Self {
        Seen { slot, version: 0 }
    }

    /// Whether the key was written since the last look.
    fn updated(&mut self, bb: &Blackboard) -> bool {
        let now = bb.version(self.slot);
        std::mem::replace(&mut self.version, now) != now
    }
}

/// Succeeds if the key was written since the last tick of this node, else fails.
pub struct WasEntryUpdated(Seen);

impl Behavior for WasEntryUpdated {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        match self.0.updated(ctx.bb) {
            true => Status::Success,
            false => Status::Failure,
        }
    }
    fn halt(&mut self, _: &mut Ctx) -> Halt {
        Halt::Done
    }
}

/// Runs its child only when the key was written since the last look; otherwise returns
/// `otherwise` (Skipped for SkipUnlessUpdated, Running for WaitValueUpdate). A running
/// child runs to its end without another look.
pub struct UnlessUpdated {
    seen: Seen,
    otherwise: Status,
    child: [Node; 1],
    finishing: Finishing,
}

impl Behavior for UnlessUpdated {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.child, ctx) {
            return s;
        }
        let running = self.child[0].status() == Status::Running;
        if !running && !self.seen.updated(ctx.bb) {
            return self.otherwise;
        }
        match self.child[0].tick(ctx) {
            Status::Running => Status::Running,
            s => self.finishing.begin(s, &mut self.child, ctx),
        }
    }

    /// Halts the child (BT.CPP 4.8 leaves it running); what was seen is kept.
    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        self.finishing.halt(&mut self.child, ctx)
    }

    fn children(&self) -> &[Node] {
        &self.child
    }
}

fn entry_port() -> PortSpec {
    PortSpec::input(
        "entry",
        Type::Any,
        "the blackboard key to watch, as \"{key}\"",
    )
}

fn watched(a: &crate::tree::registry::BuildArgs) -> Result<Seen, String> {
    a.input::<Value>("entry")?
        .slot()
        .map(Seen::new)
        .ok_or_else(|| "`entry` names a blackboard key, as \"{key}\"".into())
}

pub(crate) fn register(r: &mut Registry) {
    r.register(
        NodeKind::new(
            "WasEntryUpdated",
            Category::Condition,
            Children::None,
            "Succeeds if the key `entry` was written (even with the same value) since this node last looked, else fails.",
            |a| Ok(Box::new(WasEntryUpdated(watched(&a)?))),
        )
        .port(entry_port()),
    );
    let decorators = [
        (
            "SkipUnlessUpdated",
            Status::Skipped,
            "Runs its child if the key `entry` was written since this node last looked; otherwise returns Skipped. A running child runs to its end.",
        ),
        (
            "WaitValueUpdate",
            Status::Running,
            "Runs its child once the key `entry` is written after this node last looked; until then returns Running. A running child runs to its end.",
        ),
    ];
    for (name, otherwise, doc) in decorators {
        r.register(
            NodeKind::new(name, Category::Decorator, Children::One, doc, move |a| {
                let seen = watched(&a)?;
                let child = a.children.into_iter().next().ok_or("needs a child")?;
                Ok(Box::new(UnlessUpdated {
                    seen,
                    otherwise,
                    child: [child],
                    finishing: Finishing::default(),
                }))
            })
            .port(entry_port()),
        );
    }
}

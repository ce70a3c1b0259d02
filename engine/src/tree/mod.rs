//! The behaviour-tree model: nodes, their statuses and halting, the blackboard and ports,
//! the built-in control nodes, decorators and leaves, and the registry of node kinds.
//!
//! See the crate docs for the semantics table of every built-in node.

pub mod blackboard;
pub mod conditions;
pub mod control;
pub mod decorator;
pub mod expr;
pub mod leaf;
pub mod node;
pub mod ports;
pub mod registry;
pub mod value;

use std::time::Duration;

pub use blackboard::{Blackboard, SlotId, TypeMismatch};
pub use node::{Behavior, Ctx, Halt, Node, NodeId, Observer, Status};
pub use registry::{Registry, Resources};
pub use value::{Pose, Type, Value, Wrench};

/// What is known of a node besides its behaviour, for traces, monitors and reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NodeInfo {
    pub id: NodeId,
    /// The node kind (or the subtree's tree name).
    pub kind: String,
    /// The instance name: the `name:` given in the file, else the kind.
    pub name: String,
    /// Slash-separated instance names from the root.
    pub path: String,
    pub depth: usize,
    /// Where the node is written: `file:line:col`.
    pub location: String,
}

/// A built tree: the root node, its blackboard and what is known of each node.
pub struct Tree {
    pub root: Node,
    pub blackboard: Blackboard,
    /// Indexed by [`NodeId`].
    pub nodes: Vec<NodeInfo>,
    /// Each node's pre- and post-conditions, indexed by [`NodeId`].
    pub conditions: Vec<Option<conditions::Conditions>>,
}

impl Tree {
    /// Ticks the root once at time `now`. A root that finished counts as Idle again (its
    /// children were reset when it finished), so the tree runs afresh, as BT.CPP's does.
    pub fn tick<'a>(
        &'a mut self,
        now: Duration,
        observer: Option<&'a mut (dyn Observer + 'a)>,
    ) -> Status {
        let mut ctx = Ctx {
            bb: &mut self.blackboard,
            now,
            observer,
            conditions: &self.conditions,
        };
        self.root.rest_if_finished(&mut ctx);
        self.root.tick(&mut ctx)
    }

    /// One step of halting the whole tree; call each tick until it returns `Done`.
    pub fn halt<'a>(
        &'a mut self,
        now: Duration,
        observer: Option<&'a mut (dyn Observer + 'a)>,
    ) -> Halt {
        let mut ctx = Ctx {
            bb: &mut self.blackboard,
            now,
            observer,
            conditions: &self.conditions,
        };
        self.root.halt(&mut ctx)
    }

    pub fn status(&self) -> Status {
        self.root.status()
    }

    /// Each node's current status, indexed by [`NodeId`].
    pub fn statuses(&self) -> Vec<Status> {
        let mut out = vec![Status::Idle; self.nodes.len()];
        self.root.visit(&mut |n, _| {
            if let Some(s) = out.get_mut(n.id().0 as usize) {
                *s = n.status();
            }
        });
        out
    }
}

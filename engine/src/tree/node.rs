//! The node model: statuses, the [`Behavior`] trait every node implements, and the
//! [`Node`] cell that records a node's status and enforces the halting protocol.
//!
//! # Halting takes ticks
//!
//! Unlike BehaviorTree.CPP, where `halt()` is one synchronous call, a tendon node may need
//! several ticks to reach a safe state (open the hand, retract the arm). [`Behavior::halt`]
//! is therefore called once per tick until it returns [`Halt::Done`]; in between the node's
//! status is [`Status::Halting`]. A parent that halts a child waits for it: it keeps
//! returning `Running` and only reports its own result once every child it halted is back
//! to `Idle`. Ticking a node that is still halting continues its halt (and reports
//! `Running`); the node starts afresh only after it has come to rest. So a halt, once begun,
//! always completes before the same node moves again.

use std::time::Duration;

use super::blackboard::Blackboard;
use super::conditions::{Before, Conditions};

/// The status of a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Status {
    /// Not started, or reset by its parent.
    Idle,
    Running,
    Success,
    Failure,
    /// Halted and still bringing itself to a safe state.
    Halting,
    /// Returned by a tick, never held: the node did not run (a `_skipIf`, a
    /// SkipUnlessUpdated, every child skipped). As in BehaviorTree.CPP, a skipped node keeps
    /// its status (Idle for a leaf); parents pass it on or move past it.
    Skipped,
}

impl Status {
    pub fn is_done(self) -> bool {
        matches!(self, Status::Success | Status::Failure)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Status::Idle => "Idle",
            Status::Running => "Running",
            Status::Success => "Success",
            Status::Failure => "Failure",
            Status::Halting => "Halting",
            Status::Skipped => "Skipped",
        }
    }
}

/// Progress of a halt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Halt {
    /// The node is back at rest (Idle).
    Done,
    /// The node needs more ticks to reach its safe state.
    Pending,
}

impl Halt {
    /// `Done` only when both are done.
    pub fn and(self, other: Halt) -> Halt {
        if self == Halt::Done && other == Halt::Done {
            Halt::Done
        } else {
            Halt::Pending
        }
    }
}

/// Receives status transitions as they happen (trace files, the live monitor, tests).
pub trait Observer {
    fn on_status(&mut self, node: NodeId, from: Status, to: Status, now: Duration);

    /// Called by the runner after every tick, with the blackboard as the tick left it
    /// (see [`ChangeTracker`](super::blackboard::ChangeTracker) to find what changed).
    fn after_tick(&mut self, _bb: &Blackboard, _now: Duration) {}

    /// Called by a [`Session`](crate::session::Session) before the first tick of a trial,
    /// with the tree's nodes and the clock's time.
    fn on_start(&mut self, _nodes: &[super::NodeInfo], _now: Duration) {}
}

/// Index of a node in its tree (depth-first pre-order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub struct NodeId(pub u32);

/// What a node sees during a tick.
pub struct Ctx<'a> {
    pub bb: &'a mut Blackboard,
    /// The tick's time on the tree's clock (simulated or wall), read once per tick.
    pub now: Duration,
    pub observer: Option<&'a mut dyn Observer>,
    /// The pre- and post-conditions of the tree's nodes, by [`NodeId`] (kept out of the
    /// nodes, so a node without any stays small and its tick fast).
    pub conditions: &'a [Option<Conditions>],
}

impl<'a> Ctx<'a> {
    pub fn new(bb: &'a mut Blackboard, now: Duration) -> Self {
        Ctx {
            bb,
            now,
            observer: None,
            conditions: &[],
        }
    }
}

/// The behaviour of one node. Control nodes and decorators own their children as [`Node`]s.
pub trait Behavior: Send {
    /// Advances the node by one tick. Returns `Running`, `Success`, `Failure` or
    /// `Skipped`.
    fn tick(&mut self, ctx: &mut Ctx) -> Status;

    /// Brings the node back to rest. Called once per tick until it returns `Done`; must
    /// also reset whatever the node remembers of its last run (memory that deliberately
    /// survives a halt is documented per node). Also called on finished nodes to reset them.
    fn halt(&mut self, ctx: &mut Ctx) -> Halt;

    /// The node's children, for introspection (trees, traces, monitors).
    fn children(&self) -> &[Node] {
        &[]
    }

    /// Whether the node counts as Running once ticked, even when the tick returns Skipped
    /// (BT.CPP's control nodes and most decorators set Running before they tick a child; a
    /// parent then halts them like any running child).
    fn marks_running(&self) -> bool {
        false
    }
}

/// A node in a tree: a behaviour plus its id and last status.
pub struct Node {
    id: NodeId,
    status: Status,
    /// It has BT.CPP's `_skipIf`, `_onSuccess`, … attributes, in [`Ctx::conditions`].
    has_conditions: bool,
    behavior: Box<dyn Behavior>,
}

impl Node {
    pub fn new(id: NodeId, behavior: Box<dyn Behavior>) -> Self {
        Node {
            id,
            status: Status::Idle,
            behavior,
            has_conditions: false,
        }
    }

    /// The node has pre- or post-conditions (in the tree's table, by its id).
    pub fn with_conditions(mut self, has: bool) -> Self {
        self.has_conditions = has;
        self
    }

    pub fn id(&self) -> NodeId {
        self.id
    }

    pub fn status(&self) -> Status {
        self.status
    }

    pub fn behavior(&self) -> &dyn Behavior {
        &*self.behavior
    }

    /// Ticks the node. A node that is still halting continues its halt and reports `Running`.
    #[inline(always)]
    pub fn tick(&mut self, ctx: &mut Ctx) -> Status {
        // One test keeps the common path short: a node neither halting nor conditioned.
        if self.has_conditions | (self.status == Status::Halting) {
            return self.tick_slow(ctx);
        }
        let s = self.behavior.tick(ctx);
        debug_assert!(
            !matches!(s, Status::Idle | Status::Halting),
            "tick must return Running, Success, Failure or Skipped"
        );
        if s == Status::Skipped {
            self.skipped(ctx);
        } else {
            self.set_status(ctx, s);
        }
        s
    }

    /// A skipped node keeps its status; one that marks itself running counts as Running.
    #[cold]
    fn skipped(&mut self, ctx: &mut Ctx) {
        if self.status == Status::Idle && self.behavior.marks_running() {
            self.set_status(ctx, Status::Running);
        }
    }

    /// [`Node::tick`] of a node that is halting or has pre- or post-conditions.
    #[cold]
    #[inline(never)]
    fn tick_slow(&mut self, ctx: &mut Ctx) -> Status {
        if self.status == Status::Halting {
            self.halt(ctx);
            return Status::Running;
        }
        let table = ctx.conditions;
        let Some(c) = table.get(self.id.0 as usize).and_then(Option::as_ref) else {
            debug_assert!(false, "a node with conditions outside its tree");
            return Status::Failure;
        };
        match c.before(self.status, ctx.bb) {
            Before::Tick => {
                let s = self.behavior.tick(ctx);
                match s {
                    Status::Skipped => self.skipped(ctx),
                    s => {
                        if s != Status::Running {
                            c.after(s, ctx.bb);
                        }
                        self.set_status(ctx, s);
                    }
                }
                s
            }
            Before::Result(Status::Skipped) => Status::Skipped,
            Before::Result(s) => {
                c.after(s, ctx.bb);
                self.set_status(ctx, s);
                s
            }
            Before::Halt => match self.halt(ctx) {
                Halt::Done => Status::Skipped,
                Halt::Pending => Status::Running,
            },
        }
    }

    /// A finished node back to Idle without a halt: a node reports its result only once its
    /// children are at rest, so only its own status is left to reset (the root's, which
    /// has no parent to reset it).
    pub fn rest_if_finished(&mut self, ctx: &mut Ctx) {
        if self.status.is_done() {
            self.set_status(ctx, Status::Idle);
        }
    }

    /// Halts (or resets) the node; call again each tick while it returns `Pending`.
    #[inline]
    pub fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        if self.status == Status::Idle {
            return Halt::Done;
        }
        match self.behavior.halt(ctx) {
            Halt::Done => {
                if self.has_conditions && matches!(self.status, Status::Running | Status::Halting) {
                    let table = ctx.conditions;
                    if let Some(Some(c)) = table.get(self.id.0 as usize) {
                        c.halted(ctx.bb);
                    }
                }
                self.set_status(ctx, Status::Idle);
                Halt::Done
            }
            Halt::Pending => {
                self.set_status(ctx, Status::Halting);
                Halt::Pending
            }
        }
    }

    #[inline]
    fn set_status(&mut self, ctx: &mut Ctx, s: Status) {
        if s != self.status {
            if let Some(o) = ctx.observer.as_deref_mut() {
                o.on_status(self.id, self.status, s, ctx.now);
            }
            self.status = s;
        }
    }

    /// Visits this node and its descendants depth-first, pre-order.
    pub fn visit(&self, f: &mut dyn FnMut(&Node, usize)) {
        fn go(n: &Node, depth: usize, f: &mut dyn FnMut(&Node, usize)) {
            f(n, depth);
            for c in n.behavior.children() {
                go(c, depth + 1, f);
            }
        }
        go(self, 0, f);
    }
}

/// Halts every node in `nodes`; `Done` once all of them are at rest.
pub fn halt_all(nodes: &mut [Node], ctx: &mut Ctx) -> Halt {
    nodes
        .iter_mut()
        .fold(Halt::Done, |acc, n| acc.and(n.halt(ctx)))
}

/// The child a control node is switching away from. It is halted, and until it is at rest
/// the node ticks no other child, so two branches of one node never act together (one
/// arm is never commanded by the branch that is stopping it and the one taking over).
/// WhileDoElse, Switch, ReactiveSequence and ReactiveFallback share it.
#[derive(Debug, Default, Clone, Copy)]
pub struct Leaving(Option<usize>);

impl Leaving {
    /// One halt step of `child`; `true` if it is at rest. A child still halting is
    /// remembered, and [`Leaving::settled`] continues its halt on the next ticks.
    pub fn leave(&mut self, child: usize, children: &mut [Node], ctx: &mut Ctx) -> bool {
        let done = children[child].halt(ctx) == Halt::Done;
        match (done, self.0) {
            (false, _) => self.0 = Some(child),
            (true, Some(c)) if c == child => self.0 = None,
            _ => {}
        }
        done
    }

    /// Continues the halt of the child being left; `true` once none is left halting.
    pub fn settled(&mut self, children: &mut [Node], ctx: &mut Ctx) -> bool {
        match self.0 {
            None => true,
            Some(c) => self.leave(c, children, ctx),
        }
    }

    /// Forgets the child being left (after the node halted all its children).
    pub fn clear(&mut self) {
        self.0 = None;
    }
}

/// A control node's pending result: after deciding, a node first halts (resets) its
/// children and reports its result only once they are all at rest.
#[derive(Debug, Default, Clone, Copy)]
pub struct Finishing(Option<Status>);

impl Finishing {
    /// Records `result` and tries to finish now: returns `result` if every child is at rest
    /// after one halt step, else `Running` (the node will call [`Finishing::resume`]).
    pub fn begin(&mut self, result: Status, children: &mut [Node], ctx: &mut Ctx) -> Status {
        self.0 = Some(result);
        self.resume(children, ctx).unwrap_or(Status::Running)
    }

    /// If a result is pending, continues halting children; returns the result once done.
    pub fn resume(&mut self, children: &mut [Node], ctx: &mut Ctx) -> Option<Status> {
        let result = self.0?;
        if halt_all(children, ctx) == Halt::Done {
            self.0 = None;
            Some(result)
        } else {
            None
        }
    }

    /// The preamble of a control node's tick: while a result is pending, continue halting
    /// the children and return `Some(Running)`, then `Some(result)`; `None` otherwise.
    pub fn poll(&mut self, children: &mut [Node], ctx: &mut Ctx) -> Option<Status> {
        self.is_pending()
            .then(|| self.resume(children, ctx).unwrap_or(Status::Running))
    }

    /// A control node's halt: halts every child, and forgets a pending result once they
    /// are all at rest.
    pub fn halt(&mut self, children: &mut [Node], ctx: &mut Ctx) -> Halt {
        let h = halt_all(children, ctx);
        if h == Halt::Done {
            self.0 = None;
        }
        h
    }

    pub fn is_pending(&self) -> bool {
        self.0.is_some()
    }
}

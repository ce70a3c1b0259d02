//! `TryCatch`: run the try children as a sequence; if one fails, run the last child
//! (the catch, or cleanup, branch) to its end and then fail.
//!
//! With `catch_on_halt` (off by default, as in BehaviorTree.CPP 4.9's TryCatch), halting the node while
//! the try block is running also runs the cleanup branch: the halt completes once the
//! cleanup has finished. That is what a grasping task needs ("whatever happens, open the
//! hand and retract"). A halt that arrives while the cleanup is already running lets it
//! finish. A halt always ends: a cleanup still running `cleanup_s` after the halt began is
//! halted itself.

use std::time::Duration;

use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Node, Status, halt_all};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Try(usize),
    /// Running the cleanup branch; afterwards report Failure (tick) or Done (halt).
    Catch,
}

pub struct TryCatch {
    children: Vec<Node>,
    catch_on_halt: bool,
    /// How long a halt lets the cleanup run.
    cleanup_limit: Duration,
    /// When the halt began running (or letting finish) the cleanup.
    cleanup_since: Option<Duration>,
    phase: Phase,
    finishing: Finishing,
}

impl TryCatch {
    pub fn new(children: Vec<Node>, catch_on_halt: bool, cleanup_limit: Duration) -> Self {
        TryCatch {
            children,
            catch_on_halt,
            cleanup_limit,
            cleanup_since: None,
            phase: Phase::Try(0),
            finishing: Finishing::default(),
        }
    }

    fn catch_index(&self) -> usize {
        self.children.len() - 1
    }

    /// Runs the cleanup branch one tick; `Some` once it has finished.
    fn run_catch(&mut self, ctx: &mut Ctx) -> Option<Status> {
        let c = self.catch_index();
        let s = self.children[c].tick(ctx);
        (s != Status::Running).then_some(s)
    }
}

impl Behavior for TryCatch {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.children, ctx) {
            return s;
        }
        if let Phase::Try(mut i) = self.phase {
            while i < self.catch_index() {
                match self.children[i].tick(ctx) {
                    Status::Running => {
                        self.phase = Phase::Try(i);
                        return Status::Running;
                    }
                    Status::Success | Status::Skipped => i += 1,
                    _ => break,
                }
            }
            if i == self.catch_index() {
                self.phase = Phase::Try(0);
                return self
                    .finishing
                    .begin(Status::Success, &mut self.children, ctx);
            }
            self.phase = Phase::Catch;
        }
        match self.run_catch(ctx) {
            None => Status::Running,
            Some(_) => {
                self.phase = Phase::Try(0);
                self.finishing
                    .begin(Status::Failure, &mut self.children, ctx)
            }
        }
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        let c = self.catch_index();
        let try_running = matches!(self.phase, Phase::Try(_))
            && self.children[..c]
                .iter()
                .any(|n| matches!(n.status(), Status::Running | Status::Halting));
        if try_running {
            if halt_all(&mut self.children[..c], ctx) == Halt::Pending {
                return Halt::Pending;
            }
            if self.catch_on_halt {
                self.phase = Phase::Catch;
                return Halt::Pending;
            }
        }
        if self.phase == Phase::Catch && self.catch_on_halt_or_running(c) {
            let since = *self.cleanup_since.get_or_insert(ctx.now);
            if ctx.now.saturating_sub(since) < self.cleanup_limit {
                if self.run_catch(ctx).is_none() {
                    return Halt::Pending;
                }
            } else {
                tracing::warn!(
                    "TryCatch: the cleanup was still running {:.1} s after the halt; halting it",
                    self.cleanup_limit.as_secs_f64()
                );
            }
            self.phase = Phase::Try(0);
        }
        let h = self.finishing.halt(&mut self.children, ctx);
        if h == Halt::Done {
            self.phase = Phase::Try(0);
            self.cleanup_since = None;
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

impl TryCatch {
    /// The cleanup still has to run: it was started by a halt, or was already running.
    fn catch_on_halt_or_running(&self, c: usize) -> bool {
        self.catch_on_halt || self.children[c].status() == Status::Running
    }
}

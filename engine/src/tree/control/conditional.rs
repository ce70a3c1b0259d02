//! `IfThenElse` and `WhileDoElse`: a condition child chooses a branch.
//!
//! `IfThenElse` evaluates its condition once per run, then runs the chosen branch to its
//! end. `WhileDoElse` re-evaluates it every tick; when the choice changes, the branch that
//! was running is halted, and the other branch starts only once it is at rest — two
//! branches are never active together. With two children the missing else-branch fails.

use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Leaving, Node, Status};

pub struct IfThenElse {
    children: Vec<Node>,
    /// 0 while the condition runs, then the chosen branch.
    branch: usize,
    finishing: Finishing,
}

impl IfThenElse {
    pub fn new(children: Vec<Node>) -> Self {
        IfThenElse {
            children,
            branch: 0,
            finishing: Finishing::default(),
        }
    }
}

impl Behavior for IfThenElse {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.children, ctx) {
            return s;
        }
        if self.branch == 0 {
            match self.children[0].tick(ctx) {
                Status::Running => return Status::Running,
                // BT.CPP throws here; tendon skips the whole node.
                Status::Skipped => {
                    return self
                        .finishing
                        .begin(Status::Skipped, &mut self.children, ctx);
                }
                Status::Success => self.branch = 1,
                _ if self.children.len() == 3 => self.branch = 2,
                _ => {
                    return self
                        .finishing
                        .begin(Status::Failure, &mut self.children, ctx);
                }
            }
        }
        let s = self.children[self.branch].tick(ctx);
        if s == Status::Running {
            return s;
        }
        self.branch = 0;
        self.finishing.begin(s, &mut self.children, ctx)
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        let h = self.finishing.halt(&mut self.children, ctx);
        if h == Halt::Done {
            self.branch = 0;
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

pub struct WhileDoElse {
    children: Vec<Node>,
    /// The branch the condition turned away from, while it halts.
    leaving: Leaving,
    finishing: Finishing,
}

impl WhileDoElse {
    pub fn new(children: Vec<Node>) -> Self {
        WhileDoElse {
            children,
            leaving: Leaving::default(),
            finishing: Finishing::default(),
        }
    }
}

impl Behavior for WhileDoElse {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.children, ctx) {
            return s;
        }
        let (run, other) = match self.children[0].tick(ctx) {
            Status::Running => return Status::Running,
            // BT.CPP throws here; tendon skips the whole node, halting the branches.
            Status::Skipped => {
                return self
                    .finishing
                    .begin(Status::Skipped, &mut self.children, ctx);
            }
            Status::Success => (1, 2),
            _ if self.children.len() == 3 => (2, 1),
            _ => {
                return self
                    .finishing
                    .begin(Status::Failure, &mut self.children, ctx);
            }
        };
        if other < self.children.len() && !self.leaving.leave(other, &mut self.children, ctx) {
            return Status::Running;
        }
        let s = self.children[run].tick(ctx);
        if s == Status::Running {
            return s;
        }
        self.finishing.begin(s, &mut self.children, ctx)
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        let h = self.finishing.halt(&mut self.children, ctx);
        if h == Halt::Done {
            self.leaving.clear();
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

//! `Switch`: run the child whose case equals a blackboard value, or the last (default) one.
//!
//! The value is read every tick. When it selects another child than the running one, the
//! running child is halted first and the new one starts once it is at rest.

use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Leaving, Node, Status};
use crate::tree::ports::Input;
use crate::tree::value::Value;

pub struct Switch {
    variable: Input<Value>,
    cases: Vec<Value>,
    children: Vec<Node>,
    running: Option<usize>,
    /// The child the variable turned away from, while it halts.
    leaving: Leaving,
    finishing: Finishing,
}

impl Switch {
    /// `children` has one child per case plus the default, last.
    pub fn new(variable: Input<Value>, cases: Vec<Value>, children: Vec<Node>) -> Self {
        debug_assert_eq!(cases.len() + 1, children.len());
        Switch {
            variable,
            cases,
            children,
            running: None,
            leaving: Leaving::default(),
            finishing: Finishing::default(),
        }
    }
}

impl Behavior for Switch {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.children, ctx) {
            return s;
        }
        let selected = match self.variable.value(ctx.bb) {
            Ok(v) => self
                .cases
                .iter()
                .position(|c| c == v || c.clone().coerce(&v.ty()) == *v)
                .unwrap_or(self.cases.len()),
            Err(e) => {
                tracing::warn!("Switch: {e}; taking the default branch");
                self.cases.len()
            }
        };
        if let Some(r) = self.running.filter(|r| *r != selected) {
            if !self.leaving.leave(r, &mut self.children, ctx) {
                return Status::Running;
            }
            self.running = None;
        }
        let s = self.children[selected].tick(ctx);
        if s == Status::Running {
            self.running = Some(selected);
            return s;
        }
        self.running = None;
        self.finishing.begin(s, &mut self.children, ctx)
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        let h = self.finishing.halt(&mut self.children, ctx);
        if h == Halt::Done {
            self.running = None;
            self.leaving.clear();
        }
        h
    }

    fn children(&self) -> &[Node] {
        &self.children
    }
}

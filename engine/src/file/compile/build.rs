//! Building: each kind's factory called bottom-up once the plan has no errors.

use super::*;

impl Compiler<'_> {
    pub(super) fn build(
        &self,
        p: Plan,
        exprs: &mut impl Iterator<Item = Option<Expr>>,
        conditions: &mut Vec<Option<crate::tree::conditions::Conditions>>,
    ) -> Result<Node, Diagnostic> {
        let mut bindings = Vec::new();
        let mut compiled = Vec::new();
        for (name, b) in p.bindings {
            match b {
                PlanBinding::Bound(b) => bindings.push((name, b)),
                PlanBinding::Expr(..) => compiled.push((
                    name,
                    exprs.next().flatten().expect("compiled without errors"),
                )),
            }
        }
        let mut children = Vec::with_capacity(p.children.len());
        for c in p.children {
            children.push(self.build(c, exprs, conditions)?);
        }
        let behavior = match p.kind {
            None => Box::new(SubTreeNode::new(
                children.pop().expect("a subtree has its root"),
            )),
            Some(kind) => {
                let kind = self.registry.get(kind).expect("planned kinds exist");
                (kind.factory)(BuildArgs {
                    name: &p.name,
                    ports: &bindings,
                    exprs: &compiled,
                    children,
                    resources: &self.registry.resources,
                })
                .map_err(|m| Diagnostic::new(p.span, format!("cannot build {}: {m}", kind.name)))?
            }
        };
        let mine = crate::tree::conditions::Conditions::from_exprs(&compiled);
        let has = mine.is_some();
        if let Some(slot) = conditions.get_mut(p.id.0 as usize) {
            *slot = mine;
        }
        Ok(Node::new(p.id, behavior).with_conditions(has))
    }
}

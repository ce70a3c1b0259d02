//! Subtree instances: their own blackboard scope, remapped keys aliasing the parent's.

use super::*;
use crate::tree::conditions;

/// The subtree-call field that remaps every key of the subtree to the caller's key of the
/// same name (BT.CPP's `_autoremap`).
pub(crate) const AUTOREMAP: &str = "_autoremap";

impl Compiler<'_> {
    pub(super) fn plan_subtree(
        &mut self,
        tree: &str,
        span: Span,
        fields: &[Field],
        scope: usize,
        parent_path: &str,
        depth: usize,
    ) -> Option<Plan> {
        if let Some(pos) = self.stack.iter().position(|t| t == tree) {
            let mut chain = self.stack[pos..].to_vec();
            chain.push(tree.to_string());
            self.error(Diagnostic::new(
                span,
                format!("subtree cycle: {}", chain.join(" → ")),
            ));
            return None;
        }
        let name = self.instance_name(fields, tree);
        let (id, path) = self.new_info(tree, &name, parent_path, depth, span);
        let standalone = self.scopes[scope].standalone;
        let mut sub = Scope {
            prefix: format!("{path}/"),
            keys: HashMap::new(),
            used: BTreeSet::new(),
            standalone,
            autoremap: None,
        };
        let mut args = Vec::new();
        let mut bindings = Vec::new();
        for f in fields {
            match f {
                Field::Named { name, .. } if name == "name" => {}
                Field::Named { name, value, .. } if name == AUTOREMAP => match value.kind {
                    AstKind::Bool(on) => sub.autoremap = on.then_some(scope),
                    _ => self.error(Diagnostic::new(
                        value.span,
                        format!("`{AUTOREMAP}` is true or false"),
                    )),
                },
                // BT.CPP's pre- and post-conditions, on the call: they run in the caller's
                // scope, as BT.CPP runs a SubTree node's with its parent's blackboard.
                Field::Named { name, value, .. } if conditions::port(name).is_some() => {
                    let spec = conditions::port(name).expect("checked");
                    let AstKind::Str(text) = &value.kind else {
                        self.error(Diagnostic::new(
                            value.span,
                            format!("`{name}` is written as a string"),
                        ));
                        continue;
                    };
                    self.plan_script(text, value.span, scope);
                    let condition = spec.ty == Type::Expr;
                    bindings.push((
                        spec.name,
                        PlanBinding::Expr(text.clone(), value.span, condition),
                    ));
                }
                Field::Named {
                    name,
                    name_span,
                    value,
                } => {
                    let slot = match &value.kind {
                        AstKind::Str(s) if remap_key(s).is_some() => {
                            let k = remap_key(s).expect("checked");
                            if let Err(m) = check_key_name(&k) {
                                self.error(Diagnostic::new(value.span, m));
                                continue;
                            }
                            self.resolve(scope, &k)
                        }
                        _ => match to_value(value, &Type::Any, self.registry, &self.doc.sources) {
                            Ok(v) => {
                                let slot = self.new_slot(format!("{path}/{name}"), standalone);
                                let by =
                                    format!("the value given at {}", self.location(value.span));
                                let s = &mut self.slots[slot.0 as usize];
                                s.ty = Some(v.ty());
                                s.typed_by = Some((value.span, by));
                                s.initial = Some(v);
                                s.written = true;
                                slot
                            }
                            Err(d) => {
                                self.error(d);
                                continue;
                            }
                        },
                    };
                    sub.keys.insert(name.clone(), slot);
                    args.push((name.clone(), *name_span));
                }
                Field::Positional(v) => self.error(
                    Diagnostic::new(
                        v.span,
                        format!("subtree `{tree}` takes named key remappings, not children"),
                    )
                    .with_help(format!("e.g. {tree}(target: \"{{object_pose}}\")")),
                ),
            }
        }
        self.scopes.push(sub);
        let sub_scope = self.scopes.len() - 1;
        let def = &self.doc.trees[tree];
        self.stack.push(tree.to_string());
        let child = self.plan_node(&def.root, sub_scope, &path, depth + 1);
        self.stack.pop();
        for (arg, arg_span) in args {
            if !self.scopes[sub_scope].used.contains(&arg) {
                let used: Vec<String> = self.scopes[sub_scope].used.iter().cloned().collect();
                let mut d = Diagnostic::new(
                    arg_span,
                    format!("tree `{tree}` does not use a key `{arg}`"),
                );
                d = d.with_help(
                    suggest(&arg, used.iter().map(String::as_str)).unwrap_or_else(|| {
                        match used.is_empty() {
                            true => format!("`{tree}` uses no blackboard keys"),
                            false => format!("its keys: {}", used.join(", ")),
                        }
                    }),
                );
                self.error(d);
            }
        }
        let child = child?;
        Some(Plan {
            id,
            kind: None,
            name: tree.to_string(),
            scope,
            bindings,
            devices: child.devices.clone(),
            children: vec![child],
            span,
        })
    }
}

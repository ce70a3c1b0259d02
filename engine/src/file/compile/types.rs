//! Key types: each port's use of a key unified, the keys values are copied into typed to a
//! fixpoint, keys read but never written, and conditions compiled against the final types.

use super::*;

impl Compiler<'_> {
    /// Records that a port of type `ty` uses `slot` in `dir`, checking the types agree.
    pub(super) fn unify(
        &mut self,
        slot: SlotId,
        ty: &Type,
        dir: Direction,
        span: Span,
        port: &str,
        kind: &str,
    ) {
        let location = self.location(span);
        let s = &mut self.slots[slot.0 as usize];
        if matches!(dir, Direction::Input | Direction::InOut) && s.read_at.is_none() {
            s.read_at = Some(span);
        }
        if matches!(dir, Direction::Output | Direction::InOut) {
            s.written = true;
        }
        if *ty == Type::Any {
            return;
        }
        let Some(have) = s.ty.clone() else {
            s.ty = Some(ty.clone());
            s.typed_by = Some((span, format!("port `{port}` of {kind} at {location}")));
            return;
        };
        let ok = match dir {
            Direction::Input => ty.accepts(&have),
            Direction::Output => have.accepts(ty),
            Direction::InOut => have == *ty,
        };
        if !ok {
            let verb = match dir {
                Direction::Input => "reads",
                Direction::Output => "writes",
                Direction::InOut => "reads and writes",
            };
            let by = s
                .typed_by
                .as_ref()
                .map(|(_, b)| b.clone())
                .unwrap_or_default();
            let name = s.name.clone();
            self.error(
                Diagnostic::new(
                    span,
                    format!(
                        "blackboard key `{name}` is {}, but port `{port}` of {kind} {verb} {}",
                        have.with_article(),
                        ty.with_article()
                    ),
                )
                .with_help(format!(
                    "the key is {} because of {by}",
                    have.with_article()
                )),
            );
        }
    }

    /// Types the keys that values are copied into, to a fixpoint over every copy in the
    /// document (not in planning order), then checks each copy: a key whose type cannot
    /// hold what is copied into it is an error, so no write of a built tree can change a
    /// key's type at run time.
    pub(super) fn infer_flows(&mut self) {
        let source = |slots: &[SlotInfo], scopes: &[Scope], f: &Flow| match &f.from {
            FlowSource::Literal(t) => Some(t.clone()),
            FlowSource::Slot(s) => slots[s.0 as usize].ty.clone(),
            FlowSource::Script { value, scope } => {
                let mut resolver = key_resolver(slots, scopes, *scope);
                expr::type_of(value, &mut resolver).ok()
            }
        };
        let mut changed = true;
        while changed {
            changed = false;
            for f in &self.flows {
                let Some(from) = source(&self.slots, &self.scopes, f) else {
                    continue;
                };
                let to = &self.slots[f.to.0 as usize];
                let widened = match &to.ty {
                    None => Some(from),
                    Some(have) if to.typed_by_flow => join(have, &from).filter(|t| t != have),
                    Some(_) => None,
                };
                if let Some(ty) = widened {
                    let by = match f.from {
                        FlowSource::Script { .. } => "the script",
                        _ => "the SetBlackboard",
                    };
                    let by = format!("{by} at {}", self.location(f.span));
                    let to = &mut self.slots[f.to.0 as usize];
                    to.ty = Some(ty);
                    to.typed_by = Some((f.span, by));
                    to.typed_by_flow = true;
                    changed = true;
                }
            }
        }
        for i in 0..self.flows.len() {
            let f = &self.flows[i];
            // A script's assignments are checked where it is compiled, at the value.
            if matches!(f.from, FlowSource::Script { .. }) {
                continue;
            }
            let to = &self.slots[f.to.0 as usize];
            let (Some(have), Some(from)) = (to.ty.clone(), source(&self.slots, &self.scopes, f))
            else {
                continue;
            };
            if to.poisoned || have.accepts(&from) {
                continue;
            }
            let by = to
                .typed_by
                .as_ref()
                .map(|(_, b)| b.clone())
                .unwrap_or_default();
            let d = Diagnostic::new(
                f.span,
                format!(
                    "SetBlackboard writes {} to blackboard key `{}`, which is {}",
                    from.with_article(),
                    to.name,
                    have.with_article()
                ),
            )
            .with_help(format!(
                "the key is {} because of {by}",
                have.with_article()
            ));
            self.error(d);
        }
    }

    /// Keys read but never written nor initialised.
    pub(super) fn check_slots(&mut self) {
        let mut found = Vec::new();
        for s in &self.slots {
            if let (false, Some(at), false) = (s.written, s.read_at, s.standalone) {
                found.push((s.name.clone(), at));
            }
        }
        for (name, at) in found {
            // Suggest keys of the same scope, by their local names.
            let (prefix, local) = name
                .rsplit_once('/')
                .map(|(p, l)| (format!("{p}/"), l))
                .unwrap_or((String::new(), &name));
            let others: Vec<&str> = self
                .slots
                .iter()
                .filter(|s| s.written)
                .filter_map(|s| s.name.strip_prefix(prefix.as_str()))
                .filter(|l| !l.contains('/'))
                .collect();
            let mut d = Diagnostic::new(
                at,
                format!(
                    "blackboard key `{name}` is read here, but nothing writes it and it has no initial value"
                ),
            );
            d = d.with_help(suggest(local, others).unwrap_or_else(|| {
                "set it in the file's `blackboard` section or connect it to an output port".into()
            }));
            self.error(d);
        }
    }

    /// Compiles every condition of the plan (in plan order) against the final key types.
    pub(super) fn compile_exprs(&mut self, plan: Option<&Plan>) -> Vec<Option<Expr>> {
        let mut out = Vec::new();
        if let Some(p) = plan {
            self.compile_exprs_in(p, &mut out);
        }
        out
    }

    pub(super) fn compile_exprs_in(&mut self, p: &Plan, out: &mut Vec<Option<Expr>>) {
        for (_, b) in &p.bindings {
            if let PlanBinding::Expr(text, span, condition) = b {
                let result = {
                    let mut resolver = key_resolver(&self.slots, &self.scopes, p.scope);
                    match condition {
                        true => Expr::compile(text, &mut resolver),
                        false => Expr::compile_script(text, &mut resolver),
                    }
                };
                match result {
                    Ok(e) => out.push(Some(e)),
                    Err(ExprError { message, .. }) if message == ALREADY_REPORTED => out.push(None),
                    Err(ExprError {
                        offset,
                        len,
                        message,
                    }) => {
                        let at = self.expr_span(*span, offset, len);
                        let what = if *condition { "condition" } else { "script" };
                        self.error(Diagnostic::new(at, format!("in {what}: {message}")));
                        out.push(None);
                    }
                }
            }
        }
        for c in &p.children {
            self.compile_exprs_in(c, out);
        }
    }
}

/// Resolves the keys of an expression written in `scope` to their slots and types; a key
/// without a type yet is an error (during inference: not typed yet).
fn key_resolver<'a>(
    slots: &'a [SlotInfo],
    scopes: &'a [Scope],
    scope: usize,
) -> impl FnMut(&str, bool) -> Result<(SlotId, Type), String> + 'a {
    move |key: &str, root: bool| {
        let sc = if root { 0 } else { scope };
        let slot = *scopes[sc]
            .keys
            .get(key)
            .ok_or_else(|| format!("unknown key `{key}`"))?;
        let s = &slots[slot.0 as usize];
        match &s.ty {
            Some(t) => Ok((slot, t.clone())),
            // Already reported: a malformed initial value, or a key nothing writes.
            None if s.poisoned || !s.written => Err(ALREADY_REPORTED.into()),
            None => Err(format!(
                "blackboard key `{}` has no type: no port or initial value gives it one",
                s.name
            )),
        }
    }
}

/// The narrowest type that holds values of both `a` and `b`, if there is one.
fn join(a: &Type, b: &Type) -> Option<Type> {
    match (a, b) {
        _ if a == b => Some(a.clone()),
        (Type::Any, t) | (t, Type::Any) => Some(t.clone()),
        (Type::Int, Type::Float) | (Type::Float, Type::Int) => Some(Type::Float),
        (Type::Array(x), Type::Array(y)) => join(x, y).map(|t| Type::Array(Box::new(t))),
        _ => None,
    }
}

/// The `{key}` names in a condition's text; inside a quoted string, `{…}` is text.
pub(super) fn expr_keys(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut quote = None;
    let mut key: Option<String> = None;
    for c in text.chars() {
        match (quote, &mut key, c) {
            (None, None, '\'' | '"') => quote = Some(c),
            (Some(q), _, c) if c == q => quote = None,
            (None, None, '{') => key = Some(String::new()),
            (None, Some(k), '}') => {
                let k = k.trim().to_string();
                if !k.is_empty() {
                    out.push(k);
                }
                key = None;
            }
            (None, Some(k), c) => k.push(c),
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::expr_keys;

    #[test]
    pub(super) fn braces_inside_a_quoted_string_are_text_not_a_key() {
        assert_eq!(
            expr_keys("{mode} == '{literal}' && {n} > 1 || {s} != \"a{b}\""),
            ["mode", "n", "s"]
        );
    }
}

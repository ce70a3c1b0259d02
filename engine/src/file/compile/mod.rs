//! Validating a tree document and building the tree it describes.
//!
//! Compilation runs in two passes over the main tree, with subtrees instantiated in place:
//!
//! 1. **Plan.** Resolve every node kind, child count, port and blackboard key; give each key
//!    a type by unifying the types of the ports that use it (and its initial value);
//!    instantiate subtrees with their own scope, remapped keys aliasing the parent's slots;
//!    check devices against the rig and that no two parallel branches command one device.
//! 2. **Types.** Type the keys values are copied into (SetBlackboard) to a fixpoint over
//!    every copy, check each copy, check keys that are read but never written, and compile
//!    conditions against the final key types (`types.rs`).
//! 3. **Build.** If nothing was wrong, call each kind's factory bottom-up (`build.rs`).
//!
//! Every error is collected (deduplicated and sorted by position), so a user sees all the
//! problems of a file at once. Trees the main tree does not use are planned on their own
//! too, so their errors are reported as well. This module plans nodes and ports; the
//! devices checks are in `devices.rs`, subtree instances in `subtrees.rs`.

mod build;
mod devices;
mod subtrees;
pub(crate) use subtrees::AUTOREMAP;
mod types;

use std::collections::{BTreeSet, HashMap};

use super::document::Document;
use super::literal::to_value;
use super::source::{Diagnostic, Span, suggest};
use super::syntax::{Ast, AstKind, Field};
use crate::tree::blackboard::{Blackboard, SlotId};
use crate::tree::expr::{self, Expr, ExprError};
use crate::tree::node::{Node, NodeId};
use crate::tree::ports::{Binding, Direction, PortSpec};
use crate::tree::registry::{BuildArgs, Children, NodeKind, Registry, SubTreeNode};
use crate::tree::value::{Type, Value};
use crate::tree::{NodeInfo, Tree};
use types::expr_keys;

/// The devices a rig provides, as the validator needs them.
pub trait DeviceCatalog {
    /// The kind ("hand", "arm", ...) of the named device.
    fn device_kind(&self, name: &str) -> Option<String>;
    fn device_names(&self) -> Vec<String>;
    /// The named device's joints with their limits `(name, min, max)`, in the driver's
    /// order, when the rig gives them.
    fn joints(&self, _name: &str) -> Option<Vec<(String, f64, f64)>> {
        None
    }
    /// How to name the rig in messages ("rig `sim_barrett_wam`").
    fn describe(&self) -> String;
}

/// A simple device list (tests, tools).
pub struct DeviceList {
    pub name: String,
    pub devices: Vec<(String, String)>,
}

impl DeviceCatalog for DeviceList {
    fn device_kind(&self, name: &str) -> Option<String> {
        self.devices
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, k)| k.clone())
    }
    fn device_names(&self) -> Vec<String> {
        self.devices.iter().map(|(n, _)| n.clone()).collect()
    }
    fn describe(&self) -> String {
        format!("rig `{}`", self.name)
    }
}

/// Checks the document and builds its main tree.
pub fn compile(
    doc: &Document,
    registry: &Registry,
    rig: Option<&dyn DeviceCatalog>,
) -> Result<Tree, Vec<Diagnostic>> {
    let mut c = Compiler::new(doc, registry, rig);
    let (plan, extra) = c.plan_all();
    c.infer_flows();
    c.check_slots();
    let exprs = c.compile_exprs(plan.as_ref());
    for p in &extra {
        c.compile_exprs(Some(p));
    }
    if !c.errors.is_empty() {
        return Err(c.errors.into_iter().collect());
    }
    c.slots.truncate(c.main_len.0);
    c.infos.truncate(c.main_len.1);
    let plan = plan.expect("no errors means a main tree was planned");
    let mut exprs = exprs.into_iter();
    let mut conditions = vec![None; c.infos.len()];
    let root = match c.build(plan, &mut exprs, &mut conditions) {
        Ok(n) => n,
        Err(d) => return Err(vec![d]),
    };
    let mut blackboard = Blackboard::new();
    for s in c.slots {
        let ty = s.ty.unwrap_or(Type::Any);
        let initial = s.initial.map(|v| v.coerce(&ty));
        blackboard.add_slot(s.name, ty, initial);
    }
    Ok(Tree {
        root,
        blackboard,
        nodes: c.infos,
        conditions,
    })
}

/// Checks the document without building anything.
pub fn check(
    doc: &Document,
    registry: &Registry,
    rig: Option<&dyn DeviceCatalog>,
) -> Vec<Diagnostic> {
    let mut c = Compiler::new(doc, registry, rig);
    let (plan, extra) = c.plan_all();
    c.infer_flows();
    c.check_slots();
    c.compile_exprs(plan.as_ref());
    for p in &extra {
        c.compile_exprs(Some(p));
    }
    c.errors.into_iter().collect()
}

struct SlotInfo {
    name: String,
    ty: Option<Type>,
    /// Where the type came from, for messages.
    typed_by: Option<(Span, String)>,
    initial: Option<Value>,
    written: bool,
    read_at: Option<Span>,
    /// Its type came only from the values copied into it (`SetBlackboard`), so later
    /// copies may still widen it (an int key that is also given a float becomes a float).
    typed_by_flow: bool,
    /// Its initial value was malformed (already reported): errors that follow from it are
    /// not reported again.
    poisoned: bool,
    /// Created in a tree planned on its own (not reached from main): its inputs may come
    /// from the invocation, so "never written" is not checked.
    standalone: bool,
}

/// A value copied into a key at run time (`SetBlackboard`): the key's type must accept the
/// source's, whatever order the nodes are planned in (see [`Compiler::infer_flows`]).
struct Flow {
    to: SlotId,
    from: FlowSource,
    /// The `key` port of the node that copies.
    span: Span,
}

enum FlowSource {
    Literal(Type),
    Slot(SlotId),
    /// The value a script assigns (its text, in a scope): typed once its keys are.
    Script {
        value: String,
        scope: usize,
    },
}

struct Scope {
    prefix: String,
    keys: HashMap<String, SlotId>,
    used: BTreeSet<String>,
    standalone: bool,
    /// A subtree called with `_autoremap: true`: its keys not remapped by name are the
    /// caller's (this scope) keys of the same name, except private ones (`_key`), as in
    /// BT.CPP.
    autoremap: Option<usize>,
}

enum PlanBinding {
    Bound(Binding),
    /// A condition (`true`) or a script: its text and the span of the string literal.
    Expr(String, Span, bool),
}

struct Plan {
    id: NodeId,
    kind: Option<&'static str>,
    name: String,
    scope: usize,
    bindings: Vec<(&'static str, PlanBinding)>,
    children: Vec<Plan>,
    /// Devices this node and its descendants command.
    devices: BTreeSet<String>,
    span: Span,
}

struct Compiler<'a> {
    doc: &'a Document,
    registry: &'a Registry,
    rig: Option<&'a dyn DeviceCatalog>,
    slots: Vec<SlotInfo>,
    scopes: Vec<Scope>,
    errors: BTreeSet<Diagnostic>,
    infos: Vec<NodeInfo>,
    /// Subtree names being instantiated (cycle detection).
    stack: Vec<String>,
    /// Slots and node infos that belong to the main tree; the rest come from trees planned
    /// only for their errors.
    main_len: (usize, usize),
    path_counts: HashMap<String, usize>,
    flows: Vec<Flow>,
}

const RESERVED: [&str; 3] = ["name", "children", "child"];

impl<'a> Compiler<'a> {
    fn new(doc: &'a Document, registry: &'a Registry, rig: Option<&'a dyn DeviceCatalog>) -> Self {
        Compiler {
            doc,
            registry,
            rig,
            slots: Vec::new(),
            scopes: Vec::new(),
            errors: BTreeSet::new(),
            infos: Vec::new(),
            stack: Vec::new(),
            main_len: (0, 0),
            path_counts: HashMap::new(),
            flows: Vec::new(),
        }
    }

    fn error(&mut self, d: Diagnostic) {
        self.errors.insert(d);
    }

    fn location(&self, span: Span) -> String {
        let f = self.doc.sources.get(span.file);
        let (l, c) = f.line_col(span.start as usize);
        format!("{}:{l}:{c}", f.path.display())
    }

    fn line_of(&self, span: Span) -> usize {
        self.doc
            .sources
            .get(span.file)
            .line_col(span.start as usize)
            .0
    }

    /// Plans the main tree, then every tree it does not reach (for their errors only; their
    /// nodes and keys come after the main tree's, see `main_len`).
    fn plan_all(&mut self) -> (Option<Plan>, Vec<Plan>) {
        for (tree, def) in &self.doc.trees {
            if self.registry.get(tree).is_some() {
                self.error(
                    Diagnostic::new(
                        def.name_span,
                        format!("tree name `{tree}` is already a node kind"),
                    )
                    .with_help("rename the tree"),
                );
            }
        }
        self.scopes.push(Scope {
            prefix: String::new(),
            keys: HashMap::new(),
            used: BTreeSet::new(),
            standalone: false,
            autoremap: None,
        });
        self.initial_blackboard();
        let main = self
            .doc
            .main
            .as_ref()
            .and_then(|(m, _)| self.doc.trees.get(m));
        let plan = main.and_then(|def| {
            self.stack.push(def.name.clone());
            let p = self.plan_node(&def.root, 0, "", 0);
            self.stack.pop();
            p
        });
        self.main_len = (self.slots.len(), self.infos.len());
        // Initial values nobody uses are most likely typos.
        for (key, span, _) in &self.doc.blackboard {
            if !self.scopes[0].used.contains(key) {
                let used: Vec<String> = self.scopes[0].used.iter().cloned().collect();
                let mut d = Diagnostic::new(
                    *span,
                    format!("blackboard key `{key}` is set but no node uses it"),
                );
                if let Some(h) = suggest(key, used.iter().map(String::as_str)) {
                    d = d.with_help(h);
                }
                self.errors.insert(d);
            }
        }
        let reached: BTreeSet<String> = self.infos.iter().map(|i| i.kind.clone()).collect();
        let main_name = self.doc.main.as_ref().map(|(m, _)| m.clone());
        let mut extra = Vec::new();
        for (tree, def) in &self.doc.trees {
            if reached.contains(tree) || Some(tree) == main_name.as_ref() {
                continue;
            }
            self.scopes.push(Scope {
                prefix: format!("{tree}/"),
                keys: HashMap::new(),
                used: BTreeSet::new(),
                standalone: true,
                autoremap: None,
            });
            let scope = self.scopes.len() - 1;
            self.stack.push(tree.clone());
            extra.extend(self.plan_node(&def.root, scope, tree, 0));
            self.stack.pop();
        }
        (plan, extra)
    }

    fn initial_blackboard(&mut self) {
        for (key, span, ast) in &self.doc.blackboard {
            match to_value(ast, &Type::Any, self.registry, &self.doc.sources) {
                Ok(v) => {
                    let ty = v.ty();
                    let slot = self.new_slot(key.clone(), false);
                    self.scopes[0].keys.insert(key.clone(), slot);
                    let s = &mut self.slots[slot.0 as usize];
                    s.ty = Some(ty);
                    s.typed_by = Some((*span, "its initial value".into()));
                    s.initial = Some(v);
                    s.written = true;
                }
                Err(d) => {
                    self.error(d);
                    let slot = self.new_slot(key.clone(), false);
                    self.scopes[0].keys.insert(key.clone(), slot);
                    self.slots[slot.0 as usize].poisoned = true;
                    self.slots[slot.0 as usize].written = true;
                }
            }
        }
    }

    fn new_slot(&mut self, name: String, standalone: bool) -> SlotId {
        self.slots.push(SlotInfo {
            name,
            ty: None,
            typed_by: None,
            initial: None,
            written: false,
            read_at: None,
            typed_by_flow: false,
            poisoned: false,
            standalone,
        });
        SlotId(self.slots.len() as u32 - 1)
    }

    /// The slot of `{key}` in `scope` (`{@key}`: the root scope), created on first use.
    fn resolve(&mut self, scope: usize, key: &str) -> SlotId {
        let (scope, key) = match key.strip_prefix('@') {
            Some(k) => (0, k),
            None => (scope, key),
        };
        self.scopes[scope].used.insert(key.to_string());
        if let Some(s) = self.scopes[scope].keys.get(key) {
            return *s;
        }
        if let Some(caller) = self.scopes[scope].autoremap
            && !key.starts_with('_')
        {
            let slot = self.resolve(caller, key);
            self.scopes[scope].keys.insert(key.to_string(), slot);
            return slot;
        }
        let name = format!("{}{key}", self.scopes[scope].prefix);
        let standalone = self.scopes[scope].standalone;
        let slot = self.new_slot(name, standalone);
        self.scopes[scope].keys.insert(key.to_string(), slot);
        slot
    }

    /// Records what a condition or script reads and writes: its assignments are flows into
    /// their keys, typed once the values' keys are (see [`Compiler::infer_flows`]). One that
    /// does not lex is reported when it is compiled.
    fn plan_script(&mut self, text: &str, span: Span, scope: usize) {
        let shape = expr::shape(text).unwrap_or_else(|_| expr::Shape {
            reads: expr_keys(text),
            assignments: Vec::new(),
        });
        for k in &shape.reads {
            let slot = self.resolve(scope, k);
            self.slots[slot.0 as usize].read_at.get_or_insert(span);
        }
        for a in shape.assignments {
            let to = self.resolve(scope, &a.key);
            self.slots[to.0 as usize].written = true;
            let at = self.expr_span(span, a.key_at.start, a.key_at.len());
            self.flows.push(Flow {
                to,
                from: FlowSource::Script {
                    value: text[a.value_at].to_string(),
                    scope,
                },
                span: at,
            });
        }
    }

    /// The span of bytes `offset..offset + len` of the expression written at `span`. In a
    /// RON string they map into the text; an expression read from XML was translated
    /// (braces added, entities decoded), so it is the whole attribute.
    fn expr_span(&self, span: Span, offset: usize, len: usize) -> Span {
        if crate::file::xml::is_xml(&self.doc.sources.get(span.file).path) {
            return span;
        }
        let lit = self.doc.sources.text(span);
        let body = lit.find('"').map(|q| q + 1).unwrap_or(0);
        span.sub(body + offset, len)
    }

    fn plan_node(
        &mut self,
        ast: &Ast,
        scope: usize,
        parent_path: &str,
        depth: usize,
    ) -> Option<Plan> {
        let (kind_name, kind_span, fields): (&str, Span, &[Field]) = match &ast.kind {
            AstKind::Ident(n) => (n, ast.span, &[]),
            AstKind::Struct {
                name: Some((n, s)),
                fields,
            } => (n, *s, fields),
            AstKind::Struct { name: None, .. } => {
                self.error(Diagnostic::new(
                    ast.span,
                    "a node needs a kind before its parentheses, e.g. `Sequence([...])`",
                ));
                return None;
            }
            _ => {
                self.error(Diagnostic::new(
                    ast.span,
                    format!("expected a node, found {}", ast.describe()),
                ));
                return None;
            }
        };
        if let Some(kind) = self.registry.get(kind_name) {
            let kind = kind.clone();
            return self.plan_kind(
                &kind,
                kind_span,
                ast.span,
                fields,
                scope,
                parent_path,
                depth,
            );
        }
        if self.doc.trees.contains_key(kind_name) {
            return self.plan_subtree(kind_name, kind_span, fields, scope, parent_path, depth);
        }
        let candidates: Vec<&str> = self
            .registry
            .kinds()
            .map(|k| k.name)
            .chain(self.doc.trees.keys().map(String::as_str))
            .collect();
        let mut d = Diagnostic::new(kind_span, format!("unknown node kind `{kind_name}`"));
        if let Some(h) = suggest(kind_name, candidates) {
            d = d.with_help(h);
        } else {
            d = d.with_help("`tendon nodes` lists every node kind");
        }
        self.error(d);
        None
    }

    fn new_info(
        &mut self,
        kind: &str,
        name: &str,
        parent_path: &str,
        depth: usize,
        span: Span,
    ) -> (NodeId, String) {
        let mut path = if parent_path.is_empty() {
            name.to_string()
        } else {
            format!("{parent_path}/{name}")
        };
        // Siblings of one name get `#2`, `#3`, ... so paths (and scoped keys) stay unique.
        let n = self.path_counts.entry(path.clone()).or_insert(0);
        *n += 1;
        if *n > 1 {
            path = format!("{path}#{n}");
        }
        let id = NodeId(self.infos.len() as u32);
        let location = self.location(span);
        self.infos.push(NodeInfo {
            id,
            kind: kind.to_string(),
            name: name.to_string(),
            path: path.clone(),
            depth,
            location,
        });
        (id, path)
    }

    fn instance_name(&mut self, fields: &[Field], default: &str) -> String {
        for f in fields {
            if let Field::Named { name, value, .. } = f
                && name == "name"
            {
                match &value.kind {
                    AstKind::Str(s) if !s.is_empty() && !s.contains('/') => return s.clone(),
                    _ => self.error(Diagnostic::new(
                        value.span,
                        "`name` is a non-empty string without `/`",
                    )),
                }
            }
        }
        default.to_string()
    }

    #[allow(clippy::too_many_arguments)]
    fn plan_kind(
        &mut self,
        kind: &NodeKind,
        kind_span: Span,
        span: Span,
        fields: &[Field],
        scope: usize,
        parent_path: &str,
        depth: usize,
    ) -> Option<Plan> {
        let name = self.instance_name(fields, kind.name);
        let (id, path) = self.new_info(kind.name, &name, parent_path, depth, kind_span);

        // Split fields into ports and children.
        let mut child_asts: Vec<&Ast> = Vec::new();
        let mut children_given: Option<Span> = None;
        let mut ports: Vec<(&str, Span, &Ast)> = Vec::new();
        let positional = super::syntax::positional(fields);
        if let [only] = positional.as_slice() {
            if let AstKind::List(items) = &only.kind {
                child_asts.extend(items.iter());
            } else {
                child_asts.push(only);
            }
            children_given = Some(only.span);
        } else if !positional.is_empty() {
            child_asts.extend(positional.iter().copied());
            children_given = Some(positional[0].span);
        }
        for f in fields {
            let Field::Named {
                name,
                name_span,
                value,
            } = f
            else {
                continue;
            };
            match name.as_str() {
                "name" => {}
                "children" | "child" => {
                    if children_given.is_some() {
                        self.error(Diagnostic::new(*name_span, "children are given twice"));
                        continue;
                    }
                    children_given = Some(*name_span);
                    match (&value.kind, name.as_str()) {
                        (AstKind::List(items), "children") => child_asts.extend(items.iter()),
                        (_, "child") => child_asts.push(value),
                        _ => self.error(Diagnostic::new(
                            value.span,
                            "`children` is a list of nodes: children: [A, B]",
                        )),
                    }
                }
                _ => {
                    if let Some((_, first, _)) = ports.iter().find(|(n, ..)| n == name) {
                        let line = self.line_of(*first);
                        self.error(Diagnostic::new(
                            *name_span,
                            format!("port `{name}` is set twice (first on line {line})"),
                        ));
                        continue;
                    }
                    ports.push((name, *name_span, value));
                }
            }
        }

        // Ports.
        let mut bindings = Vec::new();
        let mut devices = BTreeSet::new();
        let mut copied: Option<FlowSource> = None;
        let mut given: HashMap<&str, Span> = HashMap::new();
        for (port, port_span, value) in &ports {
            let attribute = crate::tree::conditions::port(port).map(|p| (p, 1.0));
            let Some((spec, scale)) = kind.resolve_port(port).or(attribute) else {
                let attributes = crate::tree::conditions::PORTS.iter().map(|p| p.name);
                let names: Vec<&str> = kind
                    .ports
                    .iter()
                    .map(|p| p.name)
                    .chain(RESERVED)
                    .chain(attributes)
                    .collect();
                let mut d =
                    Diagnostic::new(*port_span, format!("{} has no port `{port}`", kind.name));
                d = d.with_help(suggest(port, names.iter().copied()).unwrap_or_else(|| {
                    match kind.ports.is_empty() {
                        true => format!("{} has no ports", kind.name),
                        false => format!(
                            "ports: {}",
                            kind.ports
                                .iter()
                                .map(|p| p.name)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    }
                }));
                self.error(d);
                continue;
            };
            // A port given twice, once by an alias (`msec` and `seconds`).
            if let Some(first) = given.insert(spec.name, *port_span) {
                let line = self.line_of(first);
                self.error(Diagnostic::new(
                    *port_span,
                    format!(
                        "port `{}` is set twice (first on line {line}; `{port}` is another name for it)",
                        spec.name
                    ),
                ));
                continue;
            }
            if let Some(mut b) = self.bind_port(kind, spec, value, scope, &mut devices) {
                if let PlanBinding::Bound(Binding::Literal(v)) = &mut b
                    && scale != 1.0
                    && let Some(x) = v.as_f64()
                {
                    *v = Value::Float(x * scale);
                }
                if kind.copies.is_some_and(|(_, value)| value == spec.name) {
                    copied = match &b {
                        PlanBinding::Bound(Binding::Literal(v)) => {
                            Some(FlowSource::Literal(v.ty()))
                        }
                        PlanBinding::Bound(Binding::Slot(s)) => Some(FlowSource::Slot(*s)),
                        PlanBinding::Expr(..) => None,
                    };
                }
                bindings.push((spec.name, b));
            }
        }
        for spec in &kind.ports {
            if given.contains_key(spec.name) {
                continue;
            }
            match (&spec.default, spec.direction) {
                (Some(v), _) => {
                    bindings.push((spec.name, PlanBinding::Bound(Binding::Literal(v.clone()))))
                }
                (None, Direction::Output) if kind.copies.is_none() => {}
                (None, _) => self.error(
                    Diagnostic::new(
                        kind_span,
                        format!(
                            "{} is missing port `{}` ({})",
                            kind.name, spec.name, spec.ty
                        ),
                    )
                    .with_help(format!("{}: {}", spec.name, spec.doc)),
                ),
            }
        }
        // SetBlackboard's key takes the type of its value, once every use is known.
        let key_port = kind.copies.map(|(key, _)| key).unwrap_or_default();
        if let (Some(from), Some((_, PlanBinding::Bound(Binding::Slot(key))))) =
            (copied, bindings.iter().find(|(n, _)| *n == key_port))
        {
            let span = given.get(key_port).copied().unwrap_or(kind_span);
            self.flows.push(Flow {
                to: *key,
                from,
                span,
            });
        }

        // Children.
        let expected = match kind.children {
            Children::CasesPlusDefault => bindings
                .iter()
                .find_map(|(n, b)| match (n, b) {
                    (&"cases", PlanBinding::Bound(Binding::Literal(Value::Array(items)))) => {
                        Some(items.len() + 1)
                    }
                    _ => None,
                })
                .map(|n| (n, n)),
            Children::None => Some((0, 0)),
            Children::One => Some((1, 1)),
            Children::AtLeast(n) => Some((n, usize::MAX)),
            Children::Between(a, b) => Some((a, b)),
        };
        if let Some((lo, hi)) = expected {
            let n = child_asts.len();
            if n < lo || n > hi {
                let what = match kind.children {
                    Children::CasesPlusDefault => {
                        format!("{lo} children (one per case plus a default)")
                    }
                    c => c.describe(),
                };
                self.error(Diagnostic::new(
                    children_given.filter(|_| n > hi).unwrap_or(kind_span),
                    format!("{} takes {what}, found {n}", kind.name),
                ));
            }
        }
        let child_count = child_asts.len();
        let mut children = Vec::new();
        for c in child_asts {
            if let Some(p) = self.plan_node(c, scope, &path, depth + 1) {
                children.push(p);
            }
        }
        if kind.concurrent_children {
            self.check_parallel_devices(kind.name, kind_span, &children);
        }
        let literals: Vec<(&'static str, Value)> = bindings
            .iter()
            .filter_map(|(n, b)| match b {
                PlanBinding::Bound(Binding::Literal(v)) => Some((*n, v.clone())),
                _ => None,
            })
            .collect();
        self.check_joint_vectors(kind, &literals, &ports);
        for check in &kind.checks {
            if let Err((port, message)) = check(&literals, child_count) {
                self.error(Diagnostic::new(
                    given.get(port).copied().unwrap_or(kind_span),
                    message,
                ));
            }
        }
        for c in &children {
            devices.extend(c.devices.iter().cloned());
        }
        Some(Plan {
            id,
            kind: Some(kind.name),
            name,
            scope,
            bindings,
            children,
            devices,
            span,
        })
    }

    fn bind_port(
        &mut self,
        kind: &NodeKind,
        spec: &PortSpec,
        value: &Ast,
        scope: usize,
        devices: &mut BTreeSet<String>,
    ) -> Option<PlanBinding> {
        let key = match &value.kind {
            AstKind::Str(s) => remap_key(s),
            _ => None,
        };
        match &spec.ty {
            Type::Expr | Type::Script => {
                let condition = spec.ty == Type::Expr;
                let AstKind::Str(text) = &value.kind else {
                    let what = if condition { "a condition" } else { "a script" };
                    self.error(Diagnostic::new(
                        value.span,
                        format!("`{}` is {what}, written as a string", spec.name),
                    ));
                    return None;
                };
                self.plan_script(text, value.span, scope);
                return Some(PlanBinding::Expr(text.clone(), value.span, condition));
            }
            Type::Device(dev_kind) => {
                let AstKind::Str(dev) = &value.kind else {
                    self.error(Diagnostic::new(
                        value.span,
                        format!(
                            "`{}` names a {dev_kind} device of the rig, as a string",
                            spec.name
                        ),
                    ));
                    return None;
                };
                if key.is_some() {
                    self.error(Diagnostic::new(
                        value.span,
                        "device ports take the device's name, not a blackboard key",
                    ));
                    return None;
                }
                if let Some(rig) = self.rig {
                    match rig.device_kind(dev) {
                        None => {
                            let names = rig.device_names();
                            let mut d = Diagnostic::new(
                                value.span,
                                format!("{} has no device `{dev}`", rig.describe()),
                            );
                            d = d.with_help(
                                suggest(dev, names.iter().map(String::as_str)).unwrap_or_else(
                                    || format!("its devices: {}", names.join(", ")),
                                ),
                            );
                            self.error(d);
                        }
                        Some(k) if k != *dev_kind => self.error(Diagnostic::new(
                            value.span,
                            format!(
                                "device `{dev}` of {} is {}, but port `{}` of {} needs {}",
                                rig.describe(),
                                article(&k),
                                spec.name,
                                kind.name,
                                article(dev_kind)
                            ),
                        )),
                        Some(_) => {}
                    }
                }
                if spec.commands_device {
                    devices.insert(dev.clone());
                }
                return Some(PlanBinding::Bound(Binding::Literal(Value::Str(
                    dev.as_str().into(),
                ))));
            }
            _ => {}
        }
        if let (Some(_), true) = (&key, spec.literal_only) {
            self.error(Diagnostic::new(
                value.span,
                format!(
                    "port `{}` of {} takes a literal, not a blackboard key",
                    spec.name, kind.name
                ),
            ));
            return None;
        }
        if let Some(k) = key {
            if let Err(m) = check_key_name(&k) {
                self.error(Diagnostic::new(value.span, m));
                return None;
            }
            let slot = self.resolve(scope, &k);
            self.unify(
                slot,
                &spec.ty,
                spec.direction,
                value.span,
                spec.name,
                kind.name,
            );
            return Some(PlanBinding::Bound(Binding::Slot(slot)));
        }
        if spec.direction != Direction::Input {
            self.error(
                Diagnostic::new(
                    value.span,
                    format!(
                        "output port `{}` of {} must name a blackboard key",
                        spec.name, kind.name
                    ),
                )
                .with_help(format!("write it as \"{{{}}}\"", spec.name)),
            );
            return None;
        }
        match to_value(value, &spec.ty, self.registry, &self.doc.sources) {
            Ok(Value::Str(p)) if spec.ty == Type::Path => {
                // Relative to the file the path is written in.
                let dir = self.doc.sources.get(value.span.file).path.parent();
                let resolved = match (dir, std::path::Path::new(&*p).is_relative()) {
                    (Some(d), true) => d.join(&*p).to_string_lossy().into_owned(),
                    _ => p.to_string(),
                };
                Some(PlanBinding::Bound(Binding::Literal(Value::Str(
                    resolved.into(),
                ))))
            }
            Ok(v) => {
                if let (Some(x), Some((lo, hi))) = (v.as_f64(), spec.range)
                    && !(lo..=hi).contains(&x)
                {
                    let range = match hi {
                        f64::INFINITY => format!("at least {lo}"),
                        _ => format!("between {lo} and {hi}"),
                    };
                    self.error(Diagnostic::new(
                        value.span,
                        format!(
                            "port `{}` of {} must be {range}, found {x}",
                            spec.name, kind.name
                        ),
                    ));
                    return None;
                }
                Some(PlanBinding::Bound(Binding::Literal(v)))
            }
            Err(mut d) => {
                d.message = format!("port `{}` of {}: {}", spec.name, kind.name, d.message);
                self.error(d);
                None
            }
        }
    }
}

/// A resolver's answer for a key whose problem was reported already.
const ALREADY_REPORTED: &str = "\u{0}already reported";

/// "a hand", "an arm".
fn article(word: &str) -> String {
    let vowel = word.starts_with(['a', 'e', 'i', 'o', 'u']);
    format!("{} {word}", if vowel { "an" } else { "a" })
}

/// `"{key}"` → `key`; anything else is a literal.
fn remap_key(s: &str) -> Option<String> {
    let inner = s.strip_prefix('{')?.strip_suffix('}')?;
    Some(inner.trim().to_string())
}

fn check_key_name(k: &str) -> Result<(), String> {
    let name = k.strip_prefix('@').unwrap_or(k);
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_alphanumeric() || c == '_' || c == '.')
    {
        return Err(format!(
            "`{{{k}}}` is not a valid blackboard key: use letters, digits, `_` and `.`"
        ));
    }
    Ok(())
}

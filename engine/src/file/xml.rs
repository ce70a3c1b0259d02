//! BehaviorTree.CPP v4 XML: read as a tree document, and written from one.
//!
//! **Reading** builds the same [`Document`] a RON file gives, with every span pointing into
//! the XML text, so validation errors name `tree.xml:line:col` like any tree file's. Each
//! element is a node (`<Sequence>`, or v3's `<Action ID="...">`); its attributes are ports,
//! typed by the kind's declaration (BT.CPP keeps every port a string); child elements are
//! its children. `<SubTree ID="T" key="{k}"/>` instantiates tree `T` with a remap. BT.CPP
//! names tendon knows under other names are translated: `ScriptCondition(code)` is
//! `Condition(if)`, and scripts (`ok && n > 1`) become conditions (`{ok} && {n} > 1`);
//! the other BT.CPP kind and port names are aliases in the registry (`RetryUntilSuccessful`,
//! `num_attempts`, `msec`, ...). A `<TendonTask>` element, which BT.CPP ignores, carries what
//! BT.CPP files have no place for: rig, world, tick rate and initial blackboard values.
//!
//! **Writing** renders a document with BT.CPP's names where BT.CPP has the node (a Retry
//! is written `RetryUntilSuccessful num_attempts`, seconds as `msec`), so the file runs in
//! BT.CPP and Groot2 draws it. Values BT.CPP has no syntax for (poses, vectors) are
//! written as their RON text, which reading parses back.
//!
//! XML is read with `roxmltree` (positions for every node and attribute); it is written by
//! hand, since escaping five characters is all a writer needs here.

use crate::tree::conditions;
use std::fmt::Write as _;
use std::path::Path;

use super::compile::AUTOREMAP;
use super::document::{Document, TreeDef};
use super::source::{Diagnostic, FileId, Span};
use super::syntax::{self, Ast, AstKind, Field};
use crate::tree::Registry;
use crate::tree::value::Type;

/// Whether `path` names an XML tree file.
pub fn is_xml(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
}

/// Reads a BT.CPP v4 XML file into a document.
pub fn load(path: &Path, registry: &Registry) -> (Document, Vec<Diagnostic>) {
    match std::fs::read_to_string(path) {
        Ok(text) => read(path, &text, registry),
        Err(e) => {
            let mut doc = Document {
                path: path.to_path_buf(),
                ..Default::default()
            };
            let id = doc.sources.add(path, String::new());
            let d = Diagnostic::new(
                Span::new(id, 0, 0),
                format!("cannot read {}: {e}", path.display()),
            );
            (doc, vec![d])
        }
    }
}

/// Reads BT.CPP v4 XML text (`path` names it in errors).
pub fn read(path: &Path, text: &str, registry: &Registry) -> (Document, Vec<Diagnostic>) {
    let mut doc = Document {
        path: path.to_path_buf(),
        ..Default::default()
    };
    let file = doc.sources.add(path, text.to_string());
    let mut r = Reader {
        file,
        registry,
        errors: Vec::new(),
        depth: 0,
        subtree_models: Default::default(),
    };
    match roxmltree::Document::parse(text) {
        Ok(xml) => r.document(&xml, &mut doc),
        Err(e) => {
            let pos = e.pos();
            let offset = offset_of(text, pos.row as usize, pos.col as usize);
            r.errors.push(Diagnostic::new(
                Span::new(file, offset, offset + 1),
                format!("XML syntax error: {e}"),
            ));
        }
    }
    let mut errors = r.errors;
    if errors.is_empty() {
        super::document::resolve_main(&mut doc, &mut errors);
    }
    (doc, errors)
}

/// The byte offset of a 1-based row and column (in characters).
fn offset_of(text: &str, row: usize, col: usize) -> usize {
    let line_start: usize = text
        .split_inclusive('\n')
        .take(row.saturating_sub(1))
        .map(str::len)
        .sum();
    let line = &text[line_start.min(text.len())..];
    line_start
        + line
            .char_indices()
            .nth(col.saturating_sub(1))
            .map(|(i, _)| i)
            .unwrap_or(line.len())
}

struct Reader<'a> {
    file: FileId,
    registry: &'a Registry,
    errors: Vec<Diagnostic>,
    /// Nesting of the element being read (deeper than the RON reader's limit is refused).
    depth: usize,
    /// The ports `<TreeNodesModel>` declares for each subtree: what a call that does not
    /// give one gets (BT.CPP's subtree models).
    subtree_models: std::collections::HashMap<String, Vec<ModelPort>>,
}

/// A subtree port of a `<TreeNodesModel>`: its name and default (a literal or `{key}`).
struct ModelPort {
    name: String,
    default: Option<(String, Span)>,
}

/// A bool as BT.CPP's `convertFromString<bool>` reads one.
fn btcpp_bool(text: &str) -> Option<bool> {
    match text {
        "true" | "True" | "TRUE" | "1" => Some(true),
        "false" | "False" | "FALSE" | "0" => Some(false),
        _ => None,
    }
}

/// Element names that wrap a kind given by their `ID` (BT.CPP v3 style, still valid in v4).
const GENERIC: [&str; 4] = ["Action", "Condition", "Control", "Decorator"];

impl Reader<'_> {
    fn span(&self, r: std::ops::Range<usize>) -> Span {
        Span::new(self.file, r.start, r.end)
    }

    /// The span of an element's name in its start tag.
    fn tag_span(&self, n: roxmltree::Node) -> Span {
        let start = n.range().start + 1;
        self.span(start..start + n.tag_name().name().len())
    }

    fn error(&mut self, span: Span, message: impl Into<String>) {
        self.errors.push(Diagnostic::new(span, message));
    }

    fn document(&mut self, xml: &roxmltree::Document, doc: &mut Document) {
        let root = xml.root_element();
        if root.tag_name().name() != "root" {
            let s = self.tag_span(root);
            self.error(
                s,
                "a BehaviorTree.CPP file's top element is <root BTCPP_format=\"4\">",
            );
            return;
        }
        if let Some(a) = root.attribute_node("BTCPP_format")
            && a.value() != "4"
        {
            let s = self.span(a.range_value());
            self.error(
                s,
                format!(
                    "BTCPP_format {} is not supported: tendon reads format 4",
                    a.value()
                ),
            );
        }
        if let Some(a) = root.attribute_node("main_tree_to_execute") {
            doc.main = Some((a.value().to_string(), self.span(a.range_value())));
        }
        // The models first: a call may come before the model of the tree it calls.
        for e in root.children().filter(|n| n.has_tag_name("TreeNodesModel")) {
            self.tree_nodes_model(e);
        }
        for e in root.children().filter(|n| n.is_element()) {
            match e.tag_name().name() {
                "BehaviorTree" => self.behavior_tree(e, doc),
                "TreeNodesModel" => {}
                "TendonTask" => self.tendon_task(e, doc),
                other => {
                    let s = self.tag_span(e);
                    let help = match other {
                        "include" => "includes are not read yet: put the trees in one file",
                        _ => "a <root> holds <BehaviorTree>, <TreeNodesModel> and <TendonTask>",
                    };
                    self.errors
                        .push(Diagnostic::new(s, format!("unexpected <{other}>")).with_help(help));
                }
            }
        }
    }

    fn behavior_tree(&mut self, e: roxmltree::Node, doc: &mut Document) {
        let Some(id) = e.attribute_node("ID") else {
            let s = self.tag_span(e);
            self.error(s, "<BehaviorTree> needs an ID");
            return;
        };
        let name_span = self.span(id.range_value());
        let nodes: Vec<_> = e.children().filter(|n| n.is_element()).collect();
        let [root] = nodes.as_slice() else {
            let s = self.tag_span(e);
            self.error(
                s,
                format!(
                    "<BehaviorTree ID=\"{}\"> holds exactly one root node, found {}",
                    id.value(),
                    nodes.len()
                ),
            );
            return;
        };
        if doc.trees.contains_key(id.value()) {
            self.error(name_span, format!("tree `{}` is defined twice", id.value()));
            return;
        }
        if let Some(ast) = self.node(*root) {
            doc.trees.insert(
                id.value().to_string(),
                TreeDef {
                    name: id.value().to_string(),
                    name_span,
                    root: ast,
                },
            );
        }
    }

    /// The subtree models of a `<TreeNodesModel>` (the models of other kinds are for
    /// Groot2; tendon's registry has its own).
    fn tree_nodes_model(&mut self, e: roxmltree::Node) {
        for sub in e.children().filter(|n| n.has_tag_name("SubTree")) {
            let Some(id) = sub.attribute("ID") else {
                let s = self.tag_span(sub);
                self.error(s, "a subtree model is <SubTree ID=\"Tree\">");
                continue;
            };
            let mut ports = Vec::new();
            for port in sub.children().filter(|n| n.is_element()) {
                let tag = port.tag_name().name();
                if !matches!(tag, "input_port" | "output_port" | "inout_port") {
                    let s = self.tag_span(port);
                    self.error(s, format!("unexpected <{tag}> in a subtree model"));
                    continue;
                }
                let Some(name) = port.attribute("name") else {
                    let s = self.tag_span(port);
                    self.error(s, format!("<{tag}> needs a name"));
                    continue;
                };
                let default = port
                    .attribute_node("default")
                    .map(|d| (d.value().to_string(), self.span(d.range_value())));
                ports.push(ModelPort {
                    name: name.to_string(),
                    default,
                });
            }
            self.subtree_models.insert(id.to_string(), ports);
        }
    }

    fn tendon_task(&mut self, e: roxmltree::Node, doc: &mut Document) {
        // Paths are relative to this file, as in RON files.
        let dir = doc.path.parent().map(Path::to_path_buf).unwrap_or_default();
        for a in e.attributes() {
            let span = self.span(a.range_value());
            match a.name() {
                "rig" => doc.rig = Some((dir.join(a.value()), span)),
                "world" => doc.world = Some((dir.join(a.value()), span)),
                "rate_hz" => {
                    let rates = crate::runtime::RATE_RANGE_HZ;
                    match a.value().parse::<f64>() {
                        Ok(r) if rates.contains(&r) => doc.rate_hz = Some((r, span)),
                        _ => self.error(
                            span,
                            format!(
                                "`rate_hz` is a number of Hz from {} to {}",
                                rates.start(),
                                rates.end()
                            ),
                        ),
                    }
                }
                other => {
                    let s = self.span(a.range_qname());
                    self.error(s, format!("<TendonTask> has no attribute `{other}`"));
                }
            }
        }
        for b in e.children().filter(|n| n.is_element()) {
            let (Some(key), Some(value)) = (b.attribute_node("key"), b.attribute_node("value"))
            else {
                let s = self.tag_span(b);
                self.error(
                    s,
                    "a blackboard entry is <Blackboard key=\"k\" value=\"RON literal\"/>",
                );
                continue;
            };
            if let Some(ast) = self.ron_literal(value) {
                doc.blackboard
                    .push((key.value().to_string(), self.span(key.range_value()), ast));
            }
        }
    }

    /// One node element as the AST a RON file would give.
    fn node(&mut self, e: roxmltree::Node) -> Option<Ast> {
        let tag = e.tag_name().name();
        let mut kind_span = self.tag_span(e);
        let mut kind = tag.to_string();
        if GENERIC.contains(&tag) || tag == "SubTree" {
            let Some(id) = e.attribute_node("ID") else {
                self.error(kind_span, format!("<{tag}> needs an ID naming its kind"));
                return None;
            };
            kind = id.value().to_string();
            kind_span = self.span(id.range_value());
        }
        let subtree = tag == "SubTree";
        // BT.CPP's ScriptCondition is tendon's Condition.
        let renamed = match kind.as_str() {
            "ScriptCondition" => Some("Condition"),
            _ => None,
        };
        let node_kind = self.registry.get(renamed.unwrap_or(&kind)).cloned();
        let mut fields = Vec::new();
        let mut autoremap = false;
        for a in e.attributes() {
            let name = a.name();
            let name_span = self.span(a.range_qname());
            if name == "ID" && (GENERIC.contains(&tag) || subtree) {
                continue;
            }
            if matches!(name, "_uid" | "_fullpath") {
                continue; // written by BT.CPP's loggers and Groot2, not part of the tree
            }
            if name == AUTOREMAP {
                let span = self.span(a.range_value());
                let on = match btcpp_bool(a.value()) {
                    Some(on) => on,
                    None => {
                        let other = a.value();
                        self.error(
                            span,
                            format!("`{AUTOREMAP}` is true or false, found `{other}`"),
                        );
                        continue;
                    }
                };
                if !subtree {
                    self.error(name_span, format!("only a <SubTree> takes `{AUTOREMAP}`"));
                    continue;
                }
                autoremap = on;
                fields.push(Field::Named {
                    name: AUTOREMAP.to_string(),
                    name_span,
                    value: Ast {
                        kind: AstKind::Bool(on),
                        span,
                    },
                });
                continue;
            }
            // BT.CPP's `port="{=}"`: the caller's key of the port's name.
            if subtree && a.value() == "{=}" {
                fields.push(Field::Named {
                    name: name.to_string(),
                    name_span,
                    value: Ast {
                        kind: AstKind::Str(format!("{{{name}}}")),
                        span: self.span(a.range_value()),
                    },
                });
                continue;
            }
            if name.starts_with('_') && conditions::port(name).is_none() {
                self.errors.push(
                    Diagnostic::new(
                        name_span,
                        format!("unknown attribute `{name}`"),
                    )
                    .with_help("the attributes any node takes: _failureIf, _successIf, _skipIf, _while, _onSuccess, _onFailure, _onHalted, _post"),
                );
                continue;
            }
            let port = match (renamed, name) {
                (Some("Condition"), "code") => "if",
                _ => name,
            };
            let ty = match (&node_kind, name) {
                (_, "name") => Some(Type::Str),
                (_, n) if conditions::port(n).is_some() => {
                    conditions::port(n).map(|p| p.ty.clone())
                }
                (Some(k), _) if !subtree => k
                    .resolve_port(port)
                    .map(|(p, _)| p.ty.clone())
                    .or_else(|| conditions::port(port).map(|p| p.ty.clone())),
                _ => None,
            };
            // BT.CPP names an output's key bare (`output_key="n"`); tendon writes `{n}`.
            let output = matches!(&node_kind, Some(k) if !subtree
                && k.resolve_port(port).is_some_and(|(p, _)| p.direction != crate::tree::ports::Direction::Input));
            let value = match (output, a.value().starts_with('{')) {
                (true, false) => Ast {
                    kind: AstKind::Str(format!("{{{}}}", a.value())),
                    span: self.span(a.range_value()),
                },
                _ => self.value(a, ty.as_ref())?,
            };
            fields.push(Field::Named {
                name: port.to_string(),
                name_span,
                value,
            });
        }
        if subtree && !autoremap {
            self.model_defaults(&kind, kind_span, &mut fields);
        }
        if self.depth >= syntax::MAX_DEPTH {
            self.error(
                kind_span,
                format!("nodes nest deeper than {}", syntax::MAX_DEPTH),
            );
            return None;
        }
        self.depth += 1;
        let children: Vec<Ast> = e
            .children()
            .filter(|n| n.is_element())
            .filter_map(|c| self.node(c))
            .collect();
        self.depth -= 1;
        if !children.is_empty() {
            fields.push(Field::Positional(Ast {
                kind: AstKind::List(children),
                span: self.span(e.range()),
            }));
        }
        Some(Ast {
            kind: AstKind::Struct {
                name: Some((renamed.unwrap_or(&kind).to_string(), kind_span)),
                fields,
            },
            span: self.span(e.range()),
        })
    }

    /// What the `<TreeNodesModel>` of subtree `tree` gives a call that leaves ports out: each
    /// port's default (a literal, or `{key}` of the caller); a port without one must be given,
    /// as BT.CPP requires. A call with `_autoremap` takes none (BT.CPP's rule).
    fn model_defaults(&mut self, tree: &str, call: Span, fields: &mut Vec<Field>) {
        let Some(ports) = self.subtree_models.get(tree) else {
            return;
        };
        let given = |name: &str, fields: &[Field]| {
            fields
                .iter()
                .any(|f| matches!(f, Field::Named { name: n, .. } if n == name))
        };
        let mut missing = Vec::new();
        let mut added = Vec::new();
        for port in ports {
            if given(&port.name, fields) {
                continue;
            }
            match &port.default {
                Some((text, span)) => {
                    let key = text.trim();
                    let kind = match key.starts_with('{') && key.ends_with('}') {
                        true => AstKind::Str(key.to_string()),
                        false => scalar(text),
                    };
                    added.push(Field::Named {
                        name: port.name.clone(),
                        name_span: *span,
                        value: Ast { kind, span: *span },
                    });
                }
                None => missing.push(port.name.clone()),
            }
        }
        fields.extend(added);
        if !missing.is_empty() {
            self.errors.push(
                Diagnostic::new(
                    call,
                    format!(
                        "subtree `{tree}` is called without {}, which its <TreeNodesModel> declares without a default",
                        missing.iter().map(|m| format!("`{m}`")).collect::<Vec<_>>().join(", ")
                    ),
                )
                .with_help(format!("give it: {}=\"{{key}}\"", missing[0])),
            );
        }
    }

    /// An attribute's text as a literal of the port's type.
    fn value(&mut self, a: roxmltree::Attribute, ty: Option<&Type>) -> Option<Ast> {
        let text = a.value();
        let span = self.span(a.range_value());
        let ast = |kind| Some(Ast { kind, span });
        // A key, as BT.CPP reads one: spaces around the braces do not count.
        let key = text.trim();
        if key.starts_with('{')
            && key.ends_with('}')
            && !matches!(ty, Some(Type::Expr | Type::Script))
        {
            return ast(AstKind::Str(key.to_string()));
        }
        match ty {
            Some(Type::Str | Type::Device(_) | Type::Path) => ast(AstKind::Str(text.to_string())),
            Some(Type::Expr | Type::Script) => ast(AstKind::Str(script_to_condition(text))),
            Some(Type::Bool) => match btcpp_bool(text) {
                Some(b) => ast(AstKind::Bool(b)),
                None => {
                    self.error(span, format!("`{}` is a bool, found `{text}`", a.name()));
                    None
                }
            },
            Some(Type::Enum(e)) => match e.variants.iter().find(|v| v.eq_ignore_ascii_case(text)) {
                Some(v) => ast(AstKind::Ident(v.to_string())),
                None => {
                    self.errors.push(
                        Diagnostic::new(span, format!("`{text}` is not a {}", e.name))
                            .with_help(format!("one of: {}", e.variants.join(", "))),
                    );
                    None
                }
            },
            Some(Type::Int | Type::Float) | None => ast(scalar(text)),
            // BT.CPP's ports are strings: RON only where the text is written as RON.
            Some(Type::Any) if !looks_like_ron(text) => ast(scalar(text)),
            // BT.CPP writes a list as `a;b;c`.
            Some(Type::Array(inner)) if !text.trim_start().starts_with('[') => {
                let mut items = Vec::new();
                for part in text.split(';').filter(|p| !p.trim().is_empty()) {
                    let part = part.trim();
                    items.push(Ast {
                        kind: match &**inner {
                            Type::Enum(e) => match e
                                .variants
                                .iter()
                                .find(|v| v.eq_ignore_ascii_case(part))
                            {
                                Some(v) => AstKind::Ident(v.to_string()),
                                None => {
                                    self.errors.push(
                                        Diagnostic::new(
                                            span,
                                            format!("`{part}` is not a {}", e.name),
                                        )
                                        .with_help(format!("one of: {}", e.variants.join(", "))),
                                    );
                                    return None;
                                }
                            },
                            Type::Str => AstKind::Str(part.to_string()),
                            _ => scalar(part),
                        },
                        span,
                    });
                }
                ast(AstKind::List(items))
            }
            Some(_) => self.ron_literal(a),
        }
    }

    /// An attribute holding a RON literal (a pose, a vector, a list of cases).
    fn ron_literal(&mut self, a: roxmltree::Attribute) -> Option<Ast> {
        let r = a.range_value();
        match syntax::parse(self.file, a.value()) {
            Ok(ast) => Some(shift(ast, r.start as u32)),
            Err(e) => {
                let s = self.span(r);
                self.error(s, format!("`{}`: {}", a.name(), e.message));
                None
            }
        }
    }
}

/// Whether an attribute holds a RON literal (a list, a tuple, `Pose(...)`), not plain text.
fn looks_like_ron(text: &str) -> bool {
    let t = text.trim();
    t.starts_with(['[', '(', '{'])
        || (t.ends_with(')')
            && t.split('(').next().is_some_and(|n| {
                !n.is_empty() && n.chars().all(|c| c.is_alphanumeric() || c == '_')
            }))
}

/// A number or bool written as text, else the text as a string.
fn scalar(text: &str) -> AstKind {
    let finite = |x: &f64| x.is_finite();
    if let Ok(i) = text.parse::<i64>() {
        AstKind::Int(i)
    } else if let Some(x) = text.parse::<f64>().ok().filter(finite) {
        AstKind::Float(x)
    } else {
        match text {
            "true" => AstKind::Bool(true),
            "false" => AstKind::Bool(false),
            _ => AstKind::Str(text.to_string()),
        }
    }
}

/// Moves the spans of an AST parsed from an attribute's text to where the text stands.
fn shift(mut ast: Ast, by: u32) -> Ast {
    ast.span = ast.span.shifted(by);
    ast.kind = match ast.kind {
        AstKind::Struct { name, fields } => AstKind::Struct {
            name: name.map(|(n, s)| (n, s.shifted(by))),
            fields: fields
                .into_iter()
                .map(|f| match f {
                    Field::Named {
                        name,
                        name_span,
                        value,
                    } => Field::Named {
                        name,
                        name_span: name_span.shifted(by),
                        value: shift(value, by),
                    },
                    Field::Positional(v) => Field::Positional(shift(v, by)),
                })
                .collect(),
        },
        AstKind::List(items) => AstKind::List(items.into_iter().map(|a| shift(a, by)).collect()),
        AstKind::Map(entries) => AstKind::Map(
            entries
                .into_iter()
                .map(|(k, v)| (shift(k, by), shift(v, by)))
                .collect(),
        ),
        other => other,
    };
    ast
}

/// A BT.CPP script condition (`ok && n > 1`, `state == 'open'`) as a tendon condition
/// (`{ok} && {n} > 1`): every identifier but `true`/`false` names a blackboard key.
pub fn script_to_condition(script: &str) -> String {
    map_identifiers(script, |id| match id {
        "true" | "false" | "and" | "or" | "not" => id.to_string(),
        _ => format!("{{{id}}}"),
    })
}

/// A tendon condition as a BT.CPP script: `{key}` → `key`, `{@key}` → `@key`.
pub fn condition_to_script(condition: &str) -> String {
    let mut out = String::new();
    let mut quote = None;
    for c in condition.chars() {
        match (quote, c) {
            (None, '\'' | '"') => {
                quote = Some(c);
                out.push('\'');
            }
            (Some(q), c) if c == q => {
                quote = None;
                out.push('\'');
            }
            (None, '{' | '}') => {}
            (_, c) => out.push(c),
        }
    }
    out
}

/// Rewrites the identifiers of a script outside its quoted strings.
fn map_identifiers(script: &str, f: impl Fn(&str) -> String) -> String {
    let mut out = String::new();
    let mut chars = script.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        if c == '\'' || c == '"' {
            out.push(c);
            for (_, d) in chars.by_ref() {
                out.push(d);
                if d == c {
                    break;
                }
            }
        } else if c.is_alphabetic() || c == '_' || c == '@' {
            let mut end = i + c.len_utf8();
            while let Some(&(j, d)) = chars.peek() {
                if d.is_alphanumeric() || d == '_' || d == '.' {
                    end = j + d.len_utf8();
                    chars.next();
                } else {
                    break;
                }
            }
            out.push_str(&f(&script[i..end]));
        } else if c.is_ascii_digit() {
            // A number, with its exponent or fraction (not an identifier).
            out.push(c);
            while let Some(&(_, d)) = chars.peek() {
                if d.is_ascii_alphanumeric() || d == '.' {
                    out.push(d);
                    chars.next();
                } else {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

// ---------------------------------------------------------------- writing

/// How a tendon kind is written in BT.CPP XML: its tag, and for its ports, the attribute
/// name and the scale of the value. Read off the registry's BT.CPP aliases (`Retry` is
/// written `RetryUntilSuccessful`, `seconds` as `msec` × 1000); a Condition is BT.CPP's
/// ScriptCondition.
struct Spelling<'a> {
    tag: &'a str,
    ports: Vec<(&'a str, &'a str, f64)>,
}

fn spelling<'a>(kind: &'a str, registry: &'a Registry) -> Spelling<'a> {
    let Some(k) = registry.get(kind) else {
        return Spelling {
            tag: kind,
            ports: Vec::new(),
        };
    };
    Spelling {
        // BT.CPP's own name for the kind: its name, else the alias BT.CPP uses.
        tag: match BTCPP_BUILTINS.contains(&k.name) {
            true => k.name,
            false => registry.aliases_of(k.name).next().unwrap_or(k.name),
        },
        ports: k
            .port_aliases
            .iter()
            .map(|a| (a.port, a.alias, 1.0 / a.scale))
            .collect(),
    }
}

/// Rewrites the relative paths in `doc`'s path ports (a leaf's calibration file) to be
/// relative to `dir`, where the document is about to be written: reading resolves them
/// against the file they are written in.
pub fn rebase_paths(doc: &mut Document, registry: &Registry, dir: &Path) {
    fn walk(ast: &mut Ast, doc_sources: &super::source::Sources, registry: &Registry, dir: &Path) {
        let AstKind::Struct { name, fields } = &mut ast.kind else {
            if let AstKind::List(items) = &mut ast.kind {
                items
                    .iter_mut()
                    .for_each(|a| walk(a, doc_sources, registry, dir));
            }
            return;
        };
        let kind = name.as_ref().and_then(|(n, _)| registry.get(n));
        for f in fields {
            match f {
                Field::Named { name, value, .. } => {
                    let is_path = kind
                        .and_then(|k| k.resolve_port(name))
                        .is_some_and(|(p, _)| p.ty == Type::Path);
                    match (&mut value.kind, is_path) {
                        (AstKind::Str(p), true) if Path::new(p.as_str()).is_relative() => {
                            let from = doc_sources.get(value.span.file).path.parent();
                            let absolute = from.unwrap_or(Path::new("")).join(p.as_str());
                            *p = relative_to(&absolute, dir);
                        }
                        _ => walk(value, doc_sources, registry, dir),
                    }
                }
                Field::Positional(a) => walk(a, doc_sources, registry, dir),
            }
        }
    }
    let sources = std::mem::take(&mut doc.sources);
    for def in doc.trees.values_mut() {
        walk(&mut def.root, &sources, registry, dir);
    }
    doc.sources = sources;
}

/// Writes a document as BT.CPP v4 XML, for a file in `dir` (paths are written relative
/// to it, as reading resolves them).
pub fn write(doc: &Document, dir: &Path, registry: &Registry) -> String {
    let mut out = String::new();
    let main = doc.main.as_ref().map(|(m, _)| m.as_str());
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<root BTCPP_format=\"4\"");
    if let Some(m) = main {
        write!(out, " main_tree_to_execute=\"{}\"", escape(m)).unwrap();
    }
    out.push_str(">\n");
    if doc.rig.is_some()
        || doc.world.is_some()
        || doc.rate_hz.is_some()
        || !doc.blackboard.is_empty()
    {
        out.push_str("  <TendonTask");
        if let Some((r, _)) = &doc.rig {
            write!(out, " rig=\"{}\"", escape(&relative_to(r, dir))).unwrap();
        }
        if let Some((w, _)) = &doc.world {
            write!(out, " world=\"{}\"", escape(&relative_to(w, dir))).unwrap();
        }
        if let Some((r, _)) = &doc.rate_hz {
            write!(out, " rate_hz=\"{r}\"").unwrap();
        }
        out.push_str(">\n");
        for (key, _, value) in &doc.blackboard {
            writeln!(
                out,
                "    <Blackboard key=\"{}\" value=\"{}\"/>",
                escape(key),
                escape(&ron_text(value))
            )
            .unwrap();
        }
        out.push_str("  </TendonTask>\n");
    }
    for (name, def) in &doc.trees {
        writeln!(out, "  <BehaviorTree ID=\"{}\">", escape(name)).unwrap();
        write_node(&mut out, &def.root, doc, registry, 2);
        out.push_str("  </BehaviorTree>\n");
    }
    out.push_str("</root>\n");
    out
}

fn write_node(out: &mut String, ast: &Ast, doc: &Document, registry: &Registry, depth: usize) {
    let indent = "  ".repeat(depth);
    let (kind, fields): (&str, &[Field]) = match &ast.kind {
        AstKind::Ident(k) => (k, &[]),
        AstKind::Struct {
            name: Some((k, _)),
            fields,
        } => (k, fields),
        _ => return,
    };
    let is_tree = doc.trees.contains_key(kind);
    let spelled = spelling(kind, registry);
    let tag = match is_tree {
        true => "SubTree",
        false => spelled.tag,
    };
    let mut children: Vec<&Ast> = Vec::new();
    let mut attrs = String::new();
    if is_tree {
        write!(attrs, " ID=\"{}\"", escape(kind)).unwrap();
    }
    match syntax::positional(fields).as_slice() {
        [one] => match &one.kind {
            AstKind::List(items) => children.extend(items.iter()),
            _ => children.push(one),
        },
        many => children.extend(many.iter().copied()),
    }
    let mut cases: Option<&[Ast]> = None;
    for f in fields {
        let Field::Named { name, value, .. } = f else {
            continue;
        };
        match name.as_str() {
            "children" => {
                if let AstKind::List(items) = &value.kind {
                    children.extend(items.iter());
                }
                continue;
            }
            "child" => {
                children.push(value);
                continue;
            }
            "cases" if kind == "Switch" => {
                if let AstKind::List(items) = &value.kind {
                    cases = Some(items);
                }
                continue;
            }
            _ => {}
        }
        let (attr, scale) = spelled
            .ports
            .iter()
            .find(|(p, ..)| p == name)
            .map(|(_, a, k)| (*a, *k))
            .unwrap_or((name.as_str(), 1.0));
        let text = match (&value.kind, attr) {
            (AstKind::Str(s), a) if a == "code" || a == "if" || conditions::port(a).is_some() => {
                condition_to_script(s)
            }
            (AstKind::Int(i), _) if scale != 1.0 => format_number(*i as f64 * scale),
            (AstKind::Float(x), _) if scale != 1.0 => format_number(x * scale),
            (AstKind::Ident(v), "else") => v.to_uppercase(),
            _ => ron_text(value),
        };
        write!(attrs, " {attr}=\"{}\"", escape(&text)).unwrap();
    }
    let tag = match cases {
        // BT.CPP has Switch2 … Switch6.
        Some(c) if (2..=6).contains(&c.len()) => {
            for (i, case) in c.iter().enumerate() {
                write!(attrs, " case_{}=\"{}\"", i + 1, escape(&ron_text(case))).unwrap();
            }
            format!("Switch{}", c.len())
        }
        Some(c) => {
            let list: Vec<String> = c.iter().map(Ast::to_ron).collect();
            write!(attrs, " cases=\"[{}]\"", escape(&list.join(", "))).unwrap();
            "Switch".to_string()
        }
        None => tag.to_string(),
    };
    if children.is_empty() {
        writeln!(out, "{indent}<{tag}{attrs}/>").unwrap();
    } else {
        writeln!(out, "{indent}<{tag}{attrs}>").unwrap();
        for c in children {
            write_node(out, c, doc, registry, depth + 1);
        }
        writeln!(out, "{indent}</{tag}>").unwrap();
    }
}

/// `path` as written in a file in `dir`: relative to `dir` when it lies below it, else
/// absolute (a relative path would be read against `dir`).
pub fn relative_to(path: &Path, dir: &Path) -> String {
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (path, dir) = (absolute(path), absolute(dir));
    match path.strip_prefix(&dir) {
        Ok(rel) => rel.to_string_lossy().into_owned(),
        Err(_) => path.to_string_lossy().into_owned(),
    }
}

/// A number as BT.CPP reads it: an integer when it is one (to a millionth, so that
/// 2.01 s is written `msec="2010"`, not 2009.9999999999998).
fn format_number(x: f64) -> String {
    let r = x.round();
    if (x - r).abs() < 1e-6 && r.abs() < 1e15 {
        format!("{}", r as i64)
    } else {
        format!("{x}")
    }
}

/// A literal's text: strings bare (BT.CPP's attributes are strings), the rest as RON.
fn ron_text(ast: &Ast) -> String {
    match &ast.kind {
        AstKind::Str(s) => s.clone(),
        _ => ast.to_ron(),
    }
}

/// BehaviorTree.CPP's own built-ins: Groot2 knows them, so the node models leave them out.
const BTCPP_BUILTINS: [&str; 42] = [
    "LoopInt",
    "LoopDouble",
    "LoopBool",
    "LoopString",
    "WasEntryUpdated",
    "SkipUnlessUpdated",
    "WaitValueUpdate",
    "SequenceStar",
    "AsyncSequence",
    "AsyncFallback",
    "ParallelAll",
    "UnsetBlackboard",
    "AlwaysFailure",
    "AlwaysSuccess",
    "Delay",
    "Fallback",
    "ForceFailure",
    "ForceSuccess",
    "IfThenElse",
    "Inverter",
    "KeepRunningUntilFailure",
    "Parallel",
    "Precondition",
    "ReactiveFallback",
    "ReactiveSequence",
    "Repeat",
    "RunOnce",
    "Sequence",
    "SequenceWithMemory",
    "SetBlackboard",
    "SubTree",
    "Switch2",
    "Switch3",
    "Switch4",
    "Switch5",
    "Switch6",
    "Timeout",
    "WhileDoElse",
    "Script",
    "ScriptCondition",
    "Sleep",
    "RetryUntilSuccessful",
];

/// The node models Groot2 imports (`<TreeNodesModel>`): every kind BT.CPP does not have,
/// with its ports, their types, defaults and docs, so a tendon tree can be drawn in Groot2.
pub fn node_models(registry: &Registry) -> String {
    use crate::tree::ports::Direction;
    use crate::tree::registry::Category;
    let mut out = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<root BTCPP_format=\"4\">\n  <TreeNodesModel>\n",
    );
    for k in registry.kinds() {
        if BTCPP_BUILTINS.contains(&spelling(k.name, registry).tag) {
            continue;
        }
        let tag = match k.category {
            Category::Control => "Control",
            Category::Decorator => "Decorator",
            Category::Condition => "Condition",
            Category::Action | Category::SubTree => "Action",
        };
        writeln!(out, "    <{tag} ID=\"{}\">", escape(k.name)).unwrap();
        for p in &k.ports {
            let dir = match p.direction {
                Direction::Input => "input_port",
                Direction::Output => "output_port",
                Direction::InOut => "inout_port",
            };
            let default = p
                .default
                .as_ref()
                .map(|d| format!(" default=\"{}\"", escape(&d.to_string())))
                .unwrap_or_default();
            writeln!(
                out,
                "      <{dir} name=\"{}\" type=\"{}\"{default}>{}</{dir}>",
                escape(p.name),
                escape(&p.ty.to_string()),
                escape(p.doc)
            )
            .unwrap();
        }
        writeln!(out, "      <description>{}</description>", escape(k.doc)).unwrap();
        writeln!(out, "    </{tag}>").unwrap();
    }
    out.push_str("  </TreeNodesModel>\n</root>\n");
    out
}

fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::Status;
    use crate::tree::value::Value;

    #[test]
    fn plain_text_is_a_string_and_ron_is_ron_where_a_port_takes_any_value() {
        let registry = Registry::with_builtins();
        let xml = r#"<root BTCPP_format="4"><BehaviorTree ID="Main"><Sequence>
            <SetBlackboard output_key="m" value="hello world"/>
            <SetBlackboard output_key="n" value="3"/>
            <SetBlackboard output_key="v" value="[1.0, 2.0]"/>
            <ScriptCondition code="m == 'hello world' and n > 2"/>
        </Sequence></BehaviorTree></root>"#;
        let task = crate::file::load_str(Path::new("t.xml"), xml, &registry, None)
            .unwrap_or_else(|e| panic!("{e}"));
        let bb = &task.tree.blackboard;
        let get = |k| bb.get(bb.find(k).unwrap()).cloned();
        assert_eq!(get("n"), None, "nothing ran yet");
        assert_eq!(bb.ty(bb.find("m").unwrap()), &Type::Str);
        assert_eq!(bb.ty(bb.find("n").unwrap()), &Type::Int);
        assert!(
            matches!(bb.ty(bb.find("v").unwrap()), Type::Vector | Type::Array(_)),
            "{}",
            bb.ty(bb.find("v").unwrap())
        );
    }

    #[test]
    fn durations_are_written_in_whole_milliseconds() {
        assert_eq!(format_number(2.01 * 1e3), "2010");
        assert_eq!(format_number(0.0005 * 1e3), "0.5");
    }

    #[test]
    fn nesting_deeper_than_the_limit_is_an_error_not_a_stack_overflow() {
        let depth = 10_000;
        let xml = format!(
            "<root><BehaviorTree ID=\"Main\">{}<AlwaysSuccess/>{}</BehaviorTree></root>",
            "<Inverter>".repeat(depth),
            "</Inverter>".repeat(depth)
        );
        let (_, errors) = read(Path::new("deep.xml"), &xml, &Registry::with_builtins());
        assert!(
            errors.iter().any(|e| e.message.contains("nest deeper")),
            "{errors:?}"
        );
    }

    #[test]
    fn scripts_and_conditions_translate_both_ways() {
        assert_eq!(script_to_condition("ok && n > 1"), "{ok} && {n} > 1");
        assert_eq!(
            script_to_condition("state == 'open' || !busy"),
            "{state} == 'open' || !{busy}"
        );
        assert_eq!(
            script_to_condition("x >= 1.5e3 && true"),
            "{x} >= 1.5e3 && true"
        );
        assert_eq!(script_to_condition("a and not b"), "{a} and not {b}");
        assert_eq!(condition_to_script("{ok} && {n} > 1"), "ok && n > 1");
        assert_eq!(condition_to_script("{mode} == \"fast\""), "mode == 'fast'");
    }

    /// Loads `xml`, ticks it once, and gives the root's status and the named keys' values.
    fn run_once(xml: &str, keys: &[&str]) -> Result<(Status, Vec<Option<Value>>), String> {
        let registry = Registry::with_builtins();
        let mut task = crate::file::load_str(Path::new("t.xml"), xml, &registry, None)
            .map_err(|e| e.to_string())?;
        let status = task.tree.tick(std::time::Duration::ZERO, None);
        let bb = &task.tree.blackboard;
        let values = keys
            .iter()
            .map(|k| bb.find(k).and_then(|s| bb.get(s).cloned()))
            .collect();
        Ok((status, values))
    }

    const MODEL: &str = r#"<TreeNodesModel><SubTree ID="Sub">
            <input_port name="gain" default="42"/>
            <output_port name="result" default="{out}"/>
            <input_port name="who"/>
        </SubTree></TreeNodesModel>
        <BehaviorTree ID="Sub"><Script code="result := gain + 1; seen := who"/></BehaviorTree>"#;

    #[test]
    fn a_subtree_model_gives_the_ports_a_call_leaves_out_and_requires_the_rest() {
        let call = |attrs: &str| {
            format!(
                r#"<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main"><Sequence>
                <Script code="name := 'ann'"/><SubTree ID="Sub" {attrs}/></Sequence></BehaviorTree>{MODEL}</root>"#
            )
        };
        // The defaults: gain is 42, result goes to the caller's {out}.
        let (status, values) = run_once(&call(r#"who="{name}""#), &["out"]).unwrap();
        assert_eq!(
            (status, values),
            (Status::Success, vec![Some(Value::Int(43))])
        );
        // A port the call gives wins over its default.
        let (_, values) = run_once(
            &call(r#"who="{name}" gain="1" result="{mine}""#),
            &["mine", "out"],
        )
        .unwrap();
        assert_eq!(values, vec![Some(Value::Int(2)), None]);
        // `who` has no default: a call without it is refused, at the call.
        let err = run_once(&call(""), &[]).unwrap_err();
        assert!(err.contains("called without `who`"), "{err}");
        assert!(err.contains("t.xml:2:"), "{err}");
    }

    #[test]
    fn autoremap_shares_every_key_but_private_ones_with_the_caller() {
        let xml = r#"<root BTCPP_format="4" main_tree_to_execute="Main">
            <BehaviorTree ID="Main"><Sequence>
                <Script code="msg := 'hi'; _own := 1"/>
                <SubTree ID="Sub" _autoremap="true" kept="{=}" fixed="7"/>
            </Sequence></BehaviorTree>
            <BehaviorTree ID="Sub"><Script code="reply := msg .. '!'; _own := 2; kept := fixed"/></BehaviorTree>
        </root>"#;
        let (status, values) = run_once(xml, &["reply", "_own", "kept"]).unwrap();
        assert_eq!(status, Status::Success);
        // `reply` and `msg` are the caller's; `_own` stays the subtree's; `kept="{=}"` is
        // the caller's `kept`; `fixed="7"` a literal of the call's own.
        assert_eq!(
            values,
            vec![
                Some(Value::Str("hi!".into())),
                Some(Value::Int(1)),
                Some(Value::Int(7))
            ]
        );
        // With autoremap off the subtree's keys are its own: `msg` is read but never written.
        let off = xml.replace(r#"_autoremap="true""#, r#"_autoremap="0""#);
        assert!(run_once(&off, &[]).unwrap_err().contains("msg"));
        let bad = xml.replace(r#"_autoremap="true""#, r#"_autoremap="yes""#);
        assert!(
            run_once(&bad, &[])
                .unwrap_err()
                .contains("true or false, found `yes`")
        );
    }
}

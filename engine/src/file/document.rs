//! The tree-file format: reading a file and its includes into named trees.
//!
//! ```ron
//! Tendon(
//!     main: "Pick",                          // the tree to run (optional with one tree)
//!     rig: "rigs/sim_barrett_wam.ron",       // default rig, relative to this file
//!     world: "worlds/table_household.ron",   // default world for simulated rigs
//!     rate_hz: 100.0,                        // default tick rate
//!     include: ["lib/common.ron"],           // files whose trees this file may use
//!     blackboard: { "target": Pose(frame: "world", xyz: (0.6, 0.0, 0.1)) },
//!     trees: {
//!         "Pick": Sequence([ ... ]),
//!     },
//! )
//! ```
//!
//! The outer name (`Tendon`) is optional. Included files have the same form; their trees
//! join the including file's (a name defined twice is an error), their `main`, `rig`,
//! `world` and `rate_hz` are ignored, and their `blackboard` values are merged.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::source::{Diagnostic, FileId, Sources, Span, suggest};
use super::syntax::{self, Ast, AstKind, Field};

/// A named tree as written.
#[derive(Clone, Debug)]
pub struct TreeDef {
    pub name: String,
    pub name_span: Span,
    pub root: Ast,
}

/// A tree file with its includes resolved.
#[derive(Default)]
pub struct Document {
    pub sources: Sources,
    pub trees: BTreeMap<String, TreeDef>,
    pub main: Option<(String, Span)>,
    pub rig: Option<(PathBuf, Span)>,
    pub world: Option<(PathBuf, Span)>,
    pub rate_hz: Option<(f64, Span)>,
    /// Initial blackboard values of the main tree, in file order.
    pub blackboard: Vec<(String, Span, Ast)>,
    /// The file that was loaded (the first source).
    pub path: PathBuf,
    /// Every file read, canonical: a file included twice (a diamond) is read once.
    pub files_read: Vec<PathBuf>,
}

pub use crate::runtime::RATE_RANGE_HZ;

const TOP_FIELDS: [&str; 7] = [
    "main",
    "rig",
    "world",
    "rate_hz",
    "include",
    "blackboard",
    "trees",
];

/// Reads `path` and everything it includes. Returns the document with every error found;
/// the document is usable only when the list is empty.
pub fn load(path: &Path) -> (Document, Vec<Diagnostic>) {
    let mut doc = Document {
        path: path.to_path_buf(),
        ..Default::default()
    };
    let mut errors = Vec::new();
    load_file(&mut doc, path, None, true, &mut Vec::new(), &mut errors);
    resolve_main(&mut doc, &mut errors);
    (doc, errors)
}

impl Document {
    /// Loads a tree file from text (for tests and tools); `path` names it in errors and
    /// anchors its includes.
    pub fn from_text(path: &Path, text: &str) -> (Document, Vec<Diagnostic>) {
        let mut doc = Document {
            path: path.to_path_buf(),
            ..Default::default()
        };
        let mut errors = Vec::new();
        let id = doc.sources.add(path, text.to_string());
        read_document(
            &mut doc,
            id,
            true,
            &mut vec![path.to_path_buf()],
            &mut errors,
        );
        resolve_main(&mut doc, &mut errors);
        (doc, errors)
    }
}

/// Without `main`, a file's only tree is its main tree; `main` must name a defined tree.
pub(super) fn resolve_main(doc: &mut Document, errors: &mut Vec<Diagnostic>) {
    if !errors.is_empty() {
        return;
    }
    match &doc.main {
        None if doc.trees.len() == 1 => {
            let (name, def) = doc.trees.iter().next().expect("one tree");
            doc.main = Some((name.clone(), def.name_span));
        }
        None => {
            let names: Vec<&str> = doc.trees.keys().map(String::as_str).collect();
            let file = doc.sources.find(&doc.path).unwrap_or(FileId(0));
            let msg = match names.is_empty() {
                true => "this file defines no trees".to_string(),
                false => "this file defines several trees but no `main`".to_string(),
            };
            errors.push(Diagnostic::new(Span::new(file, 0, 1), msg).with_help(
                match names.is_empty() {
                    true => "add `trees: { \"Main\": Sequence([...]) }`".to_string(),
                    false => format!("add `main: \"...\"`, one of: {}", names.join(", ")),
                },
            ));
        }
        Some((main, span)) if !doc.trees.contains_key(main) => {
            let mut d = Diagnostic::new(
                *span,
                format!("`main` names tree `{main}`, which is not defined"),
            );
            if let Some(h) = suggest(main, doc.trees.keys().map(String::as_str)) {
                d = d.with_help(h);
            }
            errors.push(d);
        }
        Some(_) => {}
    }
}

fn load_file(
    doc: &mut Document,
    path: &Path,
    included_at: Option<Span>,
    top: bool,
    stack: &mut Vec<PathBuf>,
    errors: &mut Vec<Diagnostic>,
) {
    let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    if let Some(pos) = stack.iter().position(|p| *p == canonical) {
        let chain: Vec<String> = stack[pos..]
            .iter()
            .chain(std::iter::once(&canonical))
            .map(|p| {
                p.file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default()
            })
            .collect();
        if let Some(at) = included_at {
            errors.push(Diagnostic::new(
                at,
                format!("include cycle: {}", chain.join(" → ")),
            ));
        }
        return;
    }
    if doc.files_read.contains(&canonical) {
        return; // included again through another file: its trees are there already
    }
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            match included_at {
                Some(at) => errors.push(Diagnostic::new(
                    at,
                    format!("cannot read included file {}: {e}", path.display()),
                )),
                None => {
                    // No span to point at: record the file with its error as text.
                    let id = doc.sources.add(path, String::new());
                    errors.push(Diagnostic::new(
                        Span::new(id, 0, 0),
                        format!("cannot read {}: {e}", path.display()),
                    ));
                }
            }
            return;
        }
    };
    doc.files_read.push(canonical.clone());
    let id = doc.sources.add(path, text);
    stack.push(canonical);
    read_document(doc, id, top, stack, errors);
    stack.pop();
}

fn read_document(
    doc: &mut Document,
    id: FileId,
    top: bool,
    stack: &mut Vec<PathBuf>,
    errors: &mut Vec<Diagnostic>,
) {
    let text = doc.sources.get(id).text.clone();
    let ast = match syntax::parse(id, &text) {
        Ok(a) => a,
        Err(e) => {
            errors.push(Diagnostic::new(
                e.span,
                format!("syntax error: {}", e.message),
            ));
            return;
        }
    };
    let fields = match &ast.kind {
        AstKind::Struct { fields, .. } => fields,
        _ => {
            errors.push(Diagnostic::new(
                ast.span,
                format!(
                    "a tree file is a struct `Tendon(trees: {{...}})`, found {}",
                    ast.describe()
                ),
            ));
            return;
        }
    };
    let dir = doc
        .sources
        .get(id)
        .path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let mut includes = Vec::new();
    for f in fields {
        let (name, name_span, value) = match f {
            Field::Named {
                name,
                name_span,
                value,
            } => (name.as_str(), *name_span, value),
            Field::Positional(v) => {
                errors.push(Diagnostic::new(
                    v.span,
                    "expected a named field (`trees: {...}`)",
                ));
                continue;
            }
        };
        match name {
            "main" | "rig" | "world" => {
                let Some(s) = string(value, errors) else {
                    continue;
                };
                if !top {
                    continue;
                }
                match name {
                    "main" => doc.main = Some((s.to_string(), value.span)),
                    "rig" => doc.rig = Some((dir.join(s), value.span)),
                    _ => doc.world = Some((dir.join(s), value.span)),
                }
            }
            "rate_hz" => {
                let hz = match value.kind {
                    AstKind::Float(x) => Some(x),
                    AstKind::Int(i) => Some(i as f64),
                    _ => None,
                };
                match hz {
                    Some(hz) if RATE_RANGE_HZ.contains(&hz) => {
                        if top {
                            doc.rate_hz = Some((hz, value.span));
                        }
                    }
                    _ => errors.push(Diagnostic::new(
                        value.span,
                        format!(
                            "`rate_hz` must be a number of Hz from {} to {}",
                            RATE_RANGE_HZ.start(),
                            RATE_RANGE_HZ.end()
                        ),
                    )),
                }
            }
            "include" => match &value.kind {
                AstKind::List(items) => {
                    for item in items {
                        if let Some(s) = string(item, errors) {
                            includes.push((dir.join(s), item.span));
                        }
                    }
                }
                _ => errors.push(Diagnostic::new(
                    value.span,
                    "`include` is a list of file paths",
                )),
            },
            "blackboard" => match &value.kind {
                AstKind::Map(entries) => {
                    for (k, v) in entries {
                        if let Some(key) = string(k, errors) {
                            if let Some(prev) = doc.blackboard.iter().find(|(n, ..)| n == key) {
                                let (line, col) =
                                    doc.sources.get(prev.1.file).line_col(prev.1.start as usize);
                                errors.push(Diagnostic::new(k.span, format!("blackboard key `{key}` is set twice (first at line {line}, column {col})")));
                                continue;
                            }
                            doc.blackboard.push((key.to_string(), k.span, v.clone()));
                        }
                    }
                }
                _ => errors.push(Diagnostic::new(
                    value.span,
                    "`blackboard` is a map: { \"key\": value }",
                )),
            },
            "trees" => match &value.kind {
                AstKind::Map(entries) => {
                    for (k, v) in entries {
                        let Some(tree) = string(k, errors) else {
                            continue;
                        };
                        if let Some(prev) = doc.trees.get(tree) {
                            let p = doc.sources.get(prev.name_span.file);
                            let (line, col) = p.line_col(prev.name_span.start as usize);
                            errors.push(Diagnostic::new(
                                k.span,
                                format!(
                                    "tree `{tree}` is defined twice (first at {}:{line}:{col})",
                                    p.path.display()
                                ),
                            ));
                            continue;
                        }
                        doc.trees.insert(
                            tree.to_string(),
                            TreeDef {
                                name: tree.to_string(),
                                name_span: k.span,
                                root: v.clone(),
                            },
                        );
                    }
                }
                _ => errors.push(Diagnostic::new(
                    value.span,
                    "`trees` is a map: { \"Name\": Node(...) }",
                )),
            },
            other => {
                let mut d =
                    Diagnostic::new(name_span, format!("unknown field `{other}` in a tree file"));
                d = d.with_help(
                    suggest(other, TOP_FIELDS)
                        .unwrap_or_else(|| format!("fields: {}", TOP_FIELDS.join(", "))),
                );
                errors.push(d);
            }
        }
    }
    for (path, span) in includes {
        load_file(doc, &path, Some(span), false, stack, errors);
    }
}

fn string<'a>(ast: &'a Ast, errors: &mut Vec<Diagnostic>) -> Option<&'a str> {
    match &ast.kind {
        AstKind::Str(s) => Some(s),
        _ => {
            errors.push(Diagnostic::new(
                ast.span,
                format!("expected a string, found {}", ast.describe()),
            ));
            None
        }
    }
}

/// Writes a document as a RON tree file in `dir` (its trees, main, rig, world, rate and
/// blackboard; includes are written inline; paths relative to `dir`).
pub fn write_ron(doc: &Document, dir: &Path) -> String {
    use super::xml::relative_to;
    let mut out = String::from("Tendon(\n");
    if let Some((m, _)) = &doc.main {
        out.push_str(&format!("    main: {m:?},\n"));
    }
    if let Some((r, _)) = &doc.rig {
        out.push_str(&format!("    rig: {:?},\n", relative_to(r, dir)));
    }
    if let Some((w, _)) = &doc.world {
        out.push_str(&format!("    world: {:?},\n", relative_to(w, dir)));
    }
    if let Some((r, _)) = &doc.rate_hz {
        out.push_str(&format!("    rate_hz: {r:?},\n"));
    }
    if !doc.blackboard.is_empty() {
        out.push_str("    blackboard: {\n");
        for (k, _, v) in &doc.blackboard {
            out.push_str(&format!("        {k:?}: {},\n", v.to_ron()));
        }
        out.push_str("    },\n");
    }
    out.push_str("    trees: {\n");
    for (name, def) in &doc.trees {
        out.push_str(&format!(
            "        {name:?}: {},\n",
            def.root.to_ron_pretty(2)
        ));
    }
    out.push_str("    },\n)\n");
    out
}

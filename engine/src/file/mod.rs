//! Tree files: the RON format users write tasks in, read with positions, validated with
//! every error located as file:line:col, and built into a [`Tree`](crate::tree::Tree).
//!
//! - [`syntax`]: a RON reader that keeps spans;
//! - [`document`]: the file format (named trees, main, rig, world, includes, blackboard);
//! - [`literal`]: typed literals (numbers, poses, wrenches, vectors, enums, user types);
//! - [`compile`]: validation and building;
//! - [`source`]: sources, spans and rendered diagnostics;
//! - [`xml`]: BehaviorTree.CPP v4 XML, read as a document and written from one.

pub mod compile;
pub mod document;
pub mod literal;
mod rig_catalog;
pub mod source;
pub mod syntax;
pub mod xml;

use std::path::{Path, PathBuf};

pub use compile::{DeviceCatalog, DeviceList};
pub use document::Document;
pub use source::{Diagnostic, Sources};

use crate::tree::{Registry, Tree};

/// A task read from a tree file: its main tree plus the defaults the file names.
pub struct Task {
    pub tree: Tree,
    pub main: String,
    pub path: PathBuf,
    pub rig: Option<PathBuf>,
    pub world: Option<PathBuf>,
    pub rate_hz: Option<f64>,
}

/// Errors of a tree file, with the sources needed to render them.
pub struct LoadError {
    pub sources: Sources,
    pub diagnostics: Vec<Diagnostic>,
}

impl LoadError {
    /// Every error rendered with its location and excerpt.
    pub fn render(&self) -> String {
        source::Diagnostics(self.diagnostics.clone()).render(&self.sources)
    }

    /// One `file:line:col: message` line per error.
    pub fn short(&self) -> Vec<String> {
        self.diagnostics
            .iter()
            .map(|d| d.short(&self.sources))
            .collect()
    }
}

impl std::fmt::Debug for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.render())
    }
}

fn into_task(
    doc: Document,
    registry: &Registry,
    rig: Option<&dyn DeviceCatalog>,
) -> Result<Task, LoadError> {
    match compile::compile(&doc, registry, rig) {
        Ok(tree) => Ok(Task {
            tree,
            main: doc.main.map(|(m, _)| m).unwrap_or_default(),
            path: doc.path,
            rig: doc.rig.map(|(p, _)| p),
            world: doc.world.map(|(p, _)| p),
            rate_hz: doc.rate_hz.map(|(r, _)| r),
        }),
        Err(diagnostics) => Err(LoadError {
            sources: doc.sources,
            diagnostics,
        }),
    }
}

/// Reads a tree file, RON or (by its `.xml` extension) BehaviorTree.CPP XML, without
/// validating it.
pub fn read(path: &Path, registry: &Registry) -> (Document, Vec<Diagnostic>) {
    match xml::is_xml(path) {
        true => xml::load(path, registry),
        false => document::load(path),
    }
}

/// Reads, validates and builds the tree file at `path` (RON, or BT.CPP XML).
pub fn load(
    path: &Path,
    registry: &Registry,
    rig: Option<&dyn DeviceCatalog>,
) -> Result<Task, LoadError> {
    let (doc, errors) = read(path, registry);
    if !errors.is_empty() {
        return Err(LoadError {
            sources: doc.sources,
            diagnostics: errors,
        });
    }
    into_task(doc, registry, rig)
}

/// Like [`load`], from text (`path` names the text in errors and anchors includes).
pub fn load_str(
    path: &Path,
    text: &str,
    registry: &Registry,
    rig: Option<&dyn DeviceCatalog>,
) -> Result<Task, LoadError> {
    let (doc, errors) = match xml::is_xml(path) {
        true => xml::read(path, text, registry),
        false => Document::from_text(path, text),
    };
    if !errors.is_empty() {
        return Err(LoadError {
            sources: doc.sources,
            diagnostics: errors,
        });
    }
    into_task(doc, registry, rig)
}

/// Validates a tree file without building it; the errors, if any.
pub fn check(
    path: &Path,
    registry: &Registry,
    rig: Option<&dyn DeviceCatalog>,
) -> Result<Document, LoadError> {
    let (doc, mut errors) = read(path, registry);
    if errors.is_empty() {
        errors = compile::check(&doc, registry, rig);
    }
    if errors.is_empty() {
        Ok(doc)
    } else {
        Err(LoadError {
            sources: doc.sources,
            diagnostics: errors,
        })
    }
}

/// Parses `text`, written as in a tree file, as a value of type `ty` (a command line's
/// `--set key=value`). The error names `origin` and points into the text.
pub fn parse_literal(
    origin: &str,
    text: &str,
    ty: &crate::tree::value::Type,
    registry: &Registry,
) -> Result<crate::tree::value::Value, String> {
    let mut sources = source::Sources::default();
    let file = sources.add(origin, text.to_string());
    let ast = syntax::parse(file, text)
        .map_err(|e| source::Diagnostic::new(e.span, e.message).render(&sources))?;
    literal::to_value(&ast, ty, registry, &sources).map_err(|d| d.render(&sources))
}

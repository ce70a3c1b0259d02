//! `tendon convert`: RON <-> BehaviorTree.CPP v4 XML.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tendon::file::{self};
use tendon::tree::Registry;

/// `tendon convert`: RON ↔ BT.CPP XML, after validation.
pub(crate) fn convert(
    registry: &Registry,
    path: &Path,
    to: Option<&str>,
    output: Option<PathBuf>,
) -> ExitCode {
    let to_xml = match to {
        Some("xml") => true,
        Some("ron") => false,
        Some(other) => {
            eprintln!("error: --to takes `ron` or `xml`, not `{other}`");
            return ExitCode::FAILURE;
        }
        None => !file::xml::is_xml(path),
    };
    let (mut doc, errors) = file::read(path, registry);
    let errors = match errors.is_empty() {
        true => file::compile::check(&doc, registry, None),
        false => errors,
    };
    if !errors.is_empty() {
        eprint!("{}", file::source::Diagnostics(errors).render(&doc.sources));
        return ExitCode::FAILURE;
    }
    // Paths are written relative to where the output goes (beside the input for stdout).
    let dir = output
        .as_deref()
        .unwrap_or(path)
        .parent()
        .unwrap_or(Path::new(""));
    file::xml::rebase_paths(&mut doc, registry, dir);
    let text = match to_xml {
        true => file::xml::write(&doc, dir, registry),
        false => file::document::write_ron(&doc, dir),
    };
    match output {
        None => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Some(o) => match std::fs::write(&o, text) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: cannot write {}: {e}", o.display());
                ExitCode::FAILURE
            }
        },
    }
}

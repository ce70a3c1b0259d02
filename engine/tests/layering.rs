//! The engine's modules form a chain, and the chain is kept: the tree (nodes, blackboard) and
//! the runtime know nothing of files, hosts or transport; the host (plugins, devices, driver
//! host) knows nothing of the transport or of sessions, which build on it. A `use` of a later
//! module from an earlier one fails here, naming the file and line. (It reads `crate::` paths,
//! also grouped on one line; a `use crate::{...}` spread over several lines, or a path through
//! `super::super`, escapes it.)

use std::path::Path;

/// Every `.rs` file under `dir`, with its text.
fn sources(dir: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            out.extend(sources(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push((
                path.display().to_string(),
                std::fs::read_to_string(&path).unwrap(),
            ));
        }
    }
    out
}

#[test]
fn earlier_modules_never_use_later_ones() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let rules: [(&str, &[&str]); 3] = [
        ("tree", &["file", "host", "transport", "session", "runtime"]),
        ("runtime", &["file", "host", "transport", "session"]),
        ("host", &["transport", "session", "file"]),
    ];
    // The RON reader (with spans) lives among the tree files but depends on nothing: the host
    // reads driver configs with it.
    let shared = ["crate::file::syntax", "crate::file::source"];
    let mut found = Vec::new();
    for (module, later) in rules {
        for (file, text) in sources(&src.join(module)) {
            for (n, line) in text.lines().enumerate() {
                // Code, not docs: a doc comment may point the reader onwards.
                if line.trim_start().starts_with("//") {
                    continue;
                }
                for l in later {
                    // `crate::x`, and `x` inside a grouped `use crate::{...}` on this line.
                    let grouped = line
                        .split("crate::{")
                        .skip(1)
                        .any(|g| g.split([',', '}', ' ', ':']).any(|name| name == *l));
                    let direct = line.contains(&format!("crate::{l}"))
                        && !shared.iter().any(|s| line.contains(s));
                    if direct || grouped {
                        found.push(format!(
                            "{file}:{}: {module} uses {l}: {}",
                            n + 1,
                            line.trim()
                        ));
                    }
                }
            }
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

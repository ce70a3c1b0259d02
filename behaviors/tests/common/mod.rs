//! Source scans shared by the tests that guard what the behaviours may name.

use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, build output (`target`) and hidden directories left out.
pub fn rust_sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    walk(dir, &mut out);
    out
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            if name != "target" && !name.starts_with('.') {
                walk(&path, out);
            }
        } else if name.ends_with(".rs") {
            out.push(path);
        }
    }
}

/// `file:line: name` for every line of `files` that `names` (by its rule) says names
/// something forbidden; `names` returns what the line names.
pub fn lines_naming(files: &[PathBuf], names: impl Fn(&str) -> Vec<&'static str>) -> Vec<String> {
    let mut found = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            for name in names(line) {
                found.push(format!("{}:{}: {name}", file.display(), n + 1));
            }
        }
    }
    found
}

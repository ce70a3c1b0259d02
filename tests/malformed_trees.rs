//! The malformed-tree corpus: every file in `tests/malformed/` must be refused with the
//! located message stored beside it (`NN_name.expected`: the rendered errors, with paths
//! relative to `tests/`).
//!
//! To add a case, write `tests/malformed/NN_what_is_wrong.ron`, run
//! `TENDON_BLESS=1 cargo test -p tendon-e2e --test malformed_trees`, and read the new
//! `.expected` file before committing it: it is the specification of the message.

use std::path::{Path, PathBuf};

use tendon::file::{self, DeviceCatalog};
use tendon::tree::Registry;
use tendon::tree::ports::PortSpec;
use tendon::tree::registry::{Category, Children, NodeKind};

/// The product's registry plus two leaves with device ports, standing in for the grasping
/// leaves so that the device checks can be exercised with the built-ins alone.
fn registry() -> Registry {
    let mut r = tendon_behaviors::registry();
    for (name, port, kind) in [("TestGrip", "hand", "hand"), ("TestMoveArm", "arm", "arm")] {
        r.register(
            NodeKind::new(
                name,
                Category::Action,
                Children::None,
                "test leaf commanding a device",
                |_| Ok(Box::new(tendon::tree::leaf::AlwaysSuccess)),
            )
            .port(PortSpec::commanded_device(port, kind, "the device")),
        );
    }
    r
}

fn tests_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Checks one file (against the rig it names) and renders its errors.
fn render(path: &Path, registry: &Registry) -> String {
    let (doc, _) = file::document::load(path);
    let rig = doc
        .rig
        .as_ref()
        .map(|(p, _)| tendon::host::rig::Rig::load(p).expect("the corpus rigs load"));
    let result = file::check(
        path,
        registry,
        rig.as_ref().map(|r| r as &dyn DeviceCatalog),
    );
    let out = match result {
        Ok(_) => "no errors\n".to_string(),
        Err(e) => e.render(),
    };
    let prefix = format!("{}/", tests_dir().display());
    out.replace(&prefix, "")
}

#[test]
fn every_malformed_tree_is_refused_with_its_located_message() {
    let registry = registry();
    let dir = tests_dir().join("malformed");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/malformed exists")
        .map(|e| e.expect("readable").path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    // Every case has its expected message, and every expected message its case.
    let expected_files = std::fs::read_dir(&dir)
        .expect("tests/malformed exists")
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "expected"))
        })
        .count();
    let bless = std::env::var_os("TENDON_BLESS").is_some();
    assert!(
        !(bless && std::env::var_os("CI").is_some()),
        "TENDON_BLESS is set under CI: a test may not bless itself"
    );
    if !bless {
        assert_eq!(
            expected_files,
            files.len(),
            "{} cases but {expected_files} .expected files",
            files.len()
        );
    }
    let mut mismatches = Vec::new();
    for f in &files {
        let got = render(f, &registry);
        assert!(
            !got.starts_with("no errors"),
            "{} was accepted",
            f.display()
        );
        // Every error names file:line:col.
        assert!(
            got.contains(".ron:"),
            "{}: no location in\n{got}",
            f.display()
        );
        let expected_path = f.with_extension("expected");
        if bless {
            std::fs::write(&expected_path, &got).expect("write .expected");
            continue;
        }
        let expected = std::fs::read_to_string(&expected_path)
            .unwrap_or_else(|_| panic!("{} has no .expected file (bless it)", f.display()));
        if got != expected {
            mismatches.push(format!(
                "--- {}\nexpected:\n{expected}\ngot:\n{got}",
                f.display()
            ));
        }
    }
    assert!(
        mismatches.is_empty(),
        "{} mismatches:\n{}",
        mismatches.len(),
        mismatches.join("\n")
    );
}

#[test]
fn every_shipped_tree_checks_clean() {
    let registry = tendon_behaviors::registry();
    let trees = tests_dir().join("../trees");
    let mut checked = 0;
    for e in std::fs::read_dir(&trees).expect("trees/ exists") {
        let p = e.expect("readable").path();
        if p.extension().is_some_and(|x| x == "ron") {
            let (doc, _) = file::document::load(&p);
            let rig = doc
                .rig
                .as_ref()
                .map(|(r, _)| tendon::host::rig::Rig::load(r).expect("rig loads"));
            if let Err(e) =
                file::check(&p, &registry, rig.as_ref().map(|r| r as &dyn DeviceCatalog))
            {
                panic!("{} has errors:\n{e}", p.display());
            }
            checked += 1;
        }
    }
    assert!(checked >= 1);
}

#[test]
fn the_readme_example_is_the_shipped_example_tree() {
    let readme = std::fs::read_to_string(tests_dir().join("../README.md")).expect("README.md");
    let start = readme
        .find("```ron\n// trees/pick_example.ron")
        .expect("the example block")
        + "```ron\n".len();
    let end = start + readme[start..].find("```").expect("closing fence");
    let file = std::fs::read_to_string(tests_dir().join("../trees/pick_example.ron"))
        .expect("the example tree");
    assert_eq!(
        &readme[start..end],
        file,
        "README.md and trees/pick_example.ron differ"
    );
}

#[test]
fn a_file_included_through_two_others_is_read_once() {
    let path = tests_dir().join("includes/diamond.ron");
    let registry = tendon_behaviors::registry();
    let task = file::load(&path, &registry, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(task.main, "Main");
    let kinds: Vec<&str> = task.tree.nodes.iter().map(|n| n.kind.as_str()).collect();
    assert_eq!(
        kinds.iter().filter(|k| **k == "Step").count(),
        2,
        "{kinds:?}"
    );
}

#[test]
fn the_readme_error_example_is_what_check_prints() {
    // README.md shows `tendon check` on trees/pick_example.ron with its `lift` Wait
    // misspelt: the text must be what the validator prints for exactly that file.
    let readme = std::fs::read_to_string(tests_dir().join("../README.md")).expect("README.md");
    let start = readme
        .find("  ```text\n  error: unknown node kind `Wiat`")
        .expect("the error example")
        + "  ```text\n".len();
    let end = start + readme[start..].find("  ```").expect("closing fence");
    let shown: String = readme[start..end]
        .lines()
        .map(|l| l.strip_prefix("  ").unwrap_or(l))
        .collect::<Vec<_>>()
        .join("\n");
    let path = tests_dir().join("../trees/pick_example.ron");
    let tree = std::fs::read_to_string(&path).unwrap();
    let misspelt = tree.replacen("Wait(name: \"lift\"", "Wiat(name: \"lift\"", 1);
    let (doc, errors) = file::Document::from_text(&path, &misspelt);
    assert!(errors.is_empty(), "the file itself reads");
    let registry = tendon_behaviors::registry();
    let errors = file::compile::check(&doc, &registry, None);
    let err = tendon::file::source::Diagnostics(errors)
        .render(&doc.sources)
        .replace(&path.display().to_string(), "trees/pick_example.ron");
    assert_eq!(
        shown.trim_end(),
        err.trim_end(),
        "README.md shows:\n{shown}\ncheck prints:\n{err}"
    );
}

//! The fuzz target's body (`engine/fuzz/fuzz_targets/tree_loader_input.rs`) built with the
//! workspace, so CI keeps it compiling, and run on its seed corpus and the malformed-tree
//! corpus: every input loads or is refused, and what loads ticks and halts to rest.

#[path = "../fuzz/fuzz_targets/tree_loader_input.rs"]
mod input;

use std::path::Path;

#[test]
fn the_fuzz_target_runs_clean_on_its_seeds_and_the_malformed_corpus() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut inputs = 0;
    for dir in ["fuzz/seeds", "../tests/malformed"] {
        let mut files: Vec<_> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "ron"))
            .collect();
        files.sort();
        for f in files {
            input::run(&std::fs::read(&f).unwrap());
            inputs += 1;
        }
    }
    assert!(inputs >= 120, "{inputs} inputs");
}

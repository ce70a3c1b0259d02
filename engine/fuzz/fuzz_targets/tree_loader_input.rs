//! The body of the `tree_loader` fuzz target: any text must give a tree or located errors,
//! never a panic, and whatever is valid is built, ticked, halted mid-run and halted to rest.
//! Kept apart from the libFuzzer glue so that `engine/tests/fuzz_target.rs` compiles it with
//! the workspace and runs it on the seed corpus in every test run.

use std::path::Path;

use tendon::file::{DeviceList, compile, document::Document};
use tendon::tree::{Halt, Registry};

thread_local! {
    static REGISTRY: Registry = Registry::with_builtins();
}

/// One fuzz input.
pub fn run(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let rig = DeviceList {
        name: "fuzz".into(),
        devices: vec![("hand".into(), "hand".into()), ("arm".into(), "arm".into())],
    };
    REGISTRY.with(|registry| {
        let (doc, errors) = Document::from_text(Path::new("fuzz.ron"), text);
        for e in &errors {
            let _ = e.render(&doc.sources);
        }
        if errors.is_empty() {
            let checked = compile::check(&doc, registry, Some(&rig));
            for e in &checked {
                let _ = e.render(&doc.sources);
            }
            if let Ok(mut tree) = compile::compile(&doc, registry, Some(&rig)) {
                // Tick whatever was built, halt it mid-run, tick again, then halt it to rest:
                // a validated tree never panics, and a halt always ends (see
                // engine/tests/no_panic.rs for the same over generated trees).
                let mut t = 0u64;
                let mut now = || {
                    t += 50;
                    std::time::Duration::from_millis(t)
                };
                for i in 0..20 {
                    tree.tick(now(), None);
                    if i == 7 {
                        tree.halt(now(), None);
                    }
                }
                let rested = (0..2000).any(|_| tree.halt(now(), None) == Halt::Done);
                assert!(rested, "a halt did not end");
            }
        }
    });
}

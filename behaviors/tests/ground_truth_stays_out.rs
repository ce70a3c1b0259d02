//! The leaves act on what the rig measures, never on the simulated world's ground truth: no
//! source file of the behaviours names the simulation's truth, its controls or the raw zenoh
//! session (through which `sim/truth` could be queried), and the crate does not depend on
//! the simulator, nor enable the engine's `ground-truth` feature, outside its tests.

mod common;

use std::path::Path;

/// What a leaf must not name: the truth API on either side of the transport, the lock-step
/// controls that carry it, the simulator crate, and the raw session under the clients.
const FORBIDDEN: [&str; 8] = [
    ".truth(",
    "sim_truth",
    "state_truth",
    "SimLink",
    "PluginSimulation",
    "SimControl",
    "tendon_sim",
    ".session()",
];

#[test]
fn no_behaviour_names_the_simulated_worlds_truth() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let files = common::rust_sources(&src);
    assert!(
        files.len() > 10,
        "only {} files under {}",
        files.len(),
        src.display()
    );
    let found = common::lines_naming(&files, |line| {
        FORBIDDEN.into_iter().filter(|n| line.contains(n)).collect()
    });
    assert!(
        found.is_empty(),
        "behaviours that name ground truth:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_behaviours_depend_on_the_simulator_only_in_their_tests() {
    let manifest =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml")).unwrap();
    let mut section = "";
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            section = line;
        } else if line.starts_with("tendon-sim") {
            assert_eq!(
                section, "[dev-dependencies]",
                "tendon-sim is a dependency of the behaviours in {section}"
            );
        }
        // The engine's `ground-truth` feature makes the lock-step link (and its truth) public.
        if line.contains("ground-truth") {
            assert_eq!(
                section, "[dev-dependencies]",
                "the behaviours enable the engine's ground-truth feature in {section}"
            );
        }
    }
}

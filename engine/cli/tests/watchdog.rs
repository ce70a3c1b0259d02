//! The keep-alive contract holds for every shipped tree: a run that does its job never has
//! a device stopped by its watchdog (`transport/README.md`, "The keep-alive contract"). The
//! first-task picks are checked in `first_task.rs`.

mod common;

use std::path::PathBuf;

use common::{succeed, temp, tendon};

#[test]
fn no_shipped_tree_trips_a_watchdog() {
    for tree in [
        "trees/pretouch_grasp.ron",
        "trees/pretouch_grasp_fallback.ron",
        "trees/pretouch_grasp_new_object.ron",
        "trees/pretouch_open_loop.ron",
    ]
    .map(PathBuf::from)
    .into_iter()
    // The calibration run on part of its grid (the whole takes minutes).
    .chain([common::coarse_calibration_tree(
        "calibrate_coarse.ron",
        &temp("bh8_f3_coarse.ron"),
    )]) {
        let tree = tree.display().to_string();
        let tree = tree.as_str();
        let report = temp("report.json");
        succeed(tendon().args(["run", tree, "--report"]).arg(&report));
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(report["status"], "Success", "{tree}");
        let stops = report["watchdog_stops"].as_array().expect("watchdog_stops");
        assert!(stops.is_empty(), "{tree}: {stops:?}");
    }
}

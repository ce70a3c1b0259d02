//! The pre-touch grasp of 000 as users run it: `trees/pretouch_grasp.ron` on the simulated
//! WAM + BH8 rig (the sim plugin loaded by `dlopen`, stepped in lock-step), and the
//! experiments' plumbing, each a real `tendon` process.

use std::path::Path;

mod common;
use common::{repo, succeed, temp, tendon};

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// Runs a tree on the sim rig; the report.
fn run(tree: &str, seed: u64, extra: &[&str]) -> serde_json::Value {
    let report = temp(&format!("{}-{seed}.json", tree.replace('/', "_")));
    let out = tendon()
        .args(["run", tree, "--seed", &seed.to_string(), "--report"])
        .arg(&report)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        report.exists(),
        "no report: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    json(&report)
}

fn object<'a>(report: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    report["truth"]["objects"]
        .as_array()
        .and_then(|a| a.iter().find(|o| o["name"] == name))
        .unwrap_or_else(|| panic!("no `{name}` in the truth: {report}"))
}

/// Where an object of the truth stood before the trial, along world axis `axis`: where it
/// ended less how far the trial moved it.
fn placed(object: &serde_json::Value, axis: usize) -> f64 {
    object["pose"]["translation"][axis].as_f64().unwrap()
        - object["displacement"][axis].as_f64().unwrap()
}

/// Runs the grasping experiment on one object and one seed, its trials' reports in
/// `temp("{name}-work")`: the experiment's JSON and what it printed.
fn grasping(object: &str, seed: u64, name: &str, extra: &[&str]) -> (serde_json::Value, String) {
    let out_json = temp(&format!("{name}.json"));
    let out = succeed(
        tendon()
            .args(["experiment", "pretouch-grasping", "--object", object])
            .args(extra)
            .args(["--first-seed", &seed.to_string(), "--seeds", "1"])
            .arg("--work-dir")
            .arg(temp(&format!("{name}-work")))
            .arg("--json")
            .arg(&out_json),
    );
    (
        json(&out_json),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

/// The trial of `controller` in a one-seed [`grasping`] run.
fn trial<'a>(g: &'a serde_json::Value, controller: &str) -> &'a serde_json::Value {
    g["trials"]
        .as_array()
        .and_then(|ts| ts.iter().find(|t| t["controller"] == controller))
        .unwrap_or_else(|| panic!("no {controller} trial in {g}"))
}

#[test]
fn the_pretouch_grasp_lifts_the_box_on_several_seeds_without_pushing_it() {
    for seed in 1..=3 {
        let r = run("trees/pretouch_grasp.ron", seed, &[]);
        assert_eq!(r["status"], "Success", "seed {seed}: {}", r["failures"]);
        let boxed = object(&r, "blue_plastic_box");
        assert_eq!(boxed["lifted"], true, "seed {seed}: {boxed}");
        // The fingers arrived together: the box was not pushed across the table.
        let d = boxed["displacement"].as_array().unwrap();
        let pushed = (d[0].as_f64().unwrap().powi(2) + d[1].as_f64().unwrap().powi(2)).sqrt();
        assert!(pushed < 0.005, "seed {seed}: pushed {pushed} m");
        // EstimatePose wrote an estimate for the fingers that saw the box.
        let surfaces = r["blackboard"]["surfaces"].as_str().unwrap();
        assert!(
            surfaces.matches("Some(").count() >= 2,
            "seed {seed}: {surfaces}"
        );
        assert!(r["blackboard"]["observed_peak"].as_f64().unwrap() > 0.0);
        // 000 moves the lifted object to verify the grasp: the sim's shake keeps it in hand.
        let outcome = r["truth"]["outcomes"]["objects"]
            .as_array()
            .and_then(|a| a.iter().find(|o| o["name"] == "blue_plastic_box"))
            .unwrap();
        assert_eq!(outcome["shake_stable"], true, "seed {seed}: {outcome}");
    }
}

#[test]
fn a_halted_pretouch_close_leaves_the_hand_open() {
    // The close is cut short by a timeout, then the tree waits: the halt must have opened the
    // hand (its safe state), from well into the close.
    let tree = temp("halted.ron");
    std::fs::write(
        &tree,
        format!(
            r#"Tendon(
    main: "Halted",
    rig: "{rig}",
    rate_hz: 100.0,
    blackboard: {{
        "target": Pose(frame: "world", xyz: (0.55, 0.45, 0.885), rpy: (3.14159265, 0.0, 0.0)),
    }},
    trees: {{
        "Halted": Sequence([
            // The shipped tree's ready pose: a straight line from the upright home would
            // turn j5 past its range (the host's envelope refuses it).
            MoveArmJoints(name: "ready", arm: "arm", positions: [0.0, 0.2, 0.0, 2.1, -3.14, -0.8, 0.0], speed: 1.0),
            Approach(arm: "arm", target: "{{target}}", support_height: 0.75),
            ForceSuccess(Timeout(seconds: 2.0, Parallel(success_count: 1, [
                EstimatePose(hand: "hand", arm: "arm", calibration: "{cal}", reflectivity: 0.61, surfaces: "{{surfaces}}"),
                PreTouchClose(hand: "hand", arm: "arm", calibration: "{cal}", reflectivity: 0.61, surfaces: "{{surfaces}}", gap_rate: 0.001),
            ]))),
            Wait(seconds: 3.0),
        ]),
    }},
)"#,
            rig = repo().join("trees/rigs/sim_barrett_wam.ron").display(),
            cal = repo().join("trees/calibration/sim_bh8_proximity.ron").display()
        ),
    )
    .unwrap();
    let r = run(tree.to_str().unwrap(), 1, &[]);
    assert_eq!(r["status"], "Success", "{}", r["failures"]);
    let joints = &r["truth"]["finger_joints"][0][1];
    for (f, finger) in joints.as_array().unwrap().iter().enumerate() {
        let inner = finger[0].as_f64().unwrap();
        assert!(
            inner < 0.02,
            "finger {f} still closed at {inner} rad: {joints}"
        );
    }
}

#[test]
fn the_grasping_experiment_fails_cleanly_on_a_transparent_cup() {
    let (g, stdout) = grasping("transparent_cup", 1, "transparent", &[]);
    let reactive = trial(&g, "reactive");
    assert_eq!(reactive["success"], false, "{reactive}");
    let reason = reactive["failures"][0].as_str().unwrap();
    assert!(reason.contains("PreTouchClose"), "{reason}");
    assert!(reason.contains("no optical return"), "{reason}");
    // The measured reflectivity of a transparent cup is nothing.
    assert_eq!(g["reflectivity"][0][1].as_f64(), Some(0.0));
    // The table shows the three controllers.
    assert!(
        ["reactive ", "reactive+fallback", "open-loop"]
            .iter()
            .all(|c| stdout.contains(c)),
        "{stdout}"
    );
    // Measuring the cup's reflectivity on the rig first stops before any grasp, with the
    // reason: the measuring finger never sees it.
    // The work directory's files are named after the world and the placement noise.
    let work = temp("transparent-work");
    let tag = "household-000-xy0.02-yaw0.2";
    let aimed =
        json(&work.join(format!("{tag}-transparent_cup-1-reactive.json")))["blackboard"]["target"]
            ["xyz"]
            .clone();
    let target = format!(
        "target=Pose(frame: \"world\", xyz: ({}, {}, {}), rpy: (3.141592653589793, 0.0, 0.0))",
        aimed[0], aimed[1], aimed[2]
    );
    let world = work.join(format!("{tag}-transparent_cup-seeds1-1-world.ron"));
    let world = world.to_str().unwrap();
    let r = run(
        "trees/pretouch_grasp_new_object.ron",
        1,
        &["--world", world, "--set", &target],
    );
    assert_eq!(r["status"], "Failure", "{}", r["failures"]);
    assert_eq!(
        r["failures"][0]["node"], "MeasureReflectivity",
        "{}",
        r["failures"]
    );
    let reason = r["failures"][0]["reason"].as_str().unwrap();
    assert!(reason.contains("no optical return"), "{reason}");
    assert_eq!(object(&r, "transparent_cup")["lifted"], false);
}

#[test]
fn a_new_objects_reflectivity_measured_on_the_rig_matches_the_world_and_the_grasp_follows() {
    // The blue box has reflectivity 0.6 in household-000.
    for seed in [1, 2] {
        let r = run("trees/pretouch_grasp_new_object.ron", seed, &[]);
        assert_eq!(r["status"], "Success", "seed {seed}: {}", r["failures"]);
        let measured = r["blackboard"]["reflectivity"].as_f64().unwrap();
        // Measured on seeds 1–10 (2026-12-20): 0.606–0.651, mean 0.634, every one above
        // 0.6: the measurement reads about 5% high (an open finding, not tuned away). The
        // bound holds that spread; a measurement that failed (the default 1.0) is far out.
        assert!(
            (measured - 0.6).abs() < 0.06,
            "seed {seed}: measured {measured}"
        );
        let boxed = object(&r, "blue_plastic_box");
        assert_eq!(boxed["lifted"], true, "seed {seed}: {boxed}");
    }
}

#[test]
fn table1_prints_our_errors_beside_the_papers() {
    let out_json = temp("table1.json");
    let out = succeed(
        tendon()
            .args(["experiment", "pretouch-table1", "--seeds", "1", "--json"])
            .arg(&out_json),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("000 Table I"), "{stdout}");
    let t = json(&out_json);
    assert_eq!(t["trials"].as_array().unwrap().len(), 18);
    // No worse than the paper on any component (0.40 cm, 5.3°, 17.7°).
    let ours = t["mean_abs_error"].as_array().unwrap();
    let paper = t["paper_mean_abs_error"].as_array().unwrap();
    for c in 0..3 {
        assert!(
            ours[c].as_f64().unwrap() <= paper[c].as_f64().unwrap(),
            "component {c}: {} vs the paper's {}",
            ours[c],
            paper[c]
        );
    }
}

#[test]
fn table1_runs_on_the_objects_of_another_world() {
    // The evaluation world has none of Table I's objects: its own are the default, and
    // `--object` picks from them.
    let out_json = temp("table1-evaluation.json");
    let out = succeed(
        tendon()
            .args(["experiment", "pretouch-table1", "--seeds", "1"])
            .args(["--world", "trees/worlds/evaluation-000.ron"])
            .args(["--object", "coffee_can", "--json"])
            .arg(&out_json),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("coffee_can"), "by object: {stdout}");
    let t = json(&out_json);
    let trials = t["trials"].as_array().unwrap();
    assert_eq!(trials.len() + t["unscored"].as_array().unwrap().len(), 3);
    assert!(trials.iter().all(|r| r["object"] == "coffee_can"), "{t}");
    assert!(
        t["protocol"].as_str().unwrap().contains("evaluation-000"),
        "{}",
        t["protocol"]
    );
    let unknown = tendon()
        .args(["experiment", "pretouch-table1", "--seeds", "1"])
        .args(["--world", "trees/worlds/evaluation-000.ron"])
        .args(["--object", "yellow_box"])
        .output()
        .unwrap();
    assert!(!unknown.status.success());
    let stderr = String::from_utf8_lossy(&unknown.stderr);
    assert!(stderr.contains("has no object `yellow_box`"), "{stderr}");
}

#[test]
fn a_calibration_recorded_again_on_the_rig_agrees_with_the_shipped_recording() {
    use tendon_behaviors::pretouch::calibration::CalibrationSet;
    let root = repo();
    let recorded_path = temp("bh8_f3_coarse.ron");
    let tree = common::coarse_calibration_tree("calibrate_coarse.ron", &recorded_path);
    let r = run(tree.to_str().unwrap(), 7, &[]);
    assert_eq!(r["status"], "Success", "{}", r["failures"]);
    let recorded = CalibrationSet::load(&recorded_path).unwrap_or_else(|e| panic!("{e}"));
    let g = recorded.grid;
    assert_eq!(r["blackboard"]["recorded"].as_i64(), Some(g.len() as i64));
    assert_eq!((g.d.count, g.x_rot.count, g.z_rot.count), (11, 7, 7));
    // The shipped set was recorded by the same tree on the full grid (2 mm and 10° steps),
    // with the same hand (serial 1), on another run's noise: every node here is one of its
    // nodes, and the two recordings differ by that noise only.
    let shipped =
        CalibrationSet::load(&root.join("trees/calibration/sim_bh8_proximity.ron")).unwrap();
    let sg = shipped.grid;
    let offset = |a: &tendon_behaviors::pretouch::pose_grid::Axis,
                  b: &tendon_behaviors::pretouch::pose_grid::Axis| {
        // Same steps (else node j + o of the shipped grid is another angle), aligned starts.
        assert!((a.step() - b.step()).abs() < 1e-12, "{a:?} {b:?}");
        let o = ((a.min - b.min) / b.step()).round();
        assert!((b.min + o * b.step() - a.min).abs() < 1e-9);
        o as usize
    };
    let (oj, ok) = (offset(&g.x_rot, &sg.x_rot), offset(&g.z_rot, &sg.z_rot));
    assert!((g.d.step() - 2.0 * sg.d.step()).abs() < 1e-12);
    let (mut total, mut n, mut off) = (0.0, 0usize, 0usize);
    for j in 0..g.x_rot.count {
        for k in 0..g.z_rot.count {
            for i in 0..g.d.count {
                let (a, b) = (recorded.at(i, j, k), shipped.at(2 * i, j + oj, k + ok));
                for s in 0..3 {
                    let diff = (a[s] - b[s]).abs();
                    total += diff;
                    n += 1;
                    // Two averages of four noisy reads (read, shot and flicker noise).
                    if diff > f64::max(6.0, 0.08 * b[s]) {
                        off += 1;
                    }
                }
            }
        }
    }
    let mean = total / n as f64;
    assert!(mean < 3.0, "mean |recorded − shipped| = {mean} counts");
    assert!(
        off * 100 < n,
        "{off} of {n} readings off by more than 6 counts and 8%"
    );
}

#[test]
fn a_box_far_off_its_expected_pose_is_centred_on_and_grasped() {
    // Seed 2 of the grasping experiment puts the cardboard box 3.9 cm off the pose the tree
    // aims at, along the F3 side, beyond F3's view: F3 must wait sideways while the palm moves
    // over, and the hand end centred on the box.
    let (g, _) = grasping("cardboard_box", 2, "offset", &[]);
    let work = temp("offset-work");
    let reactive = trial(&g, "reactive");
    assert_eq!(reactive["success"], true, "{reactive}");
    assert_eq!(reactive["shake"], "stable", "{reactive}");
    let report = json(&work.join("household-000-xy0.02-yaw0.2-cardboard_box-2-reactive.json"));
    let stood = placed(object(&report, "cardboard_box"), 0);
    let aimed = report["blackboard"]["target"]["xyz"][0].as_f64().unwrap();
    let palm = report["blackboard"]["grasp_pose"]["xyz"][0]
        .as_f64()
        .unwrap();
    let offset = stood - aimed;
    assert!(offset.abs() > 0.03, "the box stood {offset} m off");
    // The close moved the palm most of the way over the box.
    assert!(
        (palm - stood).abs() < 0.25 * offset.abs(),
        "palm at x {palm}, box at {stood}, aimed at {aimed}"
    );
}

#[test]
fn a_dim_box_read_around_the_detection_floor_is_grasped_far_off_its_expected_pose() {
    // At 4 cm placement noise, seed 3 puts the black box (reflectivity 0.25) 4.9 cm and
    // 3.1 cm off the pose the tree aims at. F2 reads it around the detection floor and F1
    // meets it blind: that once ended the close as "no optical return" on the cycles F2 saw
    // nothing (a touch after any finger saw the object is an arrival now; the hysteresis on
    // the floor keeps F2 seeing), and later F1, touching on and off, closed on and turned the
    // box away (a touch now holds). Since the reflectivity is measured on the rig (0.245 for
    // this 0.25 box), F2 and F3 hovered at the floor at the 2 cm starting gap, and the gap
    // schedule, waiting for them, never moved on: the schedule now starts where the box is
    // seen.
    let (g, _) = grasping(
        "black_plastic_box",
        3,
        "dim-offset",
        &["--noise-xy", "0.04"],
    );
    let reactive = trial(&g, "reactive");
    assert_eq!(reactive["success"], true, "{reactive}");
    assert_eq!(reactive["shake"], "stable", "{reactive}");
    let failures = reactive["failures"].to_string();
    assert!(!failures.contains("no optical return"), "{failures}");
}

#[test]
fn a_seed_range_past_the_largest_seed_is_refused() {
    let out = tendon()
        .args(["experiment", "pretouch-grasping", "--object", "yellow_box"])
        .args(["--first-seed", &u64::MAX.to_string(), "--seeds", "2"])
        .arg("--work-dir")
        .arg(temp("seed-overflow-work"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--first-seed"), "{stderr}");
}

#[test]
fn a_box_read_around_the_detection_floor_is_closed_on_without_stalling() {
    // At 2 cm placement noise, seed 10 puts the blue box (reflectivity 0.6) where all three
    // fingers read it at 8–15 counts at the initial 2 cm gap, around the 12-count floor: each
    // flickered between seeing and blind, the gap schedule waited for every finger, and both
    // closes timed out. A finger that sees keeps seeing down to three quarters of the floor.
    let (g, _) = grasping("blue_plastic_box", 10, "floor-flicker", &[]);
    let reactive = trial(&g, "reactive");
    assert_eq!(reactive["success"], true, "{reactive}");
    assert_eq!(reactive["failures"], serde_json::json!([]), "{reactive}");
}

#[test]
fn a_box_far_off_along_the_f1_f2_line_is_grasped_without_pushing_it() {
    // At 4 cm placement noise, seed 8 puts the yellow box 7.1 cm off the pose the tree aims
    // at, along the line through F1 and F2: only F1 is over it. F2 holds sideways and pulls
    // the palm towards F1; F3, opposite, must hold too until the palm is over the box (closing
    // on, it met the box's corner and turned it away), and a finger that touches must stay
    // where it touched (its contact flag flickers, and closing on between flickers pushed the
    // box off). The scenario is the world file's box (reflectivity 1): the instance seed 8
    // draws under the default ±30% reflectivity spread (0.82) times both closes out.
    let (g, _) = grasping(
        "yellow_box",
        8,
        "f1-f2-offset",
        &["--noise-xy", "0.04", "--reflectivity-spread", "0"],
    );
    let reactive = trial(&g, "reactive");
    assert_eq!(reactive["success"], true, "{reactive}");
    assert_eq!(reactive["shake"], "stable", "{reactive}");
    // The first close found it: no retry.
    assert_eq!(reactive["failures"], serde_json::json!([]), "{reactive}");
    let report = json(
        &temp("f1-f2-offset-work")
            .join("household-000-refl0-xy0.04-yaw0.2-yellow_box-8-reactive.json"),
    );
    let boxed = object(&report, "yellow_box");
    let aimed = &report["blackboard"]["target"]["xyz"];
    let off = (
        placed(boxed, 0) - aimed[0].as_f64().unwrap(),
        placed(boxed, 1) - aimed[1].as_f64().unwrap(),
    );
    assert!(
        off.1.abs() > 0.06 && off.0.abs() < 0.01,
        "the box stood {off:?} m off"
    );
    // Lifted with the hand (0.1 m) and otherwise barely moved.
    let d = &boxed["displacement"];
    let pushed = d[0].as_f64().unwrap().hypot(d[1].as_f64().unwrap());
    assert!(pushed < 0.01, "pushed {pushed} m");
}

#[test]
fn a_close_on_nothing_fails_the_task_with_the_reason_instead_of_succeeding() {
    // The open-loop tree aimed at an empty patch of the table: the hand closes and lifts
    // nothing; `MoveHand` and `MoveTool` succeed, `HandHolds` does not.
    let r = run(
        "trees/pretouch_open_loop.ron",
        1,
        &[
            "--set",
            "target=Pose(frame: \"world\", xyz: (0.55, 0.0, 0.885), rpy: (3.14159265, 0.0, 0.0))",
        ],
    );
    assert_eq!(r["status"], "Failure", "{}", r["failures"]);
    assert_eq!(r["failures"][0]["node"], "holding", "{}", r["failures"]);
    let reason = r["failures"][0]["reason"].as_str().unwrap();
    assert!(reason.contains("holds nothing"), "{reason}");
}

#[test]
fn the_grasping_experiment_spread_over_processes_gives_the_trials_of_one_process() {
    // Two objects, one seed: in two child processes, then all in this one.
    let run = |workers: &str, name: &str| {
        let out_json = temp(&format!("{name}.json"));
        succeed(
            tendon()
                .args(["experiment", "pretouch-grasping"])
                .args(["--object", "yellow_box", "--object", "blue_plastic_box"])
                .args(["--first-seed", "1001", "--seeds", "1", "--workers", workers])
                .arg("--work-dir")
                .arg(temp(&format!("{name}-work")))
                .arg("--json")
                .arg(&out_json),
        );
        json(&out_json)
    };
    let split = run("2", "split");
    let single = run("1", "single");
    let trials = split["trials"].as_array().unwrap();
    assert_eq!(trials.len(), 6, "two objects × three controllers: {split}");
    assert_eq!(trials[0]["object"], "yellow_box", "in the order asked for");
    assert_eq!(split["trials"], single["trials"]);
    assert_eq!(split["totals"], single["totals"]);
    assert_eq!(split["reflectivity"], single["reflectivity"]);
}

#[test]
fn one_objects_seeds_split_over_processes_give_the_trials_of_one_process() {
    // One object, two seeds, a child per seed: each trial's instance of the object (its
    // reflectivity drawn ±30%) is measured on its own seed, in whichever process.
    let run = |extra: &[&str], name: &str| {
        let out_json = temp(&format!("{name}.json"));
        succeed(
            tendon()
                .args([
                    "experiment",
                    "pretouch-grasping",
                    "--object",
                    "cardboard_box",
                ])
                .args(["--first-seed", "1003", "--seeds", "2"])
                .args(extra)
                .arg("--work-dir")
                .arg(temp(&format!("{name}-work")))
                .arg("--json")
                .arg(&out_json),
        );
        json(&out_json)
    };
    let split = run(&["--workers", "2", "--seeds-per-child", "1"], "split-seeds");
    let single = run(&["--workers", "1"], "single-seeds");
    let trials = split["trials"].as_array().unwrap();
    assert_eq!(trials.len(), 6, "two seeds × three controllers: {split}");
    assert_eq!(trials[0]["seed"], 1003, "in seed order");
    assert_eq!(split["trials"], single["trials"]);
    assert_eq!(split["reflectivity"], single["reflectivity"]);
    assert_eq!(
        split["reflectivity"].as_array().unwrap().len(),
        1,
        "one object, one mean of its measurements: {}",
        split["reflectivity"]
    );
    let measured = |i: usize| trials[i]["reflectivity_measured"].as_f64().unwrap();
    assert!(measured(0) > 0.0 && measured(3) > 0.0, "{split}");
    assert!(
        (0..3).all(|i| measured(i) == measured(0)) && (3..6).all(|i| measured(i) == measured(3)),
        "one instance per seed, for every controller: {split}"
    );
    assert_ne!(measured(0), measured(3), "each seed draws its own instance");
    // The reactive tree is given its trial's measurement.
    let report = json(
        &temp("split-seeds-work")
            .join("household-000-xy0.02-yaw0.2-cardboard_box-1004-reactive.json"),
    );
    assert_eq!(
        report["blackboard"]["reflectivity"].as_f64(),
        Some(measured(3))
    );
}

#[test]
fn in_clutter_each_object_stands_with_its_neighbour_flush_against_it() {
    let (g, printed) = grasping("yellow_box", 1, "clutter", &["--clutter"]);
    assert_eq!(
        g["neighbours"],
        serde_json::json!([["yellow_box", "shiny_can"]]),
        "the world's next object"
    );
    assert!(printed.contains("shiny_can beside yellow_box"), "{printed}");
    for controller in ["reactive", "reactive+fallback", "open-loop"] {
        let t = trial(&g, controller);
        let report = json(&temp("clutter-work").join(format!(
            "household-000-clutter-xy0.02-yaw0.2-yellow_box-1-{controller}.json"
        )));
        let (boxed, can) = (object(&report, "yellow_box"), object(&report, "shiny_can"));
        // Flush where they were placed: the box's half width (0.05 m) and the can's radius
        // (0.033 m) apart, each within the ±5% size spread.
        let apart = ((placed(boxed, 0) - placed(can, 0)).powi(2)
            + (placed(boxed, 1) - placed(can, 1)).powi(2))
        .sqrt();
        assert!((0.077..0.089).contains(&apart), "{controller}: {apart}");
        assert!(placed(can, 1) > placed(boxed, 1), "on the +y side");
        let lifted_both = can["lifted"] == true;
        assert_eq!(t["neighbour_lifted"], lifted_both, "{t}");
        assert_eq!(
            t["success"],
            t["tree_status"] == "Success"
                && t["lifted"] == true
                && t["shake"] == "stable"
                && !lifted_both,
            "{t}"
        );
    }
}

#[test]
fn a_failed_close_opens_the_hand_before_the_retry_with_no_watchdog_stop() {
    // The cup returns no light: both closes fail. Each used to send the open once and end,
    // so the hand opened with nobody commanding it and the host's watchdog stopped it half
    // open (715 of 3010 experiment reports had such a stop); the close now keeps the open
    // commanded until the hand is open and still, and fails then.
    let (g, _) = grasping("transparent_cup", 2, "open-after-failure", &[]);
    let reactive = trial(&g, "reactive");
    let failures = reactive["failures"].as_array().unwrap();
    let closes = failures
        .iter()
        .filter(|f| f.as_str().unwrap().starts_with("PreTouchClose"))
        .count();
    assert_eq!(closes, 2, "both attempts closed and failed: {reactive}");
    let report = json(
        &temp("open-after-failure-work")
            .join("household-000-xy0.02-yaw0.2-transparent_cup-2-reactive.json"),
    );
    assert_eq!(
        report["watchdog_stops"],
        serde_json::json!([]),
        "{}",
        report["watchdog_stops"]
    );
}

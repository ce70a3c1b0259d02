//! World-level behaviour: files, determinism, F/T, agents, outcomes.

use std::path::PathBuf;

use nalgebra::Vector3;
use tendon_sim::objects::ObjectMotion;
use tendon_sim::outcomes::{ShakeTest, fall_caught, handover_completed, lift_and_shake};
use tendon_sim::trial::{TrialPlan, grasp_trial, run_for, run_until_still, top_down};
use tendon_sim::world::World;
use tendon_sim::world_file::{load_world, parse_world};

/// Palm height (world z) of the Robotiq grasp trials on ycb-varied-004's cans: 0.135 m over
/// the table top at 0.75 m.
const PALM_OVER_TABLE: f64 = 0.75 + 0.135;

fn worlds_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../trees/worlds")
}

fn load(name: &str, seed: u64) -> World {
    World::load(&worlds_dir().join(name), seed).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_bundled_world_file_parses_and_builds() {
    let mut n = 0;
    for entry in std::fs::read_dir(worlds_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ron") {
            let spec = load_world(&path).unwrap_or_else(|e| panic!("{e}"));
            World::new(spec, 0).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 8, "only {n} world files");
}

#[test]
fn everyday_objects_carry_the_published_sizes_and_stiffness() {
    // 002 Table 3: dimensions (mm) and side-1 stiffness (kN/m).
    let spec = load_world(&worlds_dir().join("ycb-everyday-002.ron")).unwrap();
    let get = |n: &str| {
        spec.objects
            .iter()
            .find(|o| o.name == n)
            .unwrap_or_else(|| panic!("{n} missing"))
    };
    use tendon_sim::objects::ShapeSpec::*;
    assert_eq!(
        get("coffee_can").shape,
        Cylinder {
            diameter: 0.102,
            height: 0.139
        }
    );
    assert_eq!(
        get("soup_can").shape,
        Cylinder {
            diameter: 0.066,
            height: 0.101
        }
    );
    assert_eq!(
        get("sugar_box").shape,
        Box {
            size: (0.038, 0.089, 0.175)
        }
    );
    assert_eq!(get("apple").shape, Sphere { diameter: 0.075 });
    assert_eq!(get("peach").shape, Sphere { diameter: 0.059 });
    assert_eq!(
        get("cracker_box").shape,
        Box {
            size: (0.06, 0.16, 0.23)
        }
    );
    assert_eq!(
        get("gelatin_box").shape,
        Box {
            size: (0.028, 0.085, 0.073)
        }
    );
    assert_eq!(get("coffee_can").stiffness, 67_200.0);
    assert_eq!(get("cracker_box").stiffness, 2_600.0);
    let sets = load_world(&worlds_dir().join("model-sets-002.ron")).unwrap();
    let ks: Vec<f64> = sets
        .objects
        .iter()
        .filter(|o| o.name.starts_with("set2_cylinder"))
        .map(|o| o.stiffness)
        .collect();
    assert_eq!(ks, vec![156.0, 346.0, 2182.0, 97286.0], "002 Table 2");
}

#[test]
fn a_bad_world_file_reports_line_and_column() {
    let text = "World(\n    name: \"x\",\n    table: (height: 0.75, size: (1.0, 1.0)),\n    objects: [ (name: \"a\", shape: Cone(r: 1.0), mass: 1.0) ],\n)";
    let e = parse_world(text, "bad.ron").unwrap_err();
    assert_eq!(e.line, 4, "{e}");
    assert!(e.col > 1 && e.to_string().starts_with("bad.ron:4:"), "{e}");
    // Semantic errors point at the offending object.
    let text = "World(\n    name: \"x\",\n    table: (height: 0.75, size: (1.0, 1.0)),\n    objects: [\n        (name: \"heavy\", shape: Sphere(diameter: 0.05), mass: -1.0),\n    ],\n)";
    let e = parse_world(text, "bad.ron").unwrap_err();
    assert_eq!(e.line, 5, "{e}");
    assert!(e.message.contains("mass"), "{e}");
    // Unknown robot in an agent.
    let text = "World(name: \"x\", table: (height: 0.75, size: (1.0, 1.0)), agents: [Push(robot: \"nobody\", start: 0.0, duration: 1.0, force: (1.0, 0.0, 0.0))])";
    assert!(
        parse_world(text, "bad.ron")
            .unwrap_err()
            .message
            .contains("nobody")
    );
}

#[test]
fn objects_that_overlap_or_stand_flush_against_nothing_are_errors_at_their_line() {
    let world = |second: &str| {
        format!(
            "World(\n    name: \"x\",\n    table: (height: 0.75, size: (1.0, 1.0)),\n    objects: [\n        \
             (name: \"box\", shape: Box(size: (0.1, 0.1, 0.1)), pose: (xyz: (0.5, 0.0, 0.0)), mass: 0.2),\n        \
             {second},\n    ],\n)"
        )
    };
    let e = parse_world(
        &world("(name: \"can\", shape: Cylinder(diameter: 0.06, height: 0.1), pose: (xyz: (0.5, 0.07, 0.0)), mass: 0.3)"),
        "clutter.ron",
    )
    .unwrap_err();
    assert_eq!(e.line, 6, "{e}");
    assert!(
        e.message.contains("\"box\" and \"can\" overlap by 10.0 mm"),
        "{e}"
    );
    let e = parse_world(
        &world("(name: \"can\", shape: Cylinder(diameter: 0.06, height: 0.1), pose: (xyz: (0.5, 0.2, 0.0)), mass: 0.3, flush_against: Some(\"shelf\"))"),
        "clutter.ron",
    )
    .unwrap_err();
    assert_eq!(e.line, 6, "{e}");
    assert!(
        e.message.contains("\"shelf\", which is not an object"),
        "{e}"
    );
    // Flush is fine, and stays so while the world runs.
    let text = world(
        "(name: \"can\", shape: Cylinder(diameter: 0.06, height: 0.1), pose: (xyz: (0.5, 0.07, 0.0)), mass: 0.3, flush_against: Some(\"box\"))",
    );
    let mut w = World::from_str(&text, "clutter.ron", 3).unwrap();
    for _ in 0..50 {
        w.step(0.01).unwrap();
    }
    let (b, c) = (&w.objects()[0], &w.objects()[1]);
    let gap = b
        .geometry
        .contact(&b.pose, &c.geometry, &c.pose, 1.0)
        .unwrap()
        .distance;
    assert!(
        (0.0..=tendon_sim::placement::FLUSH_GAP).contains(&gap),
        "{gap}"
    );
    assert!(
        (c.pose.translation.y - 0.08).abs() < 1e-4,
        "{}",
        c.pose.translation
    );
}

fn everyday_trial(seed: u64) -> (tendon_sim::trial::TrialOutcome, String) {
    let mut w = load("ycb-varied-004.ron", seed);
    let plan = TrialPlan::over(&w, "tomato_soup_can", PALM_OVER_TABLE).unwrap();
    let out = grasp_trial(&mut w, "arm", "hand", "tomato_soup_can", &plan).unwrap();
    let trace = format!(
        "{:?}{:?}{:?}",
        w.truth(),
        w.hand_state("hand").unwrap(),
        w.ft_reading("ft").unwrap()
    );
    (out, trace)
}

#[test]
fn a_repeated_run_with_one_seed_is_bit_identical() {
    let (a, ta) = everyday_trial(42);
    let (b, tb) = everyday_trial(42);
    assert_eq!(a, b);
    assert_eq!(ta, tb);
    let (_, tc) = everyday_trial(43);
    assert_ne!(ta, tc, "another seed gives other noise and placement");
}

#[test]
fn wrist_ft_feels_the_weight_of_the_lifted_object() {
    let mut w = load("ycb-varied-004.ron", 5);
    let name = "master_chef_can";
    let plan = TrialPlan::over(&w, name, PALM_OVER_TABLE).unwrap();
    // Reading with the hand open above the object: hand weight only.
    let above = top_down(
        plan.grasp_point + Vector3::new(0.0, 0.0, plan.lift_height),
        0.0,
    );
    w.command_palm_pose("arm", above, 0.25).unwrap();
    run_until_still(&mut w, "arm", 0.002, 10.0).unwrap();
    run_for(&mut w, 0.002, 0.2).unwrap();
    let before = w.ft_reading("ft").unwrap().force;
    let out = grasp_trial(&mut w, "arm", "hand", name, &plan).unwrap();
    assert!(out.lifted, "{out:?}");
    let after = w.ft_reading("ft").unwrap().force;
    let mass = w
        .objects()
        .iter()
        .find(|o| o.spec.name == name)
        .unwrap()
        .spec
        .mass;
    // Palm down: sensor z is world −z, the extra load reads +m g along z.
    let dz = after.z - before.z;
    assert!(
        (dz - mass * 9.81).abs() < 0.15,
        "ΔFz {dz:.3} vs m g {:.3}",
        mass * 9.81
    );
}

#[test]
fn lift_and_shake_keeps_a_firm_grasp() {
    let run = |closure: f64| {
        let mut w = load("ycb-varied-004.ron", 9);
        let name = "tomato_soup_can";
        let plan = TrialPlan {
            closure,
            ..TrialPlan::over(&w, name, PALM_OVER_TABLE).unwrap()
        };
        grasp_trial(&mut w, "arm", "hand", name, &plan).unwrap();
        lift_and_shake(&mut w, "arm", "hand", name, &ShakeTest::default()).unwrap()
    };
    let firm = run(1.0);
    assert!(firm.stable(), "{firm:?}");
    assert!(
        firm.peak_acceleration >= 9.81,
        "the shake reaches 1 g at the palm: {firm:?}"
    );
}

#[test]
fn lift_and_shake_reports_an_object_too_heavy_for_the_grip() {
    let mut spec = load_world(&worlds_dir().join("ycb-varied-004.ron")).unwrap();
    let name = "tomato_soup_can";
    let can = spec.objects.iter_mut().find(|o| o.name == name).unwrap();
    can.mass = 12.0; // far beyond μ Σ N of the Robotiq on a 66 mm can
    can.friction = 0.3;
    let mut w = World::new(spec, 9).unwrap();
    let plan = TrialPlan::over(&w, name, PALM_OVER_TABLE).unwrap();
    let out = grasp_trial(&mut w, "arm", "hand", name, &plan).unwrap();
    assert!(!out.lifted, "{out:?}");
    let r = lift_and_shake(&mut w, "arm", "hand", name, &ShakeTest::default()).unwrap();
    assert!(!r.stable(), "{r:?}");
}

/// An arm that comes to carry more than its rated payload protective-stops where it is,
/// refuses motion, and takes a reset only once the hand has let go: the UR5's 5 kg, less the
/// Robotiq's 2.3 kg, leaves 2.7 kg; a 3.2 kg can is too much, and at 2.5 kg the same grasp
/// lifts it.
#[test]
fn an_arm_carrying_more_than_its_payload_protective_stops_until_the_hand_lets_go() {
    let world = |mass: f64| {
        let mut spec = load_world(&worlds_dir().join("ycb-varied-004.ron")).unwrap();
        let can = spec
            .objects
            .iter_mut()
            .find(|o| o.name == "tomato_soup_can")
            .unwrap();
        can.mass = mass;
        can.friction = 1.0; // the grip holds it: only the payload stands in the way
        World::new(spec, 9).unwrap()
    };
    let plan = |w: &World| TrialPlan::over(w, "tomato_soup_can", PALM_OVER_TABLE).unwrap();
    let mut w = world(2.5);
    let p = plan(&w);
    let within = grasp_trial(&mut w, "arm", "hand", "tomato_soup_can", &p).unwrap();
    assert!(within.lifted, "{within:?}");
    assert_eq!(w.robots()[0].protective_stop(), None);
    assert!((w.carried_mass(0) - 4.8).abs() < 1e-9);

    let mut w = world(3.2);
    let p = plan(&w);
    let lift = grasp_trial(&mut w, "arm", "hand", "tomato_soup_can", &p).unwrap_err();
    let why = w.robots()[0].protective_stop().expect("a protective stop");
    assert!(
        why.contains("5.50 kg") && why.contains("rated payload of 5 kg"),
        "{why}"
    );
    assert!(
        lift.to_string()
            .contains("the arm takes no motion: protective stop"),
        "the lift is refused: {lift}"
    );
    assert!(!w.robots()[0].arm.is_moving());
    let t = w.truth();
    assert!(!t.object("tomato_soup_can").unwrap().lifted);
    let refused = w.reset_protective_stop("arm").unwrap_err();
    assert!(refused.contains("open the hand"), "{refused}");
    w.hand_mut("hand").unwrap().command_closure(0.0);
    run_for(&mut w, 0.002, 1.5).unwrap();
    assert!((w.carried_mass(0) - 2.3).abs() < 1e-9, "the hand let go");
    assert_eq!(w.reset_protective_stop("arm"), Ok(()));
    assert_eq!(w.robots()[0].protective_stop(), None);
    let back = top_down(p.grasp_point + Vector3::new(0.0, 0.0, 0.2), 0.0);
    w.command_palm_pose("arm", back, 0.25).unwrap();
}

fn holding_world(file: &str) -> World {
    let mut w = load(file, 1);
    let o = w.truth().object("tube").unwrap().pose.translation.vector;
    let plan = TrialPlan {
        grasp_point: Vector3::new(o.x, o.y, 0.75 + 0.20),
        lift_height: 0.25,
        ..Default::default()
    };
    let out = grasp_trial(&mut w, "arm", "hand", "tube", &plan).unwrap();
    assert!(out.lifted, "{file}: {out:?}");
    w
}

#[test]
fn receiver_takes_the_object_when_the_hand_opens() {
    let mut w = holding_world("handover-200g-003.ron");
    // The receiver's start time comes from the file; wait until it pulls, watch F_z unload.
    let t_start = w
        .spec
        .agents
        .iter()
        .find_map(|a| match a {
            tendon_sim::agents::AgentSpec::Receiver { start, .. } => Some(*start),
            _ => None,
        })
        .unwrap();
    assert!(
        w.time() < t_start - 0.1,
        "trial took too long: {}",
        w.time()
    );
    while w.time() < t_start - 0.1 {
        w.step(0.002).unwrap();
    }
    let before = w.ft_reading("ft").unwrap().force.z;
    while w.time() < t_start + 1.0 {
        w.step(0.002).unwrap();
    }
    let during = w.ft_reading("ft").unwrap().force.z;
    // The receiver pulls up (against the palm-down sensor's +z load) and carries weight.
    assert!(during < before - 1.0, "F_z {before:.2} → {during:.2}");
    assert!(
        !handover_completed(&w.truth(), "tube"),
        "not before the hand opens"
    );
    w.hand_mut("hand").unwrap().command_closure(0.0);
    run_for(&mut w, 0.002, 1.0).unwrap();
    let t = w.truth();
    assert!(handover_completed(&t, "tube"), "{:?}", t.object("tube"));
    assert!(!t.object("tube").unwrap().dropped);
}

#[test]
fn opening_without_a_receiver_drops_the_object() {
    let mut w = holding_world("push-003.ron");
    w.hand_mut("hand").unwrap().command_closure(0.0);
    run_for(&mut w, 0.002, 1.5).unwrap();
    let t = w.truth();
    let o = t.object("tube").unwrap();
    assert!(o.dropped && o.motion == ObjectMotion::Resting, "{o:?}");
    assert!(!handover_completed(&t, "tube"));
}

#[test]
fn a_push_on_the_arm_shows_in_the_wrist_ft() {
    let mut w = holding_world("push-003.ron");
    let (t0, f0) = w
        .spec
        .agents
        .iter()
        .find_map(|a| match a {
            tendon_sim::agents::AgentSpec::Push { start, force, .. } => Some((*start, *force)),
            _ => None,
        })
        .unwrap();
    let push = Vector3::new(f0.0, f0.1, f0.2).norm();
    assert!(w.time() < t0 - 0.1, "trial took too long: {}", w.time());
    while w.time() < t0 - 0.1 {
        w.step(0.002).unwrap();
    }
    let before = w.ft_reading("ft").unwrap().force;
    while w.time() < t0 + 0.2 {
        w.step(0.002).unwrap();
    }
    let during = w.ft_reading("ft").unwrap().force;
    // The wrist feels the push, whatever frame it is expressed in.
    assert!(
        ((during - before).norm() - push).abs() < 0.5,
        "{:?}",
        during - before
    );
    while w.time() < t0 + 0.6 {
        w.step(0.002).unwrap();
    }
    assert!(
        (w.ft_reading("ft").unwrap().force - before).norm() < 0.5,
        "push over"
    );
}

#[test]
fn a_dropped_object_falls_past_the_palm_and_the_mouse_sees_it() {
    let near = mouse_counts_during_drop(0.001);
    assert!(near > 100, "mouse saw {near} counts 1 mm away");
    let far = mouse_counts_during_drop(0.010);
    assert_eq!(far, 0, "nothing beyond the mouse's few-mm range");
}

/// Sideways palm beside the drop line of fall-003, `gap` from the tube's surface; returns the
/// mouse counts read at 100 Hz during the fall.
fn mouse_counts_during_drop(gap: f64) -> i64 {
    let mut w = load("fall-003.ron", 1);
    // Put the open palm, facing sideways (+y), beside the drop line.
    let tube_r = 0.0375;
    let palm = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(0.55, -tube_r - gap, 1.05),
        nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2),
    );
    w.command_palm_pose_via_joints("arm", palm, 0.5).unwrap();
    run_until_still(&mut w, "arm", 0.002, 10.0).unwrap();
    let reached = w.palm_pose("hand").unwrap();
    assert!(
        (reached.translation.vector - palm.translation.vector).norm() < 1e-3,
        "palm did not reach its pose: {:?} ({:?})",
        reached.translation,
        w.arm("arm").unwrap().fault()
    );
    let at = w
        .spec
        .agents
        .iter()
        .find_map(|a| match a {
            tendon_sim::agents::AgentSpec::Drop { at, .. } => Some(*at),
            _ => None,
        })
        .unwrap();
    assert!(
        w.time() < at,
        "arm must be in place before the drop at {at} s (t = {})",
        w.time()
    );
    w.mouse_read("mouse").unwrap();
    let mut total = 0i64;
    let mut reads = Vec::new();
    while w.time() < at + 1.5 {
        // 100 Hz reads (003), 2 ms steps.
        for _ in 0..5 {
            w.step(0.002).unwrap();
        }
        let (dx, dy) = w.mouse_read("mouse").unwrap();
        total += (dx.abs() + dy.abs()) as i64;
        reads.push((dx, dy));
    }
    let t = w.truth();
    let o = t.object("tube").unwrap();
    assert_eq!(o.motion, ObjectMotion::Resting, "landed on the table");
    assert!(!fall_caught(&t, "tube"), "nobody closed the hand");
    let _ = reads;
    total
}

/// Drop the tube between the open fingers (palm facing down, tube released at palm level)
/// and close the hand `delay` s after the release.
fn catch_after(delay: f64) -> tendon_sim::truth::Truth {
    let mut spec = load_world(&worlds_dir().join("fall-003.ron")).unwrap();
    let palm_p = Vector3::new(0.55, 0.0, 1.10);
    for a in &mut spec.agents {
        if let tendon_sim::agents::AgentSpec::Drop { pose, .. } = a {
            // Tube axis along the palm's y (across the fingers), centre 45 mm below the palm.
            pose.xyz = (palm_p.x, palm_p.y, palm_p.z - 0.045);
            pose.rpy = (std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        }
    }
    let at = spec
        .agents
        .iter()
        .find_map(|a| match a {
            tendon_sim::agents::AgentSpec::Drop { at, .. } => Some(*at),
            _ => None,
        })
        .unwrap();
    let mut w = World::new(spec, 1).unwrap();
    w.command_palm_pose("arm", top_down(palm_p, 0.0), 0.3)
        .unwrap();
    run_until_still(&mut w, "arm", 0.002, 10.0).unwrap();
    assert!(w.time() < at);
    while w.time() < at + delay {
        w.step(0.002).unwrap();
    }
    w.hand_mut("hand").unwrap().command_closure(1.0);
    run_for(&mut w, 0.002, 1.5).unwrap();
    w.truth()
}

#[test]
fn closing_on_a_falling_object_in_time_catches_it_and_late_does_not() {
    let early = catch_after(0.0);
    assert!(fall_caught(&early, "tube"), "{:?}", early.object("tube"));
    let late = catch_after(0.5);
    assert!(!fall_caught(&late, "tube"), "{:?}", late.object("tube"));
}

#[test]
fn placement_noise_is_seeded_and_of_the_configured_size() {
    let spec = load_world(&worlds_dir().join("ycb-everyday-002.ron")).unwrap();
    let nominal: Vec<(f64, f64)> = spec
        .objects
        .iter()
        .map(|o| (o.pose.xyz.0, o.pose.xyz.1))
        .collect();
    let sigma = spec.objects[0].placement_noise.xy;
    assert!(sigma > 0.0);
    let placed = |seed: u64| -> Vec<(f64, f64)> {
        World::new(spec.clone(), seed)
            .unwrap()
            .objects()
            .iter()
            .map(|o| (o.pose.translation.x, o.pose.translation.y))
            .collect()
    };
    assert_eq!(placed(3), placed(3));
    assert_ne!(placed(3), placed(4));
    let mut moved = 0;
    for seed in 0..20 {
        for (p, n) in placed(seed).iter().zip(&nominal) {
            let d = ((p.0 - n.0).powi(2) + (p.1 - n.1).powi(2)).sqrt();
            assert!(d < 6.0 * sigma, "seed {seed}: moved {d} m with σ = {sigma}");
            if d > 0.1 * sigma {
                moved += 1;
            }
        }
    }
    assert!(moved > 150, "noise rarely applied: {moved}");
}

/// The tomato soup can of ycb-varied-004 (seed 9) grasped and lifted 15 cm; `weaken` edits
/// its spec first.
fn lifted_can(weaken: impl FnOnce(&mut tendon_sim::objects::ObjectSpec)) -> World {
    let mut spec = load_world(&worlds_dir().join("ycb-varied-004.ron")).unwrap();
    let name = "tomato_soup_can";
    weaken(spec.objects.iter_mut().find(|o| o.name == name).unwrap());
    let mut w = World::new(spec, 9).unwrap();
    let plan = TrialPlan::over(&w, name, PALM_OVER_TABLE).unwrap();
    let out = grasp_trial(&mut w, "arm", "hand", name, &plan).unwrap();
    assert!(out.lifted, "{out:?}");
    w
}

#[test]
fn truth_outcomes_judge_a_firm_grasp_shake_stable() {
    let w = lifted_can(|_| {});
    let start = std::time::Instant::now();
    let t = w.truth();
    println!(
        "truth() with one lifted object: {:?} (state_truth: {:?})",
        start.elapsed(),
        {
            let s = std::time::Instant::now();
            let _ = w.state_truth();
            s.elapsed()
        }
    );
    let can = t.outcomes.object("tomato_soup_can").unwrap();
    assert_eq!(can.shake_stable, Some(true), "{can:?}");
    assert_eq!(can.shake_slipped, Some(false), "{can:?}");
    assert_eq!(can.shake_error, None);
    assert!(!can.handed_over && !can.fall_caught);
    // Objects not lifted get no shake verdict; one entry per object, in world-file order.
    assert_eq!(t.outcomes.objects.len(), t.objects.len());
    for (v, o) in t.outcomes.objects.iter().zip(&t.objects) {
        assert_eq!(v.name, o.name);
        if o.name != "tomato_soup_can" {
            assert_eq!((v.shake_stable, v.shake_slipped), (None, None), "{v:?}");
        }
    }
    assert_eq!(t.outcomes.shake_test, ShakeTest::default());
    // The per-step snapshot skips the shake.
    let s = w.state_truth();
    assert_eq!(
        s.outcomes.object("tomato_soup_can").unwrap().shake_stable,
        None
    );
    // Stable JSON field names.
    let json = serde_json::to_value(&t).unwrap();
    let o = &json["outcomes"]["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["name"] == "tomato_soup_can")
        .unwrap();
    assert_eq!(o["shake_stable"], serde_json::json!(true));
    for key in ["handed_over", "fall_caught", "shake_slipped", "shake_error"] {
        assert!(o.get(key).is_some(), "{key} missing: {o}");
    }
    assert_eq!(json["outcomes"]["shake_test"]["strokes"], 6);
    assert_eq!(json["outcomes"]["shake_test"]["acceleration"], 12.0);
}

#[test]
fn truth_outcomes_judge_a_weak_grasp_not_shake_stable() {
    // Lifted, but 2 kg at μ 0.3 does not survive the shake's inertial loads.
    let w = lifted_can(|can| {
        can.mass = 2.0;
        can.friction = 0.3;
    });
    let t = w.truth();
    let can = t.outcomes.object("tomato_soup_can").unwrap();
    assert_eq!(can.shake_stable, Some(false), "{can:?}");
    assert_eq!(can.shake_slipped, Some(true), "{can:?}");
    // The run itself still holds it: the shake ran on a clone.
    assert!(t.object("tomato_soup_can").unwrap().lifted);
}

#[test]
fn truth_outcomes_report_handover_and_fall_caught() {
    let mut w = holding_world("handover-200g-003.ron");
    // The receiver pulls from t = 12 s; the hand opens 1 s later.
    while w.time() < 13.0 {
        w.step(0.002).unwrap();
    }
    assert!(!w.truth().outcomes.object("tube").unwrap().handed_over);
    w.hand_mut("hand").unwrap().command_closure(0.0);
    run_for(&mut w, 0.002, 1.0).unwrap();
    let t = w.truth();
    let v = t.outcomes.object("tube").unwrap();
    assert_eq!(v.handed_over, handover_completed(&t, "tube"));
    assert!(v.handed_over, "{:?}", t.object("tube"));
    assert_eq!(v.shake_stable, None, "not in a hand any more");
    let early = catch_after(0.0);
    assert!(early.outcomes.object("tube").unwrap().fall_caught);
    let late = catch_after(0.5);
    assert!(!late.outcomes.object("tube").unwrap().fall_caught);
}

/// A run holding the can: truth calls (or none) every `every` steps during a 1 s hold with a
/// slow sideways move; returns the trace at the end.
fn held_run(truth_every: Option<usize>) -> String {
    let mut w = lifted_can(|_| {});
    let palm = w.palm_pose("hand").unwrap();
    let goal = nalgebra::Translation3::new(0.05, 0.0, 0.0) * palm;
    w.command_palm_pose("arm", goal, 0.1).unwrap();
    for n in 0..500 {
        w.step(0.002).unwrap();
        if let Some(k) = truth_every
            && n % k == 0
        {
            let a = w.truth();
            let b = w.truth();
            assert_eq!(a, b, "truth twice gives the same");
            assert_eq!(
                a.outcomes.object("tomato_soup_can").unwrap().shake_stable,
                Some(true)
            );
        }
    }
    format!(
        "{:?}{:?}{:?}",
        w.truth(),
        w.hand_state("hand").unwrap(),
        w.ft_reading("ft").unwrap()
    )
}

#[test]
fn reading_the_truth_mid_run_leaves_the_run_bit_identical() {
    assert_eq!(held_run(None), held_run(Some(125)));
}

/// The drop of fall-003 past the palm 1 mm away (as above) with mouse count noise `sigma`;
/// the per-read counts and the final F/T reading.
fn noisy_drop(sigma: f64, seed: u64) -> (Vec<(i32, i32)>, String) {
    let mut spec = load_world(&worlds_dir().join("fall-003.ron")).unwrap();
    spec.robots[0].mouse.as_mut().unwrap().noise_counts = sigma;
    let mut w = World::new(spec, seed).unwrap();
    let palm = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(0.55, -0.0375 - 0.001, 1.05),
        nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2),
    );
    w.command_palm_pose_via_joints("arm", palm, 0.5).unwrap();
    run_until_still(&mut w, "arm", 0.002, 10.0).unwrap();
    w.mouse_read("mouse").unwrap();
    let mut reads = Vec::new();
    while w.time() < 7.5 {
        for _ in 0..5 {
            w.step(0.002).unwrap();
        }
        reads.push(w.mouse_read("mouse").unwrap());
    }
    (reads, format!("{:?}", w.ft_reading("ft").unwrap()))
}

#[test]
fn mouse_count_noise_is_seeded_and_only_while_tracking() {
    let (exact, ft_exact) = noisy_drop(0.0, 1);
    let (a, ft_a) = noisy_drop(2.0, 1);
    let (b, ft_b) = noisy_drop(2.0, 1);
    assert_eq!((&a, &ft_a), (&b, &ft_b), "bit-identical for a seed");
    assert_ne!(a, exact, "noise changes the counts");
    assert_ne!(noisy_drop(2.0, 2).0, a, "another seed, other noise");
    // Reads with no surface motion in range (before the drop, after the tube is gone) stay
    // exact: noise only while it tracks.
    for (i, (n, e)) in a.iter().zip(&exact).enumerate() {
        if *e == (0, 0)
            && i + 1 < exact.len()
            && exact[i + 1] == (0, 0)
            && i > 0
            && exact[i - 1] == (0, 0)
        {
            assert_eq!(n, e, "read {i}: noise without tracking");
        }
    }
    // The noise draws shift the later F/T noise of the shared stream (documented).
    let _ = (ft_exact, ft_a);
}

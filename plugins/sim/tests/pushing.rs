//! Free objects on the table give way to a finger or the palm that presses on them hard
//! enough: they slide at the friction limit, tip over an edge and fall, stop against other
//! objects; a pinch from both sides is a grasp, not a push, unless one side presses harder
//! than the other, backdrivable, can hold back.

mod common;

use common::{PALM_Z, close_finger3, palm_to};

use std::f64::consts::FRAC_PI_2;

use nalgebra::Vector3;
use tendon_sim::objects::ObjectMotion;
use tendon_sim::trial::{run_for, run_until_still, top_down};
use tendon_sim::world::World;

/// A table, a WAM with a BH8, and `objects` (world-file syntax), no placement noise.
fn world(objects: &str) -> World {
    let text = format!(
        r#"World(name: "push", table: (height: 0.75, center: (0.65, 0.0), size: (1.0, 1.3), friction: 0.4),
      objects: [{objects}],
      robots: [(name: "arm", arm: Wam7, base: (xyz: (0.2, 0.0, 0.75)),
                joints: [0.0, 0.0, 0.0, 1.57, 0.0, 0.0, 0.0],
                hand: Some((name: "hand", model: Bh8)), ft: None, mouse: None)])"#
    );
    World::from_str(&text, "push.ron", 1).unwrap_or_else(|e| panic!("{e}"))
}

fn object(name: &str, shape: &str, x: f64, y: f64, mass: f64) -> String {
    format!(
        "(name: \"{name}\", shape: {shape}, pose: (xyz: ({x}, {y}, 0.0)), mass: {mass}, friction: 0.5)"
    )
}

fn finger3_stopped(w: &World) -> bool {
    w.hand("hand").unwrap().fingers[2].stopped_upto.is_some()
}

const BOX: &str = "Box(size: (0.08, 0.08, 0.06))";

#[test]
fn a_single_finger_pushes_a_light_box_off_centre_without_stopping() {
    // 100 g: the table resists with μ m g = √(0.5·0.4)·0.98 N ≈ 0.44 N, the BH8 finger
    // presses up to 15 N. The box sits 2 cm off the finger's line: it turns as it slides.
    let mut w = world(&object("box", BOX, 0.65, 0.02, 0.1));
    palm_to(&mut w, Vector3::new(0.65, 0.0, PALM_Z));
    assert!(
        !w.truth().object("box").unwrap().pushed,
        "untouched by the approach"
    );
    close_finger3(&mut w);
    let t = w.truth();
    let o = t.object("box").unwrap();
    assert!(o.pushed && !o.knocked_over, "{o:?}");
    assert!(
        o.displacement.x > 0.005,
        "pushed along the finger's closing direction: {o:?}"
    );
    assert!(
        o.displacement.z.abs() < 1e-6,
        "still on the table: {:?}",
        o.displacement
    );
    assert!(
        (o.pushed_distance() - o.displacement.xy().norm()).abs() < 1e-12
            && o.pushed_distance() > 0.005
    );
    // Pushed off-centre (at y = 0, 2 cm to the −y side of its centre): it turns
    // counter-clockwise seen from above, and its turning face steers it towards +y.
    let yaw = o.pose.rotation.euler_angles().2;
    assert!(yaw > 0.01, "yaw {yaw}");
    assert!(o.displacement.y > 0.0, "{:?}", o.displacement);
    assert!(!finger3_stopped(&w), "the push does not stop the finger");
    assert_eq!(o.motion, ObjectMotion::Resting);
}

#[test]
fn a_heavy_object_is_not_pushed_and_stops_the_finger() {
    // Same box, 5 kg: μ m g ≈ 21.9 N > the finger's 15 N.
    let mut w = world(&object("box", BOX, 0.65, 0.02, 5.0));
    palm_to(&mut w, Vector3::new(0.65, 0.0, PALM_Z));
    close_finger3(&mut w);
    let t = w.truth();
    let o = t.object("box").unwrap();
    assert!(!o.pushed && !o.knocked_over, "{o:?}");
    assert!(o.displacement.norm() < 1e-12, "{:?}", o.displacement);
    assert!(finger3_stopped(&w), "the finger stops on it");
    assert!(
        t.contacts.iter().any(|c| c.finger == "F3" && c.force > 1.0),
        "and presses on it: {:?}",
        t.contacts
    );
}

#[test]
fn a_2_kg_box_is_still_pushed_by_one_bh8_finger() {
    // μ m g ≈ 8.8 N < 15 N: the drive limit, not "heaviness", decides (cf. the 2 kg ski boot of
    // household-000, μ m g ≈ 9.6 N).
    let mut w = world(&object("box", BOX, 0.65, 0.02, 2.0));
    palm_to(&mut w, Vector3::new(0.65, 0.0, PALM_Z));
    close_finger3(&mut w);
    let o = w.truth().object("box").unwrap().clone();
    assert!(o.pushed && o.displacement.x > 0.005, "{o:?}");
    assert!(!finger3_stopped(&w));
}

/// Carry the open hand sideways (+y) through a 20 cm tall, 5 cm wide, 100 g cylinder with the
/// palm's lower face at `palm_z`; returns the cylinder's truth.
fn sweep_palm_through_tall_cylinder(palm_z: f64) -> tendon_sim::truth::ObjectTruth {
    let mut w = world(&object(
        "tall",
        "Cylinder(diameter: 0.05, height: 0.2)",
        0.65,
        0.0,
        0.1,
    ));
    palm_to(&mut w, Vector3::new(0.65, -0.15, palm_z));
    assert!(!w.truth().object("tall").unwrap().pushed);
    w.command_palm_pose("arm", top_down(Vector3::new(0.65, 0.05, palm_z), 0.0), 0.1)
        .unwrap();
    run_until_still(&mut w, "arm", 0.002, 10.0).unwrap();
    run_for(&mut w, 0.002, 0.2).unwrap();
    w.truth().object("tall").unwrap().clone()
}

#[test]
fn a_tall_light_cylinder_pushed_near_its_top_is_knocked_over() {
    // Contact 17–20 cm up: tipping needs m g · 2.5 cm / h ≈ 0.13 N, sliding 0.44 N.
    let o = sweep_palm_through_tall_cylinder(0.75 + 0.17);
    assert!(o.pushed && o.knocked_over, "{o:?}");
    // Lying on its side: its axis is horizontal, its centre 2.5 cm above the table.
    let axis = o.pose.rotation * Vector3::z();
    assert!(axis.z.abs() < 1e-6, "axis {axis:?}");
    assert!(
        (o.pose.translation.z - (0.75 + 0.025)).abs() < 1e-6,
        "{:?}",
        o.pose
    );
    assert!(
        o.displacement.y > 0.05,
        "fell along the push: {:?}",
        o.displacement
    );
    assert_eq!(o.motion, ObjectMotion::Resting);
}

#[test]
fn a_tall_light_cylinder_pushed_near_its_base_slides() {
    // Contact 0.5–4.5 cm up: tipping needs ≥ m g · 2.5 cm / 4.5 cm ≈ 0.54 N > sliding 0.44 N.
    let o = sweep_palm_through_tall_cylinder(0.755);
    assert!(o.pushed && !o.knocked_over, "{o:?}");
    let axis = o.pose.rotation * Vector3::z();
    assert!(axis.z > 1.0 - 1e-9, "still upright: {axis:?}");
    assert!(
        o.displacement.y > 0.05,
        "slid along the push: {:?}",
        o.displacement
    );
    assert!(o.displacement.z.abs() < 1e-9);
}

#[test]
fn a_symmetric_bh8_closure_grasps_without_pushing_the_object_away() {
    // Centred between the fingers: all three touch at nearly the same time.
    let mut w = world(&object("box", BOX, 0.65, 0.0, 0.1));
    palm_to(&mut w, Vector3::new(0.65, 0.0, PALM_Z));
    w.hand_mut("hand").unwrap().command_closure(1.0);
    run_for(&mut w, 0.002, 2.0).unwrap();
    let t = w.truth();
    let o = t.object("box").unwrap();
    assert!(matches!(o.motion, ObjectMotion::Held { .. }), "{o:?}");
    assert!(!o.knocked_over);
    assert!(o.pushed_distance() < 0.005, "{:?}", o.displacement);
    for f in ["F1", "F2", "F3"] {
        assert!(
            t.contacts.iter().any(|c| c.finger == f && c.force > 1.0),
            "{f} presses: {:?}",
            t.contacts
        );
    }
    // And it lifts.
    w.command_palm_pose(
        "arm",
        top_down(Vector3::new(0.65, 0.0, PALM_Z + 0.1), 0.0),
        0.1,
    )
    .unwrap();
    run_until_still(&mut w, "arm", 0.002, 10.0).unwrap();
    assert!(w.truth().object("box").unwrap().lifted);
}

#[test]
fn a_pushed_object_stops_against_another_object() {
    // The light box is pushed towards a second box 1 cm beyond it; it stops there, the second
    // box does not move, and the finger stops on the first.
    let objects = format!(
        "{}, {}",
        object("box", BOX, 0.65, 0.0, 0.1),
        object(
            "wall",
            "Box(size: (0.04, 0.2, 0.06))",
            0.65 + 0.04 + 0.01 + 0.02,
            0.0,
            0.1
        )
    );
    let mut w = world(&objects);
    palm_to(&mut w, Vector3::new(0.65, 0.0, PALM_Z));
    close_finger3(&mut w);
    let t = w.truth();
    let (o, wall) = (t.object("box").unwrap(), t.object("wall").unwrap());
    assert!(o.pushed, "{o:?}");
    assert!(
        o.displacement.x > 0.008,
        "it reached the wall: {:?}",
        o.displacement
    );
    // Its far face (x + 4 cm) is at the wall's near face (0.70) within the blocking depth.
    let far = o.pose.translation.x + 0.04 * o.pose.rotation.euler_angles().2.cos();
    assert!(far < 0.70 + 2e-4, "box face at {far}, wall at 0.70");
    assert!(!wall.pushed && wall.displacement.norm() < 1e-12, "{wall:?}");
    assert!(finger3_stopped(&w), "the blocked box stops the finger");
}

#[test]
fn a_slow_finger_pushes_as_far_as_a_fast_one() {
    // Quasi-static: the push depends on where the finger goes, not how fast.
    let run = |scale: f64| {
        let mut w = world(&object("box", BOX, 0.65, 0.02, 0.1));
        palm_to(&mut w, Vector3::new(0.65, 0.0, PALM_Z));
        w.hand_mut("hand").unwrap().set_speed_scale(scale);
        w.hand_mut("hand")
            .unwrap()
            .command_actuators(&[0.0, 0.0, 3.0]);
        run_for(&mut w, 0.002, 2.5 / scale).unwrap();
        w.truth().object("box").unwrap().displacement
    };
    let (fast, slow) = (run(1.0), run(0.25));
    assert!(fast.x > 0.005, "{fast:?}");
    assert!((fast - slow).norm() < 1e-3, "fast {fast:?} slow {slow:?}");
}

/// How far `o` leans towards +x: the x component of its vertical axis.
fn lean_x(w: &World, name: &str) -> f64 {
    (w.truth().object(name).unwrap().pose.rotation * Vector3::z()).x
}

/// A tall light box at the palm, tipped towards +x by F3 alone, which then holds where it
/// is: the box leans on it. Returns the world and the lean.
fn tipped_by_f3(size: &str) -> (World, f64) {
    let mut w = world(&object(
        "tall",
        &format!("Box(size: {size})"),
        0.65,
        0.0,
        0.1,
    ));
    palm_to(&mut w, Vector3::new(0.65, 0.0, 1.0));
    w.hand_mut("hand")
        .unwrap()
        .command_actuators(&[0.0, 0.0, 3.0]);
    let deadline = w.time() + 5.0;
    while lean_x(&w, "tall") < 0.05 && w.time() < deadline {
        w.step(0.002).unwrap();
    }
    let f3 = w.hand("hand").unwrap().fingers[2].actuator;
    w.hand_mut("hand")
        .unwrap()
        .command_actuators(&[0.0, 0.0, f3]);
    run_for(&mut w, 0.002, 0.1).unwrap();
    let lean = lean_x(&w, "tall");
    assert!(lean >= 0.05, "F3 tipped it: lean {lean}");
    (w, lean)
}

#[test]
fn a_box_released_tipped_falls_flat_and_the_fingers_that_held_it_close_on() {
    // F3 tips a 4 cm thin, 20 cm tall, 100 g box near its top (tipping needs
    // m g · 2 cm / h ≈ 0.1 N, sliding 0.44 N); F1 and F2 close on its far side, and the
    // pinch holds it tipped. Then F3 opens.
    let (mut w, _) = tipped_by_f3("(0.04, 0.08, 0.2)");
    let f3 = w.hand("hand").unwrap().fingers[2].actuator;
    w.hand_mut("hand")
        .unwrap()
        .command_actuators(&[3.0, 3.0, f3]);
    let deadline = w.time() + 5.0;
    while !matches!(
        w.truth().object("tall").unwrap().motion,
        ObjectMotion::Held { .. }
    ) && w.time() < deadline
    {
        w.step(0.002).unwrap();
    }
    assert!(lean_x(&w, "tall") > 0.04, "held as it leans");
    w.hand_mut("hand")
        .unwrap()
        .command_actuators(&[3.0, 3.0, 0.0]);
    let deadline = w.time() + 2.0;
    while w.truth().object("tall").unwrap().motion != ObjectMotion::Resting && w.time() < deadline {
        w.step(0.002).unwrap();
    }
    // Released, it stands on its base again, not balanced on an edge.
    let o = w.truth().object("tall").unwrap().clone();
    assert_eq!(o.motion, ObjectMotion::Resting, "{o:?}");
    assert!(lean_x(&w, "tall").abs() < 1e-9, "{:?}", o.pose);
    assert!(
        (o.pose.translation.z - (0.75 + 0.1)).abs() < 1e-6,
        "on its base: {:?}",
        o.pose
    );
    // F1 and F2, stopped on it while it leant, are free again and close on to its side.
    let before = w.hand("hand").unwrap().fingers[0].actuator;
    run_for(&mut w, 0.002, 0.5).unwrap();
    let after = w.hand("hand").unwrap().fingers[0].actuator;
    assert!(after > before + 0.01, "F1 stuck at {before} (now {after})");
    assert!(!o.knocked_over, "standing when released: {o:?}");
    // It reaches the box: it touches it, or (unopposed now, on a 100 g box 20 cm tall) has
    // pushed it over.
    let t = w.truth();
    assert!(
        t.contacts.iter().any(|c| c.finger == "F1") || t.object("tall").unwrap().knocked_over,
        "F1 closed on to the box"
    );
}

#[test]
fn a_push_across_a_tipping_box_does_not_tip_it_further() {
    // The hand spread to 90°: F1 closes along y, across the edge the box tips about. A 6 × 4
    // cm box: F3 tips it towards +x, and F1 meets its +y side.
    let mut w = world(&object(
        "tall",
        "Box(size: (0.06, 0.04, 0.2))",
        0.65,
        0.0,
        0.1,
    ));
    palm_to(&mut w, Vector3::new(0.65, 0.0, 1.0));
    w.hand_mut("hand").unwrap().command_spread(FRAC_PI_2);
    run_for(&mut w, 0.002, 1.5).unwrap();
    w.hand_mut("hand")
        .unwrap()
        .command_actuators(&[0.0, 0.0, 3.0]);
    let deadline = w.time() + 5.0;
    while lean_x(&w, "tall") < 0.03 && w.time() < deadline {
        w.step(0.002).unwrap();
    }
    let f3 = w.hand("hand").unwrap().fingers[2].actuator;
    w.hand_mut("hand")
        .unwrap()
        .command_actuators(&[3.0, 0.0, f3]);
    let tipped = lean_x(&w, "tall");
    assert!(tipped >= 0.03, "F3 tipped it: lean {tipped}");
    let mut most = tipped;
    let mut touched = false;
    for _ in 0..1500 {
        w.step(0.002).unwrap();
        most = most.max(lean_x(&w, "tall"));
        touched |= w.truth().contacts.iter().any(|c| c.finger == "F1");
    }
    assert!(touched, "F1 reached the box");
    let o = w.truth().object("tall").unwrap().clone();
    assert!(
        most <= tipped + 1e-3 && !o.knocked_over,
        "a push along y tipped it further about its x edge: lean {most} after {tipped}, {o:?}"
    );
}

/// A ReFlex SF (backdrivable fingers) over a light box 1 cm off centre towards fingers 1 and
/// 2, so that they touch it before finger 3 does from the other side, all closing with the
/// given force limits; returns how far the box moved and how deep the deepest finger
/// contact presses into it.
fn reflex_close_with_limits(limits: [f64; 3]) -> (Vector3<f64>, f64) {
    let text = format!(
        r#"World(name: "push", table: (height: 0.75, center: (0.65, 0.0), size: (1.0, 1.3), friction: 0.4),
      objects: [{}],
      robots: [(name: "arm", arm: Wam7, base: (xyz: (0.2, 0.0, 0.75)),
                joints: [0.0, 0.0, 0.0, 1.57, 0.0, 0.0, 0.0],
                hand: Some((name: "hand", model: ReflexSf)), ft: None, mouse: None)])"#,
        object("box", "Box(size: (0.05, 0.05, 0.06))", 0.66, 0.0, 0.1)
    );
    let mut w = World::from_str(&text, "push.ron", 1).unwrap_or_else(|e| panic!("{e}"));
    // The proximal links meet the box's sides from 9 cm above the table.
    palm_to(&mut w, Vector3::new(0.65, 0.0, 0.90));
    let hand = w.hand_mut("hand").unwrap();
    hand.set_force_limits(&limits);
    hand.command_closure(1.0);
    run_for(&mut w, 0.002, 3.0).unwrap();
    let deepest = w
        .hand_mut("hand")
        .unwrap()
        .contacts
        .iter()
        .map(|c| -c.distance)
        .fold(0.0, f64::max);
    (w.truth().object("box").unwrap().displacement, deepest)
}

#[test]
fn a_finger_pressing_harder_than_the_backdrivable_ones_across_pushes_the_object_into_them() {
    // 100 g: the table holds it with ≈ 0.44 N, more than a 0.3 N finger can push. Fingers 1
    // and 2 touch first and stop on it; finger 3, as weak, stops on it from the other side.
    let (weak, _) = reflex_close_with_limits([0.3, 0.3, 0.3]);
    assert!(weak.norm() < 1e-9, "no finger could push it: {weak:?}");
    // Finger 3 at 12 N against fingers 1 and 2 holding back with 0.3 N each, not a pinch
    // that blocks it (as it was while any touch from the far side vetoed a push).
    let (stronger, deepest) = reflex_close_with_limits([0.3, 0.3, 12.0]);
    assert!(
        stronger.x > 0.005,
        "pushed towards fingers 1 and 2: {stronger:?}"
    );
    // Fingers 1 and 2 gave way to it (backdriven): the box is not pushed into their links.
    assert!(
        deepest < 1e-4,
        "a finger link {:.2} mm inside the pushed box",
        deepest * 1e3
    );
}

use tendon_sim::trial::{TrialPlan, grasp_trial};
use tendon_sim::world::World;

fn world(hand: &str, object: &str) -> World {
    let text = format!(
        r#"World(
        name: "t",
        table: (height: 0.75, center: (0.5, 0.0), size: (1.0, 1.0)),
        objects: [ {object} ],
        robots: [ (name: "arm", arm: Ur5, base: (xyz: (0.0, 0.0, 0.75), rpy: (0.0, 0.0, 3.14159265358979)),
                   joints: [0.0, -1.57, 1.57, -1.57, -1.57, 0.0],
                   hand: Some((name: "hand", model: {hand})), ft: Some((name: "ft")), mouse: None) ],
    )"#
    );
    World::from_str(&text, "inline", 1).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn robotiq_lifts_a_soup_can() {
    let mut w = world(
        "Robotiq3f(pads: RobotiqPads)",
        r#"(name: "can", shape: Cylinder(diameter: 0.066, height: 0.101), pose: (xyz: (0.5, 0.0, 0.0)), mass: 0.35)"#,
    );
    let plan = TrialPlan {
        grasp_point: nalgebra::Vector3::new(0.5, 0.0, 0.75 + 0.135),
        ..Default::default()
    };
    let out = grasp_trial(&mut w, "arm", "hand", "can", &plan).unwrap();
    assert!(out.lifted);
}

/// Pinch a 30 cm bar with the two-finger hand `offset` m from its centre of mass, lift it,
/// and return how far it turned in the hand [rad].
fn pinch_bar_turn(offset: f64) -> f64 {
    let bar = r#"(name: "bar", shape: Box(size: (0.04, 0.3, 0.04)), pose: (xyz: (0.5, 0.0, 0.0)), mass: 0.3, friction: 0.6)"#;
    let mut w = world("T42", bar);
    let start = w.truth().object("bar").unwrap().pose;
    let plan = TrialPlan {
        grasp_point: nalgebra::Vector3::new(0.5, offset, 0.75 + 0.125),
        close_time: 3.5,
        ..Default::default()
    };
    let out = grasp_trial(&mut w, "arm", "hand", "bar", &plan).unwrap();
    assert!(
        out.height > 0.05,
        "bar not lifted at offset {offset}: {out:?}"
    );
    let end = w.truth().object("bar").unwrap().pose;
    start.rotation.angle_to(&end.rotation)
}

#[test]
fn an_off_centre_pinch_lets_the_object_turn_in_the_hand() {
    let centred = pinch_bar_turn(0.0);
    assert!(centred < 0.05, "centred pinch turned {centred} rad");
    let off = pinch_bar_turn(0.1);
    eprintln!("turned: centred {centred:.4} rad, off-centre {off:.4} rad");
    assert!(off > 0.3, "off-centre pinch turned only {off} rad");
}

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
    // Lifted, though an off-centre bar may hang below the pinch once it has turned.
    assert!(out.lifted, "bar not lifted at offset {offset}: {out:?}");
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

#[test]
fn wam_and_bh8_lift_a_household_box_of_000() {
    let path = format!(
        "{}/../../trees/worlds/household-000.ron",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut w = World::load(std::path::Path::new(&path), 2).unwrap_or_else(|e| panic!("{e}"));
    let name = "yellow_box";
    let o = w.truth().object(name).unwrap().pose.translation.vector;
    let top = 0.75 + 0.12;
    // Fingers pre-closed towards the approach direction so their sweep clears the neighbours.
    let plan = TrialPlan {
        grasp_point: nalgebra::Vector3::new(o.x, o.y, top + 0.02),
        preshape: 0.3,
        ..Default::default()
    };
    let out = grasp_trial(&mut w, "arm", "hand", name, &plan).unwrap_or_else(|e| panic!("{e}"));
    let t = w.truth();
    assert!(
        out.lifted,
        "{out:?} {:?} {:?} palm {:?}",
        t.finger_joints,
        t.contacts
            .iter()
            .map(|c| (&c.finger, c.link, c.obstacle, c.point))
            .collect::<Vec<_>>(),
        w.palm_pose("hand").unwrap().translation
    );
    // All three fingers carry it.
    for f in ["F1", "F2", "F3"] {
        assert!(
            t.contacts.iter().any(|c| c.finger == f && c.force > 0.0),
            "{f} not pressing"
        );
    }
}

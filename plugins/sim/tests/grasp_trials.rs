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

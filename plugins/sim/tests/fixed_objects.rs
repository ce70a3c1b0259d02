//! Fixed objects (`fixed: true`): they stay exactly where the world file puts them, stop the
//! fingers like the table does, and are seen by the proximity sensors like any object.

mod common;

use common::{PALM_Z, close_finger3, palm_to};

use nalgebra::{Point3, Vector3};
use rand::SeedableRng;
use tendon_sim::hands::{self, Obstacle, ObstacleId};
use tendon_sim::objects::ObjectMotion;
use tendon_sim::sensors::proximity;
use tendon_sim::trial::run_for;
use tendon_sim::world::{TABLE_STIFFNESS, World};

/// A table, a WAM with a noise-free BH8, and `objects` (world-file syntax).
fn world(objects: &str) -> World {
    let text = format!(
        r#"World(name: "fixed", table: (height: 0.75, center: (0.65, 0.0), size: (1.0, 1.3), friction: 0.4),
      objects: [{objects}],
      robots: [(name: "arm", arm: Wam7, base: (xyz: (0.2, 0.0, 0.75)),
                joints: [0.0, 0.0, 0.0, 1.57, 0.0, 0.0, 0.0],
                hand: Some((name: "hand", model: Bh8, proximity_noise: 0.0)), ft: None, mouse: None)])"#
    );
    World::from_str(&text, "fixed.ron", 1).unwrap_or_else(|e| panic!("{e}"))
}

/// The 8 × 8 × 0.5 cm card standing on edge (its thin side along x).
fn card(x: f64, y: f64, z: f64, fixed: bool, on_table: bool) -> String {
    card_pitched(x, y, z, 1.5708, fixed, on_table)
}

/// The card turned by `pitch` about y (its face normal `(sin pitch, 0, cos pitch)`).
fn card_pitched(x: f64, y: f64, z: f64, pitch: f64, fixed: bool, on_table: bool) -> String {
    format!(
        "(name: \"card\", shape: Box(size: (0.08, 0.08, 0.005)), \
         pose: (xyz: ({x}, {y}, {z}), rpy: (0.0, {pitch}, 0.0)), fixed: {fixed}, \
         on_table: {on_table}, mass: 0.05, reflectivity: 1.0)"
    )
}

#[test]
fn a_fixed_card_in_the_air_does_not_fall() {
    let mut fixed = world(&card(0.7, 0.0, 0.95, true, false));
    let mut free = world(&card(0.7, 0.0, 0.95, false, false));
    let start = fixed.objects()[0].pose;
    run_for(&mut fixed, 0.002, 2.0).unwrap();
    run_for(&mut free, 0.002, 2.0).unwrap();
    let t = fixed.truth();
    let o = t.object("card").unwrap();
    assert_eq!(o.pose, start, "bit-identical pose after 1000 steps");
    assert_eq!(o.motion, ObjectMotion::Fixed);
    assert_eq!(o.velocity, Vector3::zeros());
    assert!(
        !o.lifted && !o.ever_lifted && !o.dropped && !o.pushed,
        "{o:?}"
    );
    assert_eq!(o.displacement, Vector3::zeros());
    // The same card, not fixed, falls to the table.
    let f = free.truth().object("card").unwrap().clone();
    assert_eq!(f.motion, ObjectMotion::Resting);
    assert!(f.pose.translation.z < 0.8, "{:?}", f.pose);
}

#[test]
fn fixed_on_table_means_fixed_where_it_rests_even_with_a_gap() {
    // z is the gap above the table top, as for a resting object; it does not fall.
    let mut w = world(&card(0.7, 0.3, 0.01, true, true));
    let start = w.objects()[0].pose;
    // Lowest point (half the 8 cm height below the centre) 1 cm above the table.
    assert!(
        (start.translation.z - (0.75 + 0.01 + 0.04)).abs() < 1e-6,
        "{start:?}"
    );
    run_for(&mut w, 0.002, 0.5).unwrap();
    assert_eq!(w.objects()[0].pose, start);
    assert_eq!(w.objects()[0].motion, ObjectMotion::Fixed);
}

#[test]
fn world_files_without_fixed_default_to_free_and_agents_cannot_move_fixed_objects() {
    let w = world(&card(0.7, 0.0, 0.0, false, true));
    assert!(!w.objects()[0].spec.fixed);
    assert_eq!(w.objects()[0].motion, ObjectMotion::Resting);
    let text = |agent: &str| {
        format!(
            r#"World(name: "f", table: (height: 0.75, size: (1.0, 1.0)),
              objects: [{}], agents: [{agent}])"#,
            card(0.5, 0.0, 0.95, true, false)
        )
    };
    for agent in [
        r#"Drop(object: "card", at: 0.1, pose: (xyz: (0.5, 0.0, 1.0)))"#,
        r#"Receiver(object: "card", start: 0.0, direction: (0.0, 0.0, 1.0), profile: [(0.0, 1.0)], weight_share: 0.5)"#,
    ] {
        let e = World::from_str(&text(agent), "f.ron", 1).unwrap_err();
        assert!(e.to_string().contains("is fixed"), "{e}");
    }
}

#[test]
fn a_bh8_finger_stops_on_a_fixed_card_that_it_would_push_over_if_free() {
    // The same card standing on the table, free or fixed where it rests.
    let run = |fixed: bool| {
        let mut w = world(&card(0.65, 0.02, 0.0, fixed, true));
        palm_to(&mut w, Vector3::new(0.65, 0.0, PALM_Z));
        let before = w.objects()[0].pose;
        close_finger3(&mut w);
        (w, before)
    };
    let (free, free_before) = run(false);
    let o = free.truth().object("card").unwrap().clone();
    assert!(
        o.pushed && o.pose != free_before,
        "the free card is pushed: {o:?}"
    );
    assert!(free.hand("hand").unwrap().fingers[2].stopped_upto.is_none());

    let (fixed, fixed_before) = run(true);
    let t = fixed.truth();
    let o = t.object("card").unwrap();
    assert_eq!(o.pose, fixed_before, "the fixed card does not move");
    assert!(
        !o.pushed && !o.knocked_over && o.motion == ObjectMotion::Fixed,
        "{o:?}"
    );
    let f3 = &fixed.hand("hand").unwrap().fingers[2];
    assert!(f3.stopped_upto.is_some(), "F3 stops on contact");
    assert!(
        f3.actuator < 3.0 - 1e-6,
        "and stalls short of its target: {}",
        f3.actuator
    );
    assert!(
        t.contacts
            .iter()
            .any(|c| c.finger == "F3" && c.obstacle == ObstacleId::Object(0) && c.force > 1.0),
        "pressing on the card: {:?}",
        t.contacts
    );
}

/// Sensor origin and axis of F3's first fingertip proximity sensor, world frame.
fn f3_sensor(w: &World) -> (Point3<f64>, Vector3<f64>) {
    let hand = w.hand("hand").unwrap();
    let s = hand.model.fingers[2].proximity[0];
    let frames = hand.link_poses(&w.palm_pose("hand").unwrap(), 2);
    let fr = frames[s.link.min(frames.len() - 1)];
    (
        fr * Point3::from(s.position),
        (fr.rotation * s.direction).normalize(),
    )
}

#[test]
fn a_fingertip_proximity_sensor_sees_the_fixed_card_as_the_sensor_model_says() {
    // Palm high enough that the table is out of the sensors' range.
    let palm = Vector3::new(0.65, 0.0, 1.05);
    let mut empty = world("");
    palm_to(&mut empty, palm);
    run_for(&mut empty, 0.002, 0.01).unwrap();
    let (origin, axis) = f3_sensor(&empty);
    assert_eq!(
        empty.hand_state("hand").unwrap().proximity[2][0],
        0,
        "nothing in view without the card"
    );
    // The card 2 cm in front of the sensor, facing it (its normal along the sensor axis,
    // which points down and inwards, towards +x).
    let c = origin + axis * 0.02;
    let pitch = axis.x.atan2(axis.z);
    let mut w = world(&card_pitched(c.x, c.y, c.z, pitch, true, false));
    palm_to(&mut w, palm);
    run_for(&mut w, 0.002, 0.01).unwrap();
    let (o2, a2) = f3_sensor(&w);
    assert_eq!((o2, a2), (origin, axis), "same deterministic approach");
    let card = &w.objects()[0];
    let (table_geom, table_pose) = w.spec.table.body();
    let obstacles = [
        Obstacle {
            id: ObstacleId::Table,
            geometry: &table_geom,
            pose: table_pose,
            stiffness: TABLE_STIFFNESS,
            optics: w.spec.table.optics(),
        },
        Obstacle {
            id: ObstacleId::Object(0),
            geometry: &card.geometry,
            pose: card.pose,
            stiffness: card.spec.stiffness,
            optics: card.spec.optics(),
        },
    ];
    // F3's first pair as the hand sees it (its own gain; F1 and F2 carry pairs 0-7), read
    // noise-free.
    let hand = w.hand("hand").unwrap();
    let frames = hand.link_poses(&w.palm_pose("hand").unwrap(), 2);
    let m = hand.model.fingers[2].proximity[0];
    let light = hand.proximity_sensors.gain(8)
        * hands::proximity_reading(&m.pair_in(&frames[m.link]), &obstacles);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let expected = proximity::read_pair(&mut rng, light, hand.ambient_ir, 0.0);
    let got = w.hand_state("hand").unwrap().proximity[2][0];
    assert_eq!(got, expected);
    assert!(got > 50, "the card is seen: {got}");
}

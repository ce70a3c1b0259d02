//! Each hand closing on each primitive: fingers stop on contact, joint by joint, and press.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tendon_sim::geometry::{Geometry, Primitive};
use tendon_sim::hands::{self, Hand, HandModel, Obstacle, ObstacleId};
use tendon_sim::world_file::RobotiqPadsSpec;

fn primitives() -> Vec<(&'static str, Geometry)> {
    vec![
        (
            "box",
            Geometry::single(Primitive::Cuboid {
                half: Vector3::new(0.03, 0.03, 0.03),
            }),
        ),
        (
            "cylinder",
            Geometry::single(Primitive::Cylinder {
                radius: 0.03,
                half_height: 0.05,
            }),
        ),
        (
            "sphere",
            Geometry::single(Primitive::Sphere { radius: 0.032 }),
        ),
    ]
}

/// Object centre distance in front of the palm where each hand's fingers meet it.
fn hands() -> Vec<(&'static str, HandModel, f64)> {
    vec![
        ("bh8", hands::bh8::model(), 0.06),
        ("reflex_sf", hands::reflex_sf::model(), 0.07),
        ("t42", hands::t42::model(), 0.055),
        (
            "robotiq3f",
            hands::robotiq3f::model(RobotiqPadsSpec::RobotiqPads),
            0.06,
        ),
    ]
}

fn close(model: HandModel, geometry: &Geometry, offset: f64) -> Hand {
    let mut hand = Hand::new(model);
    if hand.model.kind == hands::HandKind::Bh8 {
        // Fingers 1 and 2 opposite finger 3 would be spread 0; use the cylindrical pre-shape.
        hand.command_spread(0.0);
    }
    let palm = Isometry3::identity();
    // Cylinders stand along the palm's y axis, across the fingers' closing plane.
    let pose = Isometry3::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, offset),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    let obstacles = [Obstacle {
        id: ObstacleId::Object(0),
        geometry,
        pose,
        stiffness: 20_000.0,
        optics: tendon_sim::sensors::proximity::Surface::matte(0.5),
    }];
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    hand.command_closure(1.0);
    for _ in 0..3000 {
        hand.step(0.002, &palm, &obstacles, &mut rng);
    }
    hand
}

#[test]
fn every_hand_closes_on_every_primitive_and_every_finger_presses() {
    for (hname, model, offset) in hands() {
        for (pname, g) in primitives() {
            let hand = close(model.clone(), &g, offset);
            for (i, f) in hand.fingers.iter().enumerate() {
                let touching = hand
                    .contacts
                    .iter()
                    .any(|c| c.finger == i && c.obstacle == ObstacleId::Object(0));
                assert!(
                    touching,
                    "{hname} finger {i} does not touch the {pname}: joints {:?}",
                    f.joints
                );
                // A finger that stops link by link stopped on contact; a tendon-driven one
                // has no such stop, its servo stalls on the object.
                let tendon = hand.model.fingers[i].tendon.is_some();
                assert!(
                    f.stopped_upto.is_some() || tendon && f.force_limited,
                    "{hname} finger {i} on {pname} never stopped on contact"
                );
                assert!(
                    f.drive_force > 0.0,
                    "{hname} finger {i} on {pname} does not press"
                );
                // Stopped before its proximal joint limit: it is the object that stopped it.
                let l0 = &hand.model.fingers[i].links[0];
                assert!(
                    f.joints[0] < l0.limit.1,
                    "{hname} finger {i} on {pname} ran to its limit"
                );
            }
            // Penetration stays below a couple of millimetres.
            for c in &hand.contacts {
                assert!(
                    c.distance > -0.003,
                    "{hname} on {pname}: {} m deep",
                    c.distance
                );
            }
        }
    }
}

#[test]
fn underactuated_distal_joints_keep_closing_after_the_proximal_link_stops() {
    // A box close to the palm stops the proximal links early; the distal links then wrap.
    for (hname, model, _) in hands() {
        // Half extents before the test's quarter turn about x: becomes 60 × 120 × 40 mm.
        let g = Geometry::single(Primitive::Cuboid {
            half: Vector3::new(0.03, 0.02, 0.06),
        });
        let free = close(model.clone(), &Geometry::default(), 0.0);
        let hand = close(model, &g, 0.035);
        for (i, f) in hand.fingers.iter().enumerate() {
            let last = f.joints.len() - 1;
            if f.stopped_upto == Some(0) || f.stopped_upto.is_some_and(|s| s < last) {
                // The distal joint moved further than free closing would have taken it at the
                // proximal stop: it wrapped.
                let rate = hand.model.fingers[i].links[last].free_rate;
                let at_stop =
                    rate * f.joints[0] / hand.model.fingers[i].links[0].free_rate.max(1e-9);
                assert!(
                    f.joints[last] > at_stop + 0.05,
                    "{hname} finger {i}: distal {} vs {at_stop}",
                    f.joints[last]
                );
            }
            assert!(
                f.joints[0] < free.fingers[i].joints[0],
                "{hname} finger {i}: proximal not stopped early"
            );
        }
    }
}

#[test]
fn a_softer_object_lets_the_actuator_travel_further_before_stalling() {
    // 002: stiffness shows in the actuator position at steady state (same geometry).
    let g = Geometry::single(Primitive::Cylinder {
        radius: 0.035,
        half_height: 0.05,
    });
    let run = |k: f64| {
        let mut hand = Hand::new(hands::t42::model());
        let pose = Isometry3::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, 0.055),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        let obstacles = [Obstacle {
            id: ObstacleId::Object(0),
            geometry: &g,
            pose,
            stiffness: k,
            optics: tendon_sim::sensors::proximity::Surface::matte(0.5),
        }];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        hand.command_closure(1.0);
        for _ in 0..2000 {
            hand.step(0.002, &Isometry3::identity(), &obstacles, &mut rng);
        }
        hand.fingers.iter().map(|f| f.actuator).sum::<f64>()
    };
    let soft = run(156.0);
    let hard = run(97_286.0);
    assert!(soft > hard + 0.05, "soft {soft} vs hard {hard}");
}

#[test]
fn takktile_cells_under_the_contact_report_pressure() {
    let g = Geometry::single(Primitive::Cylinder {
        radius: 0.03,
        half_height: 0.05,
    });
    let hand = close(hands::t42::model(), &g, 0.055);
    assert_eq!(hand.readings.tactile.len(), 2);
    for (i, cells) in hand.readings.tactile.iter().enumerate() {
        assert_eq!(cells.len(), 8, "5 proximal + 3 distal TakkTile");
        let total: f64 = cells.iter().sum();
        assert!(total > 0.1, "finger {i} feels nothing: {cells:?}");
        // Cells on links not in contact read only noise.
        for (c, v) in hand.model.fingers[i].tactile.iter().zip(cells) {
            if !hand
                .contacts
                .iter()
                .any(|k| k.finger == i && k.link == c.link)
            {
                assert!(*v < 0.05, "cell on a free link reads {v}");
            }
        }
    }
}

#[test]
fn bh8_fingertip_proximity_rises_as_the_fingers_approach() {
    let g = Geometry::single(Primitive::Cuboid {
        half: Vector3::new(0.03, 0.06, 0.04),
    });
    let pose = Isometry3::translation(0.0, 0.0, 0.10);
    let obstacles = [Obstacle {
        id: ObstacleId::Object(0),
        geometry: &g,
        pose,
        stiffness: 20_000.0,
        optics: tendon_sim::sensors::proximity::Surface::matte(1.0),
    }];
    let mut hand = Hand::new(hands::bh8::model());
    hand.proximity_noise = 0.0;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut last = 0u16;
    let mut rose = 0;
    let mut highest = 0u16;
    hand.command_closure(1.0);
    hand.set_speed_scale(0.2);
    for _ in 0..4000 {
        hand.step(0.002, &Isometry3::identity(), &obstacles, &mut rng);
        let v = *hand.readings.proximity[2].iter().max().unwrap();
        if v > last {
            rose += 1;
        }
        last = v;
        highest = highest.max(v);
        if hand.fingers[2].stopped_upto == Some(1) {
            break;
        }
    }
    assert_eq!(hand.readings.proximity.len(), 3);
    assert_eq!(hand.readings.proximity[0].len(), 4, "4 pairs per fingertip");
    assert!(
        rose > 10,
        "finger 3's fingertip readings never rose: last {last}"
    );
    // At contact the fingertip reads (close to) the highest value of its approach, well
    // above the noise floor (σ = 2 counts by default; 0 here).
    assert!(
        last > 20 && f64::from(last) >= 0.9 * f64::from(highest),
        "at contact {last}, highest {highest}"
    );
}

/// Place a wide plate facing BH8 finger 3's sensor 1 at `gap` from the pad, tilted by `tilt`:
/// the hand's reading (a bare `Hand::new`: ideal sensors, noise-free) and the ideal pair's
/// counts for the same plate.
fn sensor_reading(gap: f64, reflectivity: f64, tilt: f64) -> (u16, f64) {
    use nalgebra::{Point3, Translation3};
    let mut hand = Hand::new(hands::bh8::model());
    hand.proximity_noise = 0.0;
    hand.fingers[2].joints = vec![0.9, 0.3];
    let frame = hand.link_poses(&Isometry3::identity(), 2)[1];
    let m = hand.model.fingers[2].proximity[0];
    let origin = frame * Point3::from(m.position);
    let axis = frame.rotation * m.direction;
    let pad = origin + axis * tendon_sim::sensors::proximity::INSET;
    // A 2 cm thick plate whose near face is `gap` beyond the pad, normal to the axis.
    // Tilting turns the plate about the point where the sensor axis meets its face.
    let look = UnitQuaternion::rotation_between(&Vector3::z(), &axis).unwrap();
    let rot = look * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), tilt);
    let hit = pad + axis * gap;
    let centre = hit + rot * Vector3::new(0.0, 0.0, 0.01);
    let pose = Isometry3::from_parts(Translation3::from(centre.coords), rot);
    let g = Geometry::single(Primitive::Cuboid {
        half: Vector3::new(0.1, 0.1, 0.01),
    });
    let obstacles = [Obstacle {
        id: ObstacleId::Object(0),
        geometry: &g,
        pose,
        stiffness: 1e5,
        optics: tendon_sim::sensors::proximity::Surface::matte(reflectivity),
    }];
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    hand.step(0.0, &Isometry3::identity(), &obstacles, &mut rng);
    let ideal = hands::proximity_reading(&m.pair_in(&frame), &obstacles);
    (hand.readings.proximity[2][0], ideal)
}

#[test]
fn proximity_reading_falls_with_distance_and_scales_with_reflectivity_and_incidence() {
    let mut prev = u16::MAX;
    for gap_mm in [2.0, 5.0, 10.0, 20.0, 30.0, 40.0] {
        let gap = gap_mm / 1000.0;
        let (r, ideal) = sensor_reading(gap, 1.0, 0.0);
        // An ideal, noise-free hand reads its pair's optics, quantised (the other pairs of
        // the finger add no crosstalk on an ideal hand).
        assert!(
            (f64::from(r) - ideal).abs() <= 0.5 + 1e-9,
            "gap {gap_mm} mm: {r} vs {ideal:.1}"
        );
        // The sensors are inset: beyond the pad the reading falls all the way.
        assert!(r < prev, "not falling with distance at {gap_mm} mm");
        prev = r;
    }
    let full = f64::from(sensor_reading(0.01, 1.0, 0.0).0);
    let half = f64::from(sensor_reading(0.01, 0.5, 0.0).0);
    assert!((half / full - 0.5).abs() < 0.02, "{half} / {full}");
    assert!(
        sensor_reading(0.01, 1.0, 0.6).0 < sensor_reading(0.01, 1.0, 0.0).0,
        "oblique surfaces return less"
    );
    assert_eq!(
        sensor_reading(0.01, 0.0, 0.0).0,
        0,
        "no optical return from a transparent/shiny surface"
    );
}

#[test]
fn t42_open_loop_ramp_stalls_only_after_contact() {
    // 002 §5.2: targets ramp 270° over 3.25 s; t1 is the first instant Σ target − Σ actual
    // exceeds T_stall = 20°. It must come after the fingers touch the object, and come.
    let g = Geometry::single(Primitive::Cylinder {
        radius: 0.035,
        half_height: 0.05,
    });
    let pose = Isometry3::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, 0.055),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    let obstacles = [Obstacle {
        id: ObstacleId::Object(0),
        geometry: &g,
        pose,
        stiffness: 49_400.0,
        optics: tendon_sim::sensors::proximity::Surface::matte(0.5),
    }];
    let mut hand = Hand::new(hands::t42::model());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let dt = 0.01; // 100 Hz, as logged in 002
    let rate = hands::t42::STROKE / hands::t42::CLOSE_TIME;
    let t_stall = 20f64.to_radians();
    let (mut first_contact, mut t1) = (None, None);
    for k in 1..=400 {
        let t = k as f64 * dt;
        let target = (rate * t).min(hands::t42::STROKE);
        hand.command_actuators(&[target, target]);
        hand.step(dt, &Isometry3::identity(), &obstacles, &mut rng);
        if first_contact.is_none() && !hand.contacts.is_empty() {
            first_contact = Some(t);
        }
        let lag: f64 = hand.fingers.iter().map(|f| f.target - f.actuator).sum();
        if t1.is_none() && lag > t_stall {
            t1 = Some(t);
        }
    }
    let (c, t1) = (first_contact.expect("touches"), t1.expect("stalls"));
    assert!(t1 > c, "stall at {t1} s before contact at {c} s");
    assert!(
        t1 < hands::t42::CLOSE_TIME,
        "stall detected within the ramp"
    );
}

#[test]
fn reflex_preshape_turns_fingers_one_and_two_to_face_each_other() {
    let mut hand = Hand::new(hands::reflex_sf::model());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // The finger's inner side, projected on the palm plane.
    let inward = |h: &Hand, f: usize| {
        let v = h.link_poses(&Isometry3::identity(), f)[0].rotation * Vector3::x();
        Vector3::new(v.x, v.y, 0.0).normalize()
    };
    // Pre-shape 0: fingers 1 and 2 face finger 3 (inner sides along −x).
    assert!(inward(&hand, 0).x < -0.9 && inward(&hand, 1).x < -0.9);
    hand.command_spread(std::f64::consts::PI);
    for _ in 0..2000 {
        hand.step(0.002, &Isometry3::identity(), &[], &mut rng);
    }
    let (a, b) = (inward(&hand, 0), inward(&hand, 1));
    // Finger 1 sits at +y, finger 2 at −y: facing each other means 1 looks along −y.
    assert!(
        a.y < -0.99 && b.y > 0.99,
        "fingers 1 and 2 should face each other: {a:?} {b:?}"
    );
    assert!(a.x.abs() < 0.1, "perpendicular to finger 3");
}

#[test]
fn each_finger_presses_with_its_commanded_effort_and_moves_at_its_own_speed() {
    let cylinder = Geometry::single(Primitive::Cylinder {
        radius: 0.03,
        half_height: 0.08,
    });
    let pose = Isometry3::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, 0.07),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    let obstacles = [Obstacle {
        id: ObstacleId::Object(0),
        geometry: &cylinder,
        pose,
        stiffness: 20_000.0,
        optics: tendon_sim::sensors::proximity::Surface::matte(0.5),
    }];
    let palm = Isometry3::identity();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut hand = Hand::new(hands::bh8::model());
    hand.command_spread(0.0);
    let limit = hand.model.fingers[0].actuator.max_force;
    // Finger 1 at a quarter of its speed; finger 3 may press only 4 N.
    hand.set_finger_speed_scales(&[0.25, 1.0, 1.0]);
    hand.set_force_limits(&[f64::INFINITY, f64::INFINITY, 4.0]);
    hand.command_closure(1.0);
    hand.step(0.1, &palm, &obstacles, &mut rng);
    let travelled: Vec<f64> = hand.fingers.iter().map(|f| f.actuator).collect();
    assert!(
        (travelled[0] - 0.25 * travelled[1]).abs() < 1e-9,
        "finger 1 at a quarter speed: {travelled:?}"
    );
    for _ in 0..3000 {
        hand.step(0.002, &palm, &obstacles, &mut rng);
    }
    let forces: Vec<f64> = hand.fingers.iter().map(|f| f.drive_force).collect();
    assert!(
        (forces[2] - 4.0).abs() < 0.5 && forces[2] <= 4.0 + 1e-9,
        "finger 3 held to 4 N: {forces:?}"
    );
    assert!(
        forces[0] > 4.0 + 0.5 && forces[0] <= limit + 1e-9,
        "finger 1 presses beyond finger 3's limit, within its drive's: {forces:?}"
    );
    // A new limit above the drive's is held to the drive's.
    hand.set_force_limits(&[100.0]);
    assert_eq!(hand.fingers[0].force_limit, limit);
}

/// The BH8's spread stops on contact: a sphere in the path of F1's curled fingertip holds the
/// spread short of it, touching and not pressing into it, and once the sphere is gone the
/// spread goes on to its target; with nothing in the way it gets there at once.
#[test]
fn the_spread_stops_on_an_obstacle_in_a_fingers_path() {
    let palm = Isometry3::identity();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let curled = |hand: &mut Hand| {
        hand.command_actuators(&[1.0, 1.0, 1.0]);
        for _ in 0..1000 {
            hand.step(0.002, &palm, &[], &mut rng.clone());
        }
    };
    let mut free = Hand::new(hands::bh8::model());
    curled(&mut free);
    let start = free.spread;
    let target = start + 1.2;
    // F1's fingertip halfway through the sweep: in the way.
    let joints = free.fingers[0].joints.clone();
    let f1 = free.model.fingers[0].clone();
    let tip_link = f1.links.len() - 1;
    let frame = f1.link_frames(start + 0.6, &joints)[tip_link];
    let tip = frame * nalgebra::Point3::new(0.0, 0.0, f1.links[tip_link].length);
    let sphere = Geometry::single(Primitive::Sphere { radius: 0.01 });
    let obstacle = |geometry| Obstacle {
        id: ObstacleId::Object(0),
        geometry,
        pose: Isometry3::translation(tip.x, tip.y, tip.z),
        stiffness: 20_000.0,
        optics: tendon_sim::sensors::proximity::Surface::matte(0.5),
    };
    let mut blocked = free.clone();
    free.command_spread(target);
    blocked.command_spread(target);
    for _ in 0..2000 {
        free.step(0.002, &palm, &[], &mut rng);
        blocked.step(0.002, &palm, &[obstacle(&sphere)], &mut rng);
    }
    assert!((free.spread - target).abs() < 1e-9, "free: {}", free.spread);
    assert!(
        blocked.spread > start + 0.1 && blocked.spread < start + 0.6,
        "stopped short of the sphere: {} (from {start})",
        blocked.spread
    );
    let touch = blocked
        .contacts
        .iter()
        .find(|c| c.finger == 0 && c.obstacle == ObstacleId::Object(0));
    assert!(
        touch.is_some(),
        "F1 touches the sphere: {:?}",
        blocked.contacts
    );
    let frames = f1.link_frames(blocked.spread, &blocked.fingers[0].joints);
    let deepest = frames
        .iter()
        .zip(&f1.links)
        .map(|(frame, link)| {
            let a = frame.translation.vector;
            let b = (frame * nalgebra::Point3::new(0.0, 0.0, link.length)).coords;
            let t = ((tip.coords - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
            0.01 + link.radius - (tip.coords - (a + (b - a) * t)).norm()
        })
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(deepest < 0.001, "F1 presses {deepest} m into the sphere");
    for _ in 0..2000 {
        blocked.step(0.002, &palm, &[], &mut rng);
    }
    assert!(
        (blocked.spread - target).abs() < 1e-9,
        "resumed: {}",
        blocked.spread
    );
}

/// A BH8 with every finger's force limit at `limit` closed on a box so wide and so low that
/// the inner links touch its top edges and the fingertips reach over it.
fn bh8_on_a_low_box(limit: f64) -> Hand {
    // Half extents before the test's quarter turn about x: becomes 120 × 80 × 30 mm, its
    // base 5 mm above the palm.
    let g = Geometry::single(Primitive::Cuboid {
        half: Vector3::new(0.06, 0.015, 0.04),
    });
    let mut model = hands::bh8::model();
    // `close` starts from a fresh hand: apply the limit through the model's drive instead.
    for f in &mut model.fingers {
        f.actuator.max_force = limit;
    }
    close(model, &g, 0.02)
}

/// Force of finger `i`'s contacts on link `link` [N].
fn link_force(hand: &Hand, i: usize, link: usize) -> f64 {
    hand.contacts
        .iter()
        .filter(|c| c.finger == i && c.link == link)
        .map(|c| c.force)
        .sum()
}

#[test]
fn a_bh8_inner_link_presses_with_the_torqueswitch_breakaway_force_and_the_drive_turns_the_fingertip()
 {
    let b = hands::bh8::BREAKAWAY_FORCE;
    let hand = bh8_on_a_low_box(15.0);
    let outer_max = hand.model.fingers[0].links[1].limit.1;
    for (i, f) in hand.fingers.iter().enumerate() {
        assert!(
            f.clutch_slipped,
            "finger {i}: the clutch did not slip ({f:?})"
        );
        let inner = link_force(&hand, i, 0);
        assert!(
            (inner - b).abs() < 1e-9,
            "finger {i}: inner link presses {inner} N, not the breakaway {b} N"
        );
        // The fingertip closed on over the box to its stop, where the drive stalled at its
        // full force; none of that force reaches the held inner link.
        assert!(
            (f.joints[1] - outer_max).abs() < 1e-9 && f.force_limited,
            "finger {i}: {f:?}"
        );
    }
}

#[test]
fn a_bh8_finger_commanded_below_the_breakaway_force_stalls_on_its_inner_link() {
    let hand = bh8_on_a_low_box(3.0);
    let coupling = hands::bh8::OUTER_COUPLING;
    for (i, f) in hand.fingers.iter().enumerate() {
        assert!(
            !f.clutch_slipped,
            "finger {i}: the clutch slipped below its breakaway"
        );
        assert_eq!(f.stopped_upto, Some(0), "finger {i}");
        // The fingertip stayed coupled to the stopped inner link: it did not wrap.
        assert!(
            (f.joints[1] - coupling * f.joints[0]).abs() < 1e-9,
            "finger {i}: fingertip {} moved on from {}",
            f.joints[1],
            coupling * f.joints[0]
        );
        let inner = link_force(&hand, i, 0);
        assert!(
            f.force_limited && (inner - 3.0).abs() < 1e-9,
            "finger {i}: inner link presses {inner} N"
        );
    }
}

#[test]
fn a_stalled_tendon_finger_presses_harder_when_its_effort_is_raised() {
    let g = Geometry::single(Primitive::Cylinder {
        radius: 0.035,
        half_height: 0.05,
    });
    let pose = Isometry3::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, 0.036),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    let obstacles = [Obstacle::matte(ObstacleId::Object(0), &g, pose, 97_286.0)];
    let mut hand = Hand::new(hands::t42::model());
    let full = hand.model.fingers[0].actuator.max_force;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    hand.set_force_limits(&[full / 2.0, full / 2.0]);
    hand.command_closure(1.0);
    for _ in 0..400 {
        hand.step(0.01, &Isometry3::identity(), &obstacles, &mut rng);
    }
    let half: Vec<f64> = hand.fingers.iter().map(|f| f.drive_force).collect();
    assert!(
        hand.fingers.iter().all(|f| f.force_limited),
        "stalled at half effort"
    );
    hand.set_force_limits(&[full, full]);
    for _ in 0..100 {
        hand.step(0.01, &Isometry3::identity(), &obstacles, &mut rng);
    }
    for (f, h) in hand.fingers.iter().zip(&half) {
        // The tendon's tension doubles with the servo's torque limit.
        assert!(
            (f.drive_force / h - 2.0).abs() < 0.1,
            "{} vs {h}",
            f.drive_force
        );
    }
}

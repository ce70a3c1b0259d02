//! The BH8 kinematics the leaves use agree with the simulated hand's (`tendon-sim`), as a
//! real hand's driver and its manual would: the pad frame of every finger, over the
//! actuator and spread ranges, and the proximity sensors 1–3 sit on that pad.

use nalgebra::Vector3;
use tendon_behaviors::hands::Bh8;
use tendon_sim::hands::bh8;

#[test]
fn pad_frames_match_the_simulated_bh8() {
    let model = bh8::model();
    let ours = Bh8;
    for (f, finger) in model.fingers.iter().enumerate() {
        for a in [0.0, 0.3, 0.9, 1.6, 2.4] {
            for spread in [0.0, 0.4, 1.5, 3.0] {
                let joints = finger.free_joints(a);
                let outer = finger.link_frames(spread, &joints)[1];
                let mine = ours.outer_link(f, a, spread);
                let dp = (outer.translation.vector - mine.translation.vector).norm();
                let dr = outer.rotation.angle_to(&mine.rotation);
                assert!(
                    dp < 1e-9 && dr < 1e-9,
                    "finger {f} a {a} spread {spread}: {dp} m {dr} rad"
                );
                // Sensors 1–3 look along the pad normal from just behind the pad.
                let pad = mine * ours.pad_in_link();
                let normal = pad.rotation * Vector3::y();
                let centroid = finger.proximity[..3]
                    .iter()
                    .map(|m| (outer * nalgebra::Point3::from(m.position)).coords)
                    .sum::<Vector3<f64>>()
                    / 3.0;
                let behind = (pad.translation.vector - centroid).dot(&normal);
                assert!((behind - tendon_sim::sensors::proximity::INSET).abs() < 1e-9);
                let across = (pad.translation.vector - centroid) - normal * behind;
                assert!(
                    across.norm() < 1e-9,
                    "pad centre off the sensors by {across:?}"
                );
                for m in &finger.proximity[..3] {
                    let dir = outer.rotation * m.direction.normalize();
                    assert!((dir - normal).norm() < 1e-9);
                }
            }
        }
    }
}

#[test]
fn the_sideways_posture_turns_the_pad_parallel_to_the_palm() {
    let k = Bh8;
    for f in 0..3 {
        for spread in [0.0, 0.8, 1.5] {
            let a = k.sideways_actuator(f, spread);
            assert!(a > 0.0 && a < 1.0, "finger {f} spread {spread}: {a}");
            let normal = |a: f64| k.pad_in_palm(f, a, spread).rotation * Vector3::y();
            assert!(normal(a).z.abs() < 1e-6, "finger {f}: {}", normal(a));
            // Opening tilts the pad towards the table (palm +z), curling on towards the palm.
            assert!(normal(a - 0.2).z > 0.0 && normal(a + 0.2).z < 0.0);
        }
    }
}

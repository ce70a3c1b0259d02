//! What the BH8 pushing and fixed-object tests share: moving the palm and closing F3 alone.

#![allow(dead_code)] // each test binary uses part of it

use nalgebra::Vector3;
use tendon_sim::trial::{run_for, run_until_still, top_down};
use tendon_sim::world::World;

/// Palm height for the fingertips' sweep to clear the table (knuckle ≥ 0.75 + 0.115).
pub const PALM_Z: f64 = 0.87;

/// Bring the palm, pointing down, to `p`: a joint move to 15 cm above, then straight down.
pub fn palm_to(w: &mut World, p: Vector3<f64>) {
    w.command_palm_pose_via_joints("arm", top_down(p + Vector3::new(0.0, 0.0, 0.15), 0.0), 0.5)
        .unwrap();
    run_until_still(w, "arm", 0.002, 10.0).unwrap();
    w.command_palm_pose("arm", top_down(p, 0.0), 0.1).unwrap();
    run_until_still(w, "arm", 0.002, 10.0).unwrap();
}

/// Finger 3 (F3) closes alone, towards +x; fingers 1 and 2 stay open.
pub fn close_finger3(w: &mut World) {
    w.hand_mut("hand")
        .unwrap()
        .command_actuators(&[0.0, 0.0, 3.0]);
    run_for(w, 0.002, 2.5).unwrap();
}

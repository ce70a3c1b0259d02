//! Outcome checks used by reports. They read ground truth after running scripted motions;
//! the verdict comes from the physical model (did the object stay in the hand under the
//! shaking's inertial loads, did the receiver end up with it, was the falling object held).
//! [`outcomes`] computes all three for every object into the ground truth's `outcomes`
//! section ([`crate::truth::Outcomes`]), which is what reports embed; the shake runs on a
//! clone of the world, so reading the truth never changes a run.

use nalgebra::{Translation3, Vector3};

use crate::objects::ObjectMotion;
use crate::trial::run_until_still;
use crate::truth::{ObjectOutcome, Outcomes, Truth};
use crate::world::{World, WorldError};

/// Parameters of the lift-and-shake stability test, taken from the papers' test motions.
/// 004 labels a grasp stable if the object stays in the hand when lifted and "slightly
/// pushed by hand"; 003 drives the arm by hand "to obtain a fast motion and stress the grasp
/// with relatively high inertial forces". The default is such a motion: strokes of 5 cm
/// along x, y and z in turn (there and back), each a trapezoid at 0.5 m/s, ramping at
/// 12 m/s² (1.2 g). The arm's servo overshoots the ramps' steps, so the palm peaks higher —
/// 14.2 m/s² on the WAM, 15.3 m/s² on the UR5 (measured) — reported in
/// [`ShakeResult::peak_acceleration`]. At the commanded 1.2 g a stroke up loads the grasp
/// with 2.2 g, one down with 0.2 g, sideways with 1.6 g at 45° off gravity.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShakeTest {
    /// Stroke length along each axis [m].
    pub amplitude: f64,
    /// Number of strokes (x out, x back, y out, y back, z up, z down, then again).
    pub strokes: usize,
    /// Stroke speed [m/s].
    pub speed: f64,
    /// Stroke acceleration and deceleration [m/s²].
    pub acceleration: f64,
    /// Step size [s].
    pub dt: f64,
}

impl Default for ShakeTest {
    fn default() -> Self {
        Self {
            amplitude: 0.05,
            strokes: 6,
            speed: 0.5,
            acceleration: 12.0,
            dt: 0.002,
        }
    }
}

/// Result of a shake test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShakeResult {
    /// Object lifted before shaking.
    pub lifted_before: bool,
    /// Object still lifted in the hand after shaking.
    pub held_after: bool,
    /// Largest slip seen during the test: the object moved in the hand.
    pub slipped: bool,
    /// Largest acceleration of the palm during the strokes [m/s²].
    pub peak_acceleration: f64,
}

impl ShakeResult {
    /// Stable = lifted before and still held after.
    pub fn stable(&self) -> bool {
        self.lifted_before && self.held_after
    }
}

/// Shake the lifted object with `arm` along x, y and z and report whether it stayed. Steps
/// `world` (use a clone to judge a grasp without disturbing a run); reads only
/// [`World::state_truth`].
pub fn lift_and_shake(
    world: &mut World,
    arm: &str,
    hand: &str,
    object: &str,
    test: &ShakeTest,
) -> Result<ShakeResult, WorldError> {
    let lifted_before = world.state_truth().object(object).is_some_and(|o| o.lifted);
    let start = world.palm_pose(hand)?;
    let mut slipped = false;
    let mut peak: f64 = 0.0;
    for k in 0..test.strokes {
        let out = k % 2 == 0;
        let axis = [Vector3::x(), Vector3::y(), Vector3::z()][(k / 2) % 3];
        let goal = if out {
            Translation3::from(axis * test.amplitude) * start
        } else {
            start
        };
        world.command_palm_pose_paced(arm, goal, test.speed, test.acceleration)?;
        let end = world.time() + 5.0;
        while world.time() < end {
            world.step(test.dt)?;
            if let Some(r) = world.robots().iter().find(|r| r.name == arm) {
                peak = peak.max(r.palm_acceleration().norm());
            }
            slipped |= world
                .state_truth()
                .object(object)
                .is_some_and(|o| o.slipping);
            if !world.arm(arm)?.is_moving() {
                break;
            }
        }
    }
    world.command_palm_pose(arm, start, test.speed)?;
    run_until_still(world, arm, test.dt, 5.0)?;
    let held_after = world.state_truth().object(object).is_some_and(|o| o.lifted);
    Ok(ShakeResult {
        lifted_before,
        held_after,
        slipped,
        peak_acceleration: peak,
    })
}

/// The receiver ended up with the object.
pub fn handover_completed(truth: &Truth, object: &str) -> bool {
    truth
        .object(object)
        .is_some_and(|o| o.handed_over && o.motion == ObjectMotion::WithReceiver)
}

/// A dropped object was caught: it is in a hand now, after a Drop agent released it.
pub fn fall_caught(truth: &Truth, object: &str) -> bool {
    truth
        .object(object)
        .is_some_and(|o| o.caught && matches!(o.motion, ObjectMotion::Held { .. }))
}

/// The outcome verdicts of `state` without the shake: handover and fall caught from the
/// truth flags, `shake_*` `None` (what [`World::state_truth`] carries).
pub fn outcomes_without_shake(state: &Truth) -> Outcomes {
    Outcomes {
        shake_test: ShakeTest::default(),
        objects: state
            .objects
            .iter()
            .map(|o| ObjectOutcome {
                name: o.name.clone(),
                handed_over: handover_completed(state, &o.name),
                fall_caught: fall_caught(state, &o.name),
                shake_stable: None,
                shake_slipped: None,
                shake_error: None,
            })
            .collect(),
    }
}

/// The outcome verdicts of `state` (the world's [`World::state_truth`] now): handover and
/// fall caught from the truth flags, and for each object lifted in a hand the
/// [`lift_and_shake`] verdict with `test`, run by that hand's arm on a clone of `world`
/// (one clone per lifted object). `world` is not changed.
pub fn outcomes(world: &World, state: &Truth, test: &ShakeTest) -> Outcomes {
    let mut out = outcomes_without_shake(state);
    out.shake_test = *test;
    for ((verdict, o), obj) in out
        .objects
        .iter_mut()
        .zip(&state.objects)
        .zip(world.objects())
    {
        let (true, ObjectMotion::Held { hand }) = (o.lifted, obj.motion) else {
            continue;
        };
        let robot = &world.robots()[hand];
        let Some((hand_name, _)) = robot.hand.as_ref() else {
            continue;
        };
        let mut trial = world.clone();
        match lift_and_shake(&mut trial, &robot.name, hand_name, &o.name, test) {
            Ok(r) => {
                verdict.shake_stable = Some(r.stable());
                verdict.shake_slipped = Some(r.slipped);
            }
            Err(e) => verdict.shake_error = Some(e.to_string()),
        }
    }
    out
}

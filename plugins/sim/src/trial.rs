//! A scripted grasp trial (approach, close, lift) — the unit of the speed benchmark and of
//! the hand-closing tests. It is a fixed command script, not a behaviour tree: it stands in
//! for what a tree would command, so the sim can be measured and tested on its own.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::world::{World, WorldError};

/// Parameters of a top-down trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialPlan {
    /// Palm position at the grasp, world [m].
    pub grasp_point: Vector3<f64>,
    /// Yaw of the hand about the vertical [rad].
    pub yaw: f64,
    /// Height above the grasp point to approach from [m] (003: 25 cm).
    pub approach_height: f64,
    /// How high to lift [m].
    pub lift_height: f64,
    /// Closure fraction commanded at the grasp (0..1).
    pub closure: f64,
    /// Closure fraction held during the approach (pre-shape; 0 = fully open).
    pub preshape: f64,
    /// Arm speed [m/s].
    pub speed: f64,
    /// Step size [s].
    pub dt: f64,
    /// Time allowed for the hand to close [s].
    pub close_time: f64,
}

impl Default for TrialPlan {
    fn default() -> Self {
        Self {
            grasp_point: Vector3::new(0.5, 0.0, 0.85),
            yaw: 0.0,
            approach_height: 0.25,
            lift_height: 0.15,
            closure: 1.0,
            preshape: 0.0,
            speed: 0.25,
            dt: 0.002,
            close_time: 2.0,
        }
    }
}

impl TrialPlan {
    /// The default plan aimed straight down at `object` of `world` where it stands now, with
    /// the palm at height `palm_z` (world z); `None` if the world has no such object.
    pub fn over(world: &World, object: &str, palm_z: f64) -> Option<Self> {
        let o = world.state_truth().object(object)?.pose.translation.vector;
        Some(Self {
            grasp_point: Vector3::new(o.x, o.y, palm_z),
            ..Self::default()
        })
    }
}

/// What happened.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialOutcome {
    /// Simulated duration [s].
    pub sim_time: f64,
    /// Steps taken.
    pub steps: u64,
    /// The object ended lifted in the hand.
    pub lifted: bool,
    /// Height of the object above its rest height at the end [m].
    pub height: f64,
}

/// A palm pose pointing straight down (palm z = −world z) at `p` with `yaw`.
pub fn top_down(p: Vector3<f64>, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    )
}

/// Step until the arm stops (or `limit` s pass).
pub fn run_until_still(
    world: &mut World,
    arm: &str,
    dt: f64,
    limit: f64,
) -> Result<(), WorldError> {
    let end = world.time() + limit;
    while world.time() < end {
        world.step(dt)?;
        if !world.arm(arm)?.is_moving() {
            break;
        }
    }
    Ok(())
}

/// Step for `duration` s.
pub fn run_for(world: &mut World, dt: f64, duration: f64) -> Result<(), WorldError> {
    let n = (duration / dt).round() as u64;
    for _ in 0..n {
        world.step(dt)?;
    }
    Ok(())
}

/// Run one top-down trial on `object` with robot `arm` and hand `hand`.
pub fn grasp_trial(
    world: &mut World,
    arm: &str,
    hand: &str,
    object: &str,
    plan: &TrialPlan,
) -> Result<TrialOutcome, WorldError> {
    let t0 = world.time();
    let s0 = world.steps();
    let above = top_down(
        plan.grasp_point + Vector3::new(0.0, 0.0, plan.approach_height),
        plan.yaw,
    );
    let at = top_down(plan.grasp_point, plan.yaw);
    world.hand_mut(hand)?.command_closure(plan.preshape);
    // 003's two-step approach: to 25 cm above the grasp point (joint space), then straight
    // down.
    world.command_palm_pose_via_joints(arm, above, 0.5)?;
    run_until_still(world, arm, plan.dt, 10.0)?;
    world.command_palm_pose(arm, at, plan.speed)?;
    run_until_still(world, arm, plan.dt, 10.0)?;
    world.hand_mut(hand)?.command_closure(plan.closure);
    run_for(world, plan.dt, plan.close_time)?;
    let lift = top_down(
        plan.grasp_point + Vector3::new(0.0, 0.0, plan.lift_height),
        plan.yaw,
    );
    world.command_palm_pose(arm, lift, plan.speed)?;
    run_until_still(world, arm, plan.dt, 10.0)?;
    run_for(world, plan.dt, 0.5)?;
    let truth = world.state_truth();
    let o = truth
        .object(object)
        .ok_or_else(|| WorldError::NoSuchDevice(object.into()))?;
    Ok(TrialOutcome {
        sim_time: world.time() - t0,
        steps: world.steps() - s0,
        lifted: o.lifted,
        height: o.height_above_rest,
    })
}

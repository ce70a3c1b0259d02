//! `tendon experiment pretouch-table1`: 000's Table I — how well EstimatePose's belief filter
//! recovers the surface pose (d, x_rot, z_rot) in front of a finger, on six household
//! objects of different reflectivity at three orientations (0°, 10°, 20°), with the finger
//! closing slowly; or on the objects of another world (`--world`, e.g. the evaluation
//! objects) or of `--object`.
//!
//! Protocol, in the simulated world (`tendon-sim`, the WAM + BH8 of `household-000`):
//! - the hand is held still with its palm facing down; finger F3 closes slowly (a tenth of
//!   its speed) while F1 and F2 stay open;
//! - the object stands where F3's pad is parallel to it at the end of the close, turned
//!   about the vertical by the orientation (a roll of the surface about the finger, z_rot,
//!   the angle 000's spread explores least) — so x_rot varies as the finger curls;
//! - the object's reflectivity is measured first, on the rig, as 000 does: the peak reading
//!   of a slow close of the finger against its side ([`measure_reflectivity`]);
//! - the filter (default grid, the shipped calibration, σ = 25) combines every hand reading
//!   once the surface is within the grid (`StartGate`, as EstimatePose does), with the pad poses from the BH8 kinematics the leaf
//!   uses ([`tendon_behaviors::hands::Bh8`]);
//! - the error is that of the estimate (E\[s\] seen from the pad now) against the true
//!   surface pose under the pad centre (a ray cast along the pad normal onto the object's
//!   geometry, its tangent plane), at the last reading before the true gap falls under
//!   `EVALUATE_AT_GAP` or any part of the hand touches the object (a touch would push it).
//!
//! Only the sim's truth is used for scoring and for placing the object; the filter sees only
//! readings and the hand's own kinematics.

use std::ops::ControlFlow;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;
use tendon_behaviors::hands::Bh8;
use tendon_behaviors::leaves::pretouch::{ProximityModel, StartGate};
use tendon_behaviors::pretouch::calibration::{PeakEstimator, Readings};
use tendon_behaviors::pretouch::{BeliefFilter, BeliefParams, Reflectivity, SurfacePose};
use tendon_sim::hands::HandReadings;
use tendon_sim::objects::{ObjectSpec, PlacementNoise};
use tendon_sim::world::World;
use tendon_sim::world_file::{WorldSpec, load_world};

/// The objects of Table I, by their names in `trees/worlds/household-000.ron`.
pub const OBJECTS: [&str; 6] = [
    "brown_wood_bowl",
    "beige_plastic_bowl",
    "black_plastic_box",
    "blue_plastic_box",
    "cardboard_box",
    "yellow_box",
];
/// Orientations of Table I (degrees).
pub const ORIENTATIONS_DEG: [f64; 3] = [0.0, 10.0, 20.0];
/// The paper's mean absolute errors: d (cm), x_rot (°), z_rot (°).
pub const PAPER: [f64; 3] = [0.40, 5.3, 17.7];

/// The finger that closes (F3: it does not spread).
const FINGER: usize = 2;
/// Its actuator position at which the pad is parallel to the object (rad).
const PARALLEL_AT: f64 = 0.6;
/// Actuator speed scale of the slow close.
const SLOW: f64 = 0.1;
/// Simulation step (s) and hand reading period (s, the BH8's 100 Hz).
const STEP: f64 = 0.002;
const READ_EVERY: usize = 5;
/// The estimate is scored at the last reading before the true gap falls below this (m).
pub const EVALUATE_AT_GAP: f64 = 0.005;

/// One trial's result.
#[derive(Debug, Clone, Serialize)]
pub struct Trial {
    pub object: String,
    pub orientation_deg: f64,
    pub seed: u64,
    /// Measured reflectivity, relative to the calibration surface.
    pub reflectivity: f64,
    /// The estimate and the truth: d (m), x_rot, z_rot (rad).
    pub estimate: [f64; 3],
    pub truth: [f64; 3],
    /// |error|: d (cm), x_rot (°), z_rot (°).
    pub abs_error: [f64; 3],
    /// Readings combined.
    pub updates: u64,
}

/// The whole table.
#[derive(Debug, Clone, Serialize)]
pub struct Table1 {
    pub trials: Vec<Trial>,
    /// The seeds the trials ran (each object and orientation once per seed).
    pub seeds: Vec<u64>,
    /// Serial number of the hand that closed (the calibration's own hand is serial 1).
    pub hand_serial: u64,
    /// Mean |error| over all trials: d (cm), x_rot (°), z_rot (°).
    pub mean_abs_error: [f64; 3],
    /// Its 95% interval (normal approximation, clustered by placement: see
    /// `clustered_mean_interval`).
    pub mean_abs_error_interval: [(f64, f64); 3],
    pub paper_mean_abs_error: [f64; 3],
    /// Closes that could not be scored (not in the means): an object the finger never came
    /// within range of (one too low or too narrow for F3's sweep).
    pub unscored: Vec<Unscored>,
    pub protocol: String,
}

/// A close that could not be scored, and why.
#[derive(Debug, Clone, Serialize)]
pub struct Unscored {
    pub object: String,
    pub orientation_deg: f64,
    pub seed: u64,
    pub why: String,
}

/// The objects the table runs on by default: Table I's six if `world` has them all
/// (household-000), else every free object of `world` (an evaluation world's).
pub fn default_objects(world: &std::path::Path) -> Result<Vec<String>, String> {
    let all = super::grasping::graspable_objects(world)?;
    Ok(if OBJECTS.iter().all(|o| all.iter().any(|a| a == o)) {
        OBJECTS.iter().map(|o| o.to_string()).collect()
    } else {
        all
    })
}

/// Runs the table: every one of `objects` at every orientation, once on each of `seeds`.
pub fn run(
    world_path: &std::path::Path,
    calibration: &std::path::Path,
    seeds: std::ops::Range<u64>,
    hand_serial: Option<u64>,
    objects: &[String],
) -> Result<Table1, String> {
    let mut spec = load_world(world_path).map_err(|e| e.to_string())?;
    let hand = spec
        .robots
        .first_mut()
        .and_then(|r| r.hand.as_mut())
        .ok_or_else(|| format!("{} has no robot with a hand", world_path.display()))?;
    if let Some(serial) = hand_serial {
        hand.serial = serial;
    }
    let serial = hand.serial;
    let model = ProximityModel::load(calibration)?;
    let mut trials = Vec::new();
    let mut unscored = Vec::new();
    for name in objects {
        let object = spec
            .objects
            .iter()
            .find(|o| &o.name == name)
            .ok_or_else(|| format!("{} has no object `{name}`", world_path.display()))?
            .clone();
        for seed in seeds.clone() {
            let refl = measure_reflectivity(&spec, &object, seed)?.ok_or_else(|| {
                format!("`{name}` returned no light to the measuring finger (seed {seed})")
            })?;
            let reflectivity = refl.relative_to(&model.reference);
            for deg in ORIENTATIONS_DEG {
                let r = close(&spec, &object, deg, seed, &model, &refl)?;
                let Some((est, truth)) = r.scored else {
                    unscored.push(Unscored {
                        object: name.to_string(),
                        orientation_deg: deg,
                        seed,
                        why: "the finger never came within range of it".into(),
                    });
                    continue;
                };
                let wrap = |a: f64| {
                    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                        - std::f64::consts::PI
                };
                trials.push(Trial {
                    object: name.to_string(),
                    orientation_deg: deg,
                    seed,
                    reflectivity,
                    estimate: [est.d, est.x_rot, est.z_rot],
                    truth: [truth.d, truth.x_rot, truth.z_rot],
                    abs_error: [
                        (est.d - truth.d).abs() * 100.0,
                        wrap(est.x_rot - truth.x_rot).abs().to_degrees(),
                        wrap(est.z_rot - truth.z_rot).abs().to_degrees(),
                    ],
                    updates: r.updates,
                });
            }
        }
    }
    // Clustered by placement (object and seed): an object symmetric about the vertical gives
    // the same close at every orientation.
    let stats = |c: usize| {
        let errors: Vec<((&str, u64), f64)> = trials
            .iter()
            .map(|t| ((t.object.as_str(), t.seed), t.abs_error[c]))
            .collect();
        super::clustered_mean_interval(&errors)
    };
    let (d, x, z) = (stats(0), stats(1), stats(2));
    Ok(Table1 {
        seeds: seeds.collect(),
        hand_serial: serial,
        mean_abs_error: [d.0, x.0, z.0],
        mean_abs_error_interval: [d.1, x.1, z.1],
        paper_mean_abs_error: PAPER,
        unscored,
        protocol: format!(
            "{} objects of {}, F3 of a still BH8 closing at {SLOW} of its speed, object \
             turned 0/10/20° about the vertical (hand serial {serial}); reflectivity the peak of a slow close \
             against it; estimate scored at the last reading before the true gap < {} mm or \
             the first touch",
            objects.len(),
            world_path.display(),
            EVALUATE_AT_GAP * 1000.0
        ),
        trials,
    })
}

/// An object's reflectivity, measured on the rig as 000 §III-A does: the peak reading of
/// sensors 1–3 over a slow close of F3 against the object's side, unturned, by the same
/// simulated hand that will close on it ([`PeakEstimator`], the leaves' own estimator). The
/// close stops at the touch, where the calibration's peak is taken. `None`: no reading rose
/// above the detection floor (the shiny can, the transparent cup); an error is a rig that
/// could not run the measurement.
pub fn measure_reflectivity(
    base: &WorldSpec,
    object: &ObjectSpec,
    seed: u64,
) -> Result<Option<Reflectivity>, String> {
    let (mut world, hand_name) = world_against(base, object, 0.0, seed)?;
    let mut peak = PeakEstimator::new(DETECTION_FLOOR);
    through_the_close(&mut world, &hand_name, |_, r| {
        peak.observe(&std::array::from_fn(|s| f64::from(r.proximity[FINGER][s])));
        Ok(ControlFlow::Continue(()))
    })?;
    Ok(peak.estimate().ok())
}

/// Raw readings at or below this are no return (counts): well above the noise.
const DETECTION_FLOOR: f64 = 15.0;

/// Steps `world` through F3's slow close, handing every hand reading (at the BH8's 100 Hz)
/// to `on_reading` until F3 is done, after that reading, or `on_reading` breaks.
fn through_the_close(
    world: &mut World,
    hand: &str,
    mut on_reading: impl FnMut(&World, &HandReadings) -> Result<ControlFlow<()>, String>,
) -> Result<(), String> {
    let steps = ((PARALLEL_AT + 0.3) / (2.4 * SLOW) / STEP) as usize + 500;
    for n in 0..steps {
        world.step(STEP).map_err(|e| e.to_string())?;
        if n % READ_EVERY != 0 {
            continue;
        }
        let r = world.hand_state(hand).map_err(|e| e.to_string())?.clone();
        if on_reading(world, &r)?.is_break() || r.finger_done[FINGER] {
            break;
        }
    }
    Ok(())
}

/// How far above the object's top a palm facing down must be for the closing fingers'
/// inner links (9.5 mm thick, sweeping down to 42 mm below the palm by the time the pads
/// are parallel) to clear it, so that the pads meet the object's side [m].
pub const PALM_CLEARANCE: f64 = 0.055;

/// The height of a palm facing down over `object` standing on a table at `table` that
/// leaves the fingers' inner links clear of its top ([`PALM_CLEARANCE`]): the pads then
/// meet its side just below the top edge.
pub fn palm_height(object: &ObjectSpec, table: f64) -> f64 {
    let (lo, hi) = object.shape.geometry().aabb(&Isometry3::identity());
    table + (hi.z - lo.z) + PALM_CLEARANCE
}

/// A palm pose facing down (its approach axis along world −z) at (x, y, z).
fn palm_down(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    )
}

struct CloseResult {
    updates: u64,
    scored: Option<(SurfacePose, SurfacePose)>,
}

/// Where the palm is held: over the table, facing down (world x, y of the palm centre).
const PALM_XY: (f64, f64) = (0.7, 0.15);

/// One slow close of F3 on `object` turned `deg` about the vertical.
fn close(
    base: &WorldSpec,
    object: &ObjectSpec,
    deg: f64,
    seed: u64,
    model: &ProximityModel,
    refl: &Reflectivity,
) -> Result<CloseResult, String> {
    let kin = Bh8;
    let (mut world, hand_name) = world_against(base, object, deg, seed)?;
    let mut filter = BeliefFilter::new(model.grid, BeliefParams::default(), &model.table)
        .map_err(|e| e.to_string())?;
    let mut gate = StartGate::default();
    let mut scored = None;
    through_the_close(&mut world, &hand_name, |world, r| {
        if r.finger_done[FINGER] {
            return Ok(ControlFlow::Break(()));
        }
        let a = r.actuator_positions[FINGER];
        let raw: Readings = std::array::from_fn(|s| f64::from(r.proximity[FINGER][s]));
        let pad = world.robots()[0].palm_pose() * kin.pad_in_palm(FINGER, a, r.spread);
        let truth = true_surface(world, &pad);
        // Scored before anything touches: a touch would push the object (and pre-touch is
        // about the estimate a grasp acts on before contact).
        let touched = !world.state_truth().contacts.is_empty();
        if touched || truth.is_some_and(|t| t.d < EVALUATE_AT_GAP) {
            return Ok(ControlFlow::Break(()));
        }
        if !gate.admit(model, refl, &raw) {
            return Ok(ControlFlow::Continue(()));
        }
        filter
            .update(&model.table, &refl.normalise(&raw), &pad)
            .map_err(|e| e.to_string())?;
        let est = filter.estimate();
        if let (Some(now), Some(t)) = (filter.seen_now(&est.mean, &pad), truth) {
            scored = Some((now, t));
        }
        Ok(ControlFlow::Continue(()))
    })?;
    Ok(CloseResult {
        updates: filter.updates(),
        scored,
    })
}

/// The world of a trial: the palm held facing down at [`PALM_XY`], the object alone on the
/// table with its side against F3's pad at the parallel posture, turned `deg`; F3 commanded
/// to close slowly past it, the others open. Returns the world and the hand's name.
fn world_against(
    base: &WorldSpec,
    object: &ObjectSpec,
    deg: f64,
    seed: u64,
) -> Result<(World, String), String> {
    let mut spec = base.clone();
    spec.objects.clear();
    spec.agents.clear();
    let hand_name = spec
        .robots
        .first()
        .and_then(|r| r.hand.as_ref())
        .map(|h| h.name.clone())
        .ok_or_else(|| format!("the world `{}` has no robot with a hand", spec.name))?;
    let pad_in_palm = Bh8.pad_in_palm(FINGER, PARALLEL_AT, 0.0);
    let palm_goal = palm_down(PALM_XY.0, PALM_XY.1, palm_height(object, spec.table.height));
    let (joints, palm) = joints_for_palm(&spec, seed, &palm_goal)?;
    spec.robots[0].joints = joints;
    let pad = palm * pad_in_palm;
    spec.objects = vec![placed_against(object, &pad, deg, spec.table.height)?];
    let mut world = World::new(spec, seed).map_err(|e| e.to_string())?;
    let hand = world.hand_mut(&hand_name).map_err(|e| e.to_string())?;
    hand.set_speed_scale(SLOW);
    hand.command_actuators(&[0.0, 0.0, PARALLEL_AT + 0.3]);
    Ok((world, hand_name))
}

/// Arm joints that put the palm at `goal`, found by the simulated arm's own IK (a joint
/// move run to its end), and the palm pose they give.
fn joints_for_palm(
    spec: &WorldSpec,
    seed: u64,
    goal: &Isometry3<f64>,
) -> Result<(Vec<f64>, Isometry3<f64>), String> {
    let mut world = World::new(spec.clone(), seed).map_err(|e| e.to_string())?;
    let arm = spec.robots[0].name.clone();
    world
        .command_palm_pose_via_joints(&arm, *goal, 1.0)
        .map_err(|e| format!("the palm pose of the experiment is out of reach: {e}"))?;
    for _ in 0..20_000 {
        world.step(STEP).map_err(|e| e.to_string())?;
        if !world.robots()[0].arm.is_moving() {
            break;
        }
    }
    let robot = &world.robots()[0];
    Ok((robot.arm.joints().to_vec(), robot.palm_pose()))
}

/// The object standing on the table with its side against F3's pad (`pad`, at the
/// parallel posture), turned `deg` about the vertical.
fn placed_against(
    object: &ObjectSpec,
    pad: &Isometry3<f64>,
    deg: f64,
    table: f64,
) -> Result<ObjectSpec, String> {
    let mut o = object.clone();
    o.placement_noise = PlacementNoise::default();
    o.on_table = true;
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians());
    let local = Isometry3::from_parts(Translation3::identity(), yaw);
    let geometry = o.shape.geometry();
    // In the object's frame: cast from the finger's side, at the pad's height, towards it.
    let n = pad.rotation * Vector3::y();
    let u = Vector3::new(n.x, n.y, 0.0).normalize();
    let base_z = table - geometry.min_z(&local);
    let origin = Point3::new(0.0, 0.0, pad.translation.z - base_z) - u;
    let hit = geometry
        .cast_ray(&local, &origin, &u, 2.0)
        .ok_or_else(|| format!("`{}` has no side at the pad's height", o.name))?;
    let side = origin + u * hit.distance;
    let centre = pad.translation.vector - side.coords;
    o.pose.xyz = (centre.x, centre.y, 0.0);
    o.pose.rpy = (0.0, 0.0, deg.to_radians());
    Ok(o)
}

/// The surface pose under the pad centre: where the pad normal meets the object, and the
/// tangent plane there, in the pad frame.
fn true_surface(world: &World, pad: &Isometry3<f64>) -> Option<SurfacePose> {
    let object = world.objects().first()?;
    let n = pad.rotation * Vector3::y();
    let origin = Point3::from(pad.translation.vector);
    let hit = object.geometry.cast_ray(&object.pose, &origin, &n, 0.2)?;
    let p = pad.inverse() * (origin + n * hit.distance);
    let m = pad.rotation.inverse() * -hit.normal;
    SurfacePose::from_plane(&m, &p)
}

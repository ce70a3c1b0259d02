//! Barrett BH8 (000): three fingers, each a flexion motor driving the inner link with the
//! outer link coupled at a fixed ratio and a TorqueSwitch that lets the outer link keep
//! closing after the inner one is stopped (once the inner link presses with the clutch's
//! breakaway force, [`BREAKAWAY_FORCE`]); a spread motor turns fingers 1 and 2
//! symmetrically about their bases (0 to π); finger 3 does not spread. Each fingertip (outer
//! link) carries 4 optical proximity pairs (000 §III): sensors 1–3 in a triangle on the
//! finger face, sensor 4 tilted 45° towards the fingertip.
//!
//! Dimensions follow the BH8 kinematics [recall: BH8-series manual, A_w = 25 mm, A1 = 50 mm,
//! A2 = 70 mm, A3 = 50 mm plus fingertip, Φ2 = 2.46°, Φ3 = 42°], rounded; inner joint range
//! 0–140°, outer 0–48° relative, coupling 1/3.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::{ActuatorModel, FingerModel, HandKind, HandModel, LinkModel, SpreadCoupling};
use crate::sensors::proximity::{INSET, ProximityMount};

/// Distance of the flexion joints from the palm centre along x [m]: the spread axis at
/// A_w = 25 mm plus the knuckle A1 = 50 mm [recall: BH8 kinematics].
pub const KNUCKLE_X: f64 = 0.075;
/// Inner link length [m].
pub const INNER_LENGTH: f64 = 0.070;
/// Outer link length (to the fingertip) [m].
pub const OUTER_LENGTH: f64 = 0.058;
/// Finger half thickness [m].
pub const FINGER_RADIUS: f64 = 0.0095;
/// Inner joint range [rad] (0–140°).
pub const INNER_MAX: f64 = 140.0 * PI / 180.0;
/// Outer joint range relative to its built-in bend [rad] (0–48°).
pub const OUTER_MAX: f64 = 48.0 * PI / 180.0;
/// Outer link built-in bend Φ3 [rad] (42°).
pub const OUTER_BEND: f64 = 42.0 * PI / 180.0;
/// Inner link angle above the palm plane at zero flexion, Φ2 [rad] (2.46°).
pub const INNER_BEND: f64 = 2.46 * PI / 180.0;
/// Outer/inner coupling ratio while both move.
pub const OUTER_COUPLING: f64 = 1.0 / 3.0;
/// Normal force at an inner link's contact at which its TorqueSwitch slips [N]. Barrett
/// sets the threshold with the motor torque that closes the clutch when the finger opens
/// against its stop and publishes it only as a curve over the `OT` property; no source we
/// have gives the default's value. Assumed: a third of the drive's 15 N fingertip limit.
pub const BREAKAWAY_FORCE: f64 = 5.0;

fn finger(name: &'static str, base: Isometry3<f64>, spread: Option<SpreadCoupling>) -> FingerModel {
    let x = FINGER_RADIUS - INSET;
    let mount = |y: f64, z: f64, dir: Vector3<f64>| ProximityMount {
        link: 1,
        position: Vector3::new(x, y, z),
        direction: dir,
    };
    let tilted = Vector3::new(FRAC_PI_4.cos(), 0.0, FRAC_PI_4.sin());
    FingerModel {
        name,
        base,
        spread,
        // θ = 0 lays the inner link almost flat in the palm plane, pointing outwards.
        zero_angle: -(FRAC_PI_2 - INNER_BEND),
        links: vec![
            LinkModel {
                length: INNER_LENGTH,
                radius: FINGER_RADIUS,
                fixed_offset: 0.0,
                limit: (0.0, INNER_MAX),
                free_rate: 1.0,
                wrap_rate: 0.0,
                force_gain: 1.0,
            },
            LinkModel {
                length: OUTER_LENGTH,
                radius: FINGER_RADIUS,
                fixed_offset: OUTER_BEND,
                limit: (0.0, OUTER_MAX),
                free_rate: OUTER_COUPLING,
                wrap_rate: 1.0,
                force_gain: 1.0,
            },
        ],
        actuator: ActuatorModel {
            range: (0.0, INNER_MAX + OUTER_MAX),
            speed: 2.4,
            max_force: 15.0,
            stiffness: 5000.0,
            lever: 0.10,
            preload: 2.0,
            // Worm drives: a load on a finger cannot turn it back.
            backdrivable: false,
            breakaway: Some(BREAKAWAY_FORCE),
        },
        proximity: vec![
            mount(-0.006, 0.022, Vector3::x()),
            mount(0.006, 0.022, Vector3::x()),
            mount(0.0, 0.034, Vector3::x()),
            mount(0.0, 0.048, tilted),
        ],
        tendon: None,
        tactile: Vec::new(),
    }
}

/// The BH8 model.
pub fn model() -> HandModel {
    // Fingers 1 and 2 sit at +x and face −x (their local x, the inner side, is world −x);
    // finger 3 sits at −x facing +x.
    let facing_minus_x = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
    let f1 = Isometry3::from_parts(Translation3::new(KNUCKLE_X, 0.025, 0.0), facing_minus_x);
    let f2 = Isometry3::from_parts(Translation3::new(KNUCKLE_X, -0.025, 0.0), facing_minus_x);
    let f3 = Isometry3::translation(-KNUCKLE_X, 0.0, 0.0);
    HandModel {
        kind: HandKind::Bh8,
        fingers: vec![
            finger(
                "F1",
                f1,
                Some(SpreadCoupling {
                    pivot: Vector3::new(0.025, 0.025, 0.0),
                    sign: 1.0,
                    ratio: 1.0,
                }),
            ),
            finger(
                "F2",
                f2,
                Some(SpreadCoupling {
                    pivot: Vector3::new(0.025, -0.025, 0.0),
                    sign: -1.0,
                    ratio: 1.0,
                }),
            ),
            finger("F3", f3, None),
        ],
        palm_half: Vector3::new(0.045, 0.045, 0.02),
        mass: 1.18,
        com: Vector3::new(0.0, 0.0, -0.04),
        spread_range: (0.0, PI),
        spread_speed: 1.0,
        pad_friction: 0.5,
        reports_actuators: true,
    }
}

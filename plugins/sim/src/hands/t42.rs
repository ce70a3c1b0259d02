//! The hand of 002: two ReFlex fingers on a Yale OpenHand T42 base. Each finger: a proximal
//! pin joint with a torsion spring and a distal urethane flexure, one tendon driven by a
//! Dynamixel MX-28; **no joint sensors** (only the servo's own position). Eight TakkTile
//! cells per finger, five on the proximal and three on the distal link, 8 mm apart.
//! Grasping is open loop: 270° of actuator over 3.25 s at constant velocity (002 §5.1).
//!
//! The fingers are tendon-driven ([`super::tendon`]): their joints take the tendon's
//! equilibrium against the joint springs and whatever the links press on, and the servo
//! stalls at its torque limit. None of 002's estimator gains goes into this model: the
//! moment arms, springs and spool below are assumptions about the hardware (002 publishes
//! none of them), and `tendon experiment classify-gains` fits the gains on this hand as 002
//! fitted theirs.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::tendon::TendonModel;
use super::{ActuatorModel, FingerModel, HandKind, HandModel, LinkModel};
use crate::sensors::tactile::{self, TAKKTILE_CELL_AREA, TAKKTILE_PITCH};

/// Full open-loop actuator stroke [rad] (270°, 002).
pub const STROKE: f64 = 270.0 * PI / 180.0;
/// Open-loop closing time [s] (002).
pub const CLOSE_TIME: f64 = 3.25;
/// Proximal link length [m] [approximate ReFlex finger].
pub const PROXIMAL_LENGTH: f64 = 0.0625;
/// Distal link length [m].
pub const DISTAL_LENGTH: f64 = 0.045;
/// Each finger's proximal joint from the hand's centre line [m] [assumption].
pub const BASE_HALF_SPAN: f64 = 0.045;
/// The open fingers lean out by this much from the palm normal [rad] [assumption: 20°, so
/// that 002's largest object, the 102 mm coffee can, fits between the open pads].
pub const REST_ANGLE: f64 = -0.35;
/// The transmission [assumptions: moment arms 10 and 2.5 mm (a distal arm well under a
/// third of the proximal one, so that the finger closes proximal-first and wraps), springs
/// 0.02 and 0.05 N·m/rad, a 4 mm spool; a torque limit of 0.3 N·m, 12 % of the MX-28's
/// 2.5 N·m stall torque, which caps the tendon at 75 N; pad rubber 20 000 N/m].
pub const TENDON: TendonModel = TendonModel {
    moment_arms: [0.010, 0.0025],
    joint_stiffness: [0.02, 0.05],
    spool_radius: 0.004,
    torque_limit: 0.3,
    pad_stiffness: 20_000.0,
};

fn finger(name: &'static str, base: Isometry3<f64>) -> FingerModel {
    let mut cells = tactile::strip(0, 0.012, TAKKTILE_PITCH, 5, TAKKTILE_CELL_AREA);
    cells.extend(tactile::strip(
        1,
        0.010,
        TAKKTILE_PITCH,
        3,
        TAKKTILE_CELL_AREA,
    ));
    // What `free_joints` reports before anything is touched: the tendon's free motion.
    let [free_p, free_d] = TENDON.free_joints(TENDON.spool_radius);
    FingerModel {
        name,
        base,
        spread: None,
        zero_angle: REST_ANGLE,
        links: vec![
            LinkModel {
                length: PROXIMAL_LENGTH,
                radius: 0.009,
                fixed_offset: 0.0,
                limit: (0.0, 1.92),
                free_rate: free_p,
                wrap_rate: 0.0,
                force_gain: 1.0,
            },
            LinkModel {
                length: DISTAL_LENGTH,
                radius: 0.008,
                fixed_offset: 0.0,
                limit: (0.0, 1.6),
                free_rate: free_d,
                wrap_rate: TENDON.spool_radius / TENDON.moment_arms[1],
                force_gain: 1.0,
            },
        ],
        actuator: ActuatorModel {
            range: (0.0, STROKE),
            speed: STROKE / CLOSE_TIME,
            // The largest tendon tension over the proximal moment arm, at mid-link: the
            // scale a commanded effort is a fraction of.
            max_force: TENDON.torque_limit / TENDON.spool_radius * TENDON.moment_arms[0]
                / (PROXIMAL_LENGTH / 2.0),
            stiffness: TENDON.pad_stiffness,
            lever: 0.0,
            preload: 0.0,
            backdrivable: true,
            breakaway: None,
        },
        proximity: Vec::new(),
        tactile: cells,
        tendon: Some(TENDON),
    }
}

/// The two-finger hand of 002: left finger at −x, right at +x, facing each other.
pub fn model() -> HandModel {
    let facing_minus_x = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
    HandModel {
        kind: HandKind::T42,
        fingers: vec![
            finger("left", Isometry3::translation(-BASE_HALF_SPAN, 0.0, 0.0)),
            finger(
                "right",
                Isometry3::from_parts(Translation3::new(BASE_HALF_SPAN, 0.0, 0.0), facing_minus_x),
            ),
        ],
        palm_half: Vector3::new(0.08, 0.035, 0.02),
        mass: 0.45,
        com: Vector3::new(0.0, 0.0, -0.03),
        spread_range: (0.0, 0.0),
        spread_speed: 0.0,
        pad_friction: 1.0,
        reports_actuators: true,
    }
}

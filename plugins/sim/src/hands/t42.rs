//! The hand of 002: two ReFlex fingers on a Yale OpenHand T42 base. Each finger: a proximal
//! pin joint with a torsion spring and a distal urethane flexure, one tendon driven by a
//! Dynamixel MX-28; **no joint sensors** (only the servo's own position). Eight TakkTile
//! cells per finger, five on the proximal and three on the distal link, 8 mm apart.
//! Grasping is open loop: 270° of actuator over 3.25 s at constant velocity (002 §5.1).
//!
//! Transmission: the ratios of 002's kinematics estimator (§5.3.3): in free motion the
//! distal joint moves G_D1/G_P as fast as the proximal one, and G_D2/G_P once the proximal
//! link is stopped; left gains G_P = 3.58, G_D1 = 0.26, G_D2 = 5.29, right 3.38, 0.11, 5.06.
//! Proximal travel for the full 270° is about 100° [assumption].

use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::{ActuatorModel, FingerModel, HandKind, HandModel, LinkModel};
use crate::sensors::tactile::{self, TAKKTILE_CELL_AREA, TAKKTILE_PITCH};

/// Full open-loop actuator stroke [rad] (270°, 002).
pub const STROKE: f64 = 270.0 * PI / 180.0;
/// Open-loop closing time [s] (002).
pub const CLOSE_TIME: f64 = 3.25;
/// Proximal joint travel per actuator radian [assumption: 100° over the 270° stroke].
pub const PROXIMAL_RATE: f64 = 100.0 / 270.0;
/// Estimator gains (G_P, G_D1, G_D2) of the left finger (002).
pub const LEFT_GAINS: (f64, f64, f64) = (3.58, 0.26, 5.29);
/// Estimator gains of the right finger (002).
pub const RIGHT_GAINS: (f64, f64, f64) = (3.38, 0.11, 5.06);
/// Proximal link length [m] [approximate ReFlex finger].
pub const PROXIMAL_LENGTH: f64 = 0.0625;
/// Distal link length [m].
pub const DISTAL_LENGTH: f64 = 0.045;

fn finger(name: &'static str, base: Isometry3<f64>, gains: (f64, f64, f64)) -> FingerModel {
    let (gp, gd1, gd2) = gains;
    let mut cells = tactile::strip(0, 0.012, TAKKTILE_PITCH, 5, TAKKTILE_CELL_AREA);
    cells.extend(tactile::strip(
        1,
        0.010,
        TAKKTILE_PITCH,
        3,
        TAKKTILE_CELL_AREA,
    ));
    FingerModel {
        name,
        base,
        spread: None,
        zero_angle: 0.0,
        links: vec![
            LinkModel {
                length: PROXIMAL_LENGTH,
                radius: 0.009,
                fixed_offset: 0.0,
                limit: (0.0, 1.92),
                free_rate: PROXIMAL_RATE,
                wrap_rate: 0.0,
                force_gain: 1.0,
            },
            LinkModel {
                length: DISTAL_LENGTH,
                radius: 0.008,
                fixed_offset: 0.0,
                limit: (0.0, 1.6),
                free_rate: PROXIMAL_RATE * gd1 / gp,
                wrap_rate: PROXIMAL_RATE * gd2 / gp,
                force_gain: 0.6,
            },
        ],
        actuator: ActuatorModel {
            range: (0.0, STROKE),
            speed: STROKE / CLOSE_TIME,
            max_force: 8.0,
            stiffness: 2000.0,
            lever: 0.03,
            preload: 0.8,
            backdrivable: true,
            breakaway: None,
        },
        proximity: Vec::new(),
        tactile: cells,
    }
}

/// The two-finger hand of 002: left finger at −x, right at +x, facing each other.
pub fn model() -> HandModel {
    let facing_minus_x = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
    HandModel {
        kind: HandKind::T42,
        fingers: vec![
            finger("left", Isometry3::translation(-0.04, 0.0, 0.0), LEFT_GAINS),
            finger(
                "right",
                Isometry3::from_parts(Translation3::new(0.04, 0.0, 0.0), facing_minus_x),
                RIGHT_GAINS,
            ),
        ],
        palm_half: Vector3::new(0.05, 0.035, 0.02),
        mass: 0.45,
        com: Vector3::new(0.0, 0.0, -0.03),
        spread_range: (0.0, 0.0),
        spread_speed: 0.0,
        pad_friction: 1.0,
        reports_actuators: true,
    }
}

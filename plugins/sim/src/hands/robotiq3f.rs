//! Robotiq 3-Finger Adaptive Gripper (004): underactuated, three phalanges per finger, one
//! motor and one encoder per finger; finger A faces fingers B and C, whose lateral tilt
//! (scissor) never changed in 004 and is fixed here. In free motion the proximal phalanx
//! turns while the linkage keeps the distal one roughly parallel; when a phalanx is stopped
//! the distal ones wrap. Tactile layouts of 004: Robotiq pads on the intermediate and
//! distal phalanges (6 pads, 3×3 cells each; 004 reports 8–9 cells per pad), or the TakkTile
//! kit on the distal phalanges (3 sensors, 6 cells each).
//! Dimensions and ranges [recall: Robotiq 3F manual: phalanges ≈ 57/38/22 mm; joint 1
//! 0–70°, joint 2 0–90°, joint 3 −55–43°].

use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::{ActuatorModel, FingerModel, HandKind, HandModel, LinkModel};
use crate::sensors::tactile::{self, ROBOTIQ_CELL_AREA, ROBOTIQ_PAD_PITCH, TAKKTILE_CELL_AREA};
use crate::world_file::RobotiqPadsSpec;

/// Phalanx lengths [m].
pub const PHALANGES: [f64; 3] = [0.057, 0.038, 0.022];
/// TakkTile kit cell pitch on the distal phalanx [m].
pub const KIT_PITCH: f64 = 0.005;

fn finger(name: &'static str, base: Isometry3<f64>, pads: RobotiqPadsSpec) -> FingerModel {
    let tactile = match pads {
        RobotiqPadsSpec::RobotiqPads => {
            let mut c = tactile::grid(
                1,
                PHALANGES[1] / 2.0,
                ROBOTIQ_PAD_PITCH,
                3,
                3,
                ROBOTIQ_CELL_AREA,
            );
            c.extend(tactile::grid(
                2,
                PHALANGES[2] / 2.0 + 0.004,
                ROBOTIQ_PAD_PITCH,
                3,
                3,
                ROBOTIQ_CELL_AREA,
            ));
            c
        }
        RobotiqPadsSpec::TakkTileKit => tactile::grid(
            2,
            PHALANGES[2] / 2.0 + 0.004,
            KIT_PITCH,
            3,
            2,
            TAKKTILE_CELL_AREA,
        ),
        RobotiqPadsSpec::None => Vec::new(),
    };
    let link = |length: f64, limit: (f64, f64), free_rate: f64, wrap_rate: f64| LinkModel {
        length,
        radius: 0.011,
        fixed_offset: 0.0,
        limit,
        free_rate,
        wrap_rate,
        force_gain: 1.0,
    };
    FingerModel {
        name,
        base,
        spread: None,
        zero_angle: -0.1,
        links: vec![
            link(PHALANGES[0], (0.0, 70.0 * PI / 180.0), 1.0, 0.0),
            link(PHALANGES[1], (0.0, PI / 2.0), 0.0, 1.0),
            link(
                PHALANGES[2],
                (-55.0 * PI / 180.0, 43.0 * PI / 180.0),
                -0.7,
                0.6,
            ),
        ],
        actuator: ActuatorModel {
            range: (0.0, 2.6),
            speed: 2.0,
            max_force: 40.0,
            stiffness: 8000.0,
            lever: 0.05,
            preload: 3.0,
            backdrivable: true,
            breakaway: None,
        },
        proximity: Vec::new(),
        tactile,
        tendon: None,
    }
}

/// The Robotiq 3F model with a tactile layout.
pub fn model(pads: RobotiqPadsSpec) -> HandModel {
    let facing_minus_x = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
    HandModel {
        kind: HandKind::Robotiq3f,
        fingers: vec![
            finger("A", Isometry3::translation(-0.045, 0.0, 0.0), pads),
            finger(
                "B",
                Isometry3::from_parts(Translation3::new(0.045, 0.0365, 0.0), facing_minus_x),
                pads,
            ),
            finger(
                "C",
                Isometry3::from_parts(Translation3::new(0.045, -0.0365, 0.0), facing_minus_x),
                pads,
            ),
        ],
        palm_half: Vector3::new(0.055, 0.06, 0.025),
        mass: 2.3,
        com: Vector3::new(0.0, 0.0, -0.05),
        spread_range: (0.0, 0.0),
        spread_speed: 0.0,
        pad_friction: 0.7,
        reports_actuators: true,
    }
}

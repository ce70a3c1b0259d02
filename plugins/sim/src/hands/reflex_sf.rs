//! ReFlex SF (003): three tendon-driven fingers, one Dynamixel MX-28 each, driving the
//! proximal joint; the distal joint is passive (a flexure that wraps once the proximal link
//! stops); a shared pre-shape actuator turns fingers 1 and 2 (0 = aligned with finger 3,
//! π = both perpendicular to it). No tactile sensors in 003's configuration.
//! Dimensions [approximate, from the ReFlex SF CAD: proximal ≈ 70 mm, distal ≈ 50 mm].

use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::{ActuatorModel, FingerModel, HandKind, HandModel, LinkModel, SpreadCoupling};

/// Proximal link length [m].
pub const PROXIMAL_LENGTH: f64 = 0.070;
/// Distal link length [m].
pub const DISTAL_LENGTH: f64 = 0.050;
/// MX-28 no-load speed on the tendon spool, de-rated [rad/s].
pub const SERVO_SPEED: f64 = 3.0;

fn finger(name: &'static str, base: Isometry3<f64>, spread: Option<SpreadCoupling>) -> FingerModel {
    FingerModel {
        name,
        base,
        spread,
        // Open, the fingers splay slightly outwards [assumption], so a 60 mm object fits.
        zero_angle: -0.2,
        links: vec![
            LinkModel {
                length: PROXIMAL_LENGTH,
                radius: 0.01,
                fixed_offset: 0.0,
                limit: (0.0, 2.0),
                free_rate: 0.5,
                wrap_rate: 0.0,
                force_gain: 1.0,
            },
            LinkModel {
                length: DISTAL_LENGTH,
                radius: 0.009,
                fixed_offset: 0.0,
                limit: (0.0, 1.4),
                free_rate: 0.08,
                wrap_rate: 0.8,
                force_gain: 0.7,
            },
        ],
        actuator: ActuatorModel {
            range: (0.0, 5.0),
            speed: SERVO_SPEED,
            max_force: 12.0,
            stiffness: 3000.0,
            lever: 0.03,
            preload: 1.0,
            backdrivable: true,
            breakaway: None,
        },
        proximity: Vec::new(),
        tendon: None,
        tactile: Vec::new(),
    }
}

/// The ReFlex SF model.
pub fn model() -> HandModel {
    let facing_minus_x = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
    let p1 = Vector3::new(0.04, 0.025, 0.0);
    let p2 = Vector3::new(0.04, -0.025, 0.0);
    HandModel {
        kind: HandKind::ReflexSf,
        fingers: vec![
            finger(
                "finger1",
                Isometry3::from_parts(Translation3::from(p1), facing_minus_x),
                Some(SpreadCoupling {
                    pivot: p1,
                    sign: 1.0,
                    ratio: 0.5,
                }),
            ),
            finger(
                "finger2",
                Isometry3::from_parts(Translation3::from(p2), facing_minus_x),
                Some(SpreadCoupling {
                    pivot: p2,
                    sign: -1.0,
                    ratio: 0.5,
                }),
            ),
            finger("finger3", Isometry3::translation(-0.04, 0.0, 0.0), None),
        ],
        palm_half: Vector3::new(0.045, 0.045, 0.02),
        mass: 0.65,
        com: Vector3::new(0.0, 0.0, -0.03),
        spread_range: (0.0, PI),
        spread_speed: 2.0,
        pad_friction: 0.8,
        reports_actuators: true,
    }
}

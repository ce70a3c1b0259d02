//! Two ReFlex fingers on a Yale OpenHand T42 base (002), as the classification leaves know
//! them: the planar layout 002's kinematics estimator needs. Each finger has a proximal pin
//! joint and a distal flexure (a pin joint to the estimator, as in 002), five TakkTile
//! cells on the proximal link and three on the distal, 8 mm apart. Dimensions are those of
//! `tendon-sim`'s model of the hand (approximate ReFlex finger); a test keeps the two in
//! agreement.
//!
//! The estimator gains are not facts of the hand but fitted on it ([`fit_gains`]); the
//! layout takes them as an argument.
//!
//! [`fit_gains`]: crate::classify::kinematics::fit_gains

use nalgebra::Point2;

use crate::classify::kinematics::{FingerLayout, Gains, HandLayout, Thresholds};

/// Each finger's proximal joint sits this far from the hand's centre line (m).
pub const BASE_HALF_SPAN: f64 = 0.045;
/// The open fingers' lean from the palm normal, outwards negative (rad).
pub const REST_ANGLE: f64 = -0.35;
/// Proximal joint to distal joint (m).
pub const PROXIMAL_LENGTH: f64 = 0.0625;
/// Distal link length (m).
pub const DISTAL_LENGTH: f64 = 0.045;
/// Link axis to pad surface (m): each link's half thickness.
pub const PROXIMAL_PAD: f64 = 0.009;
pub const DISTAL_PAD: f64 = 0.008;
/// Joint ranges (rad).
pub const PROXIMAL_LIMIT: f64 = 1.92;
pub const DISTAL_LIMIT: f64 = 1.6;
/// The first proximal cell's and the first distal cell's distance from their joints (m),
/// and the cells' pitch.
pub const FIRST_PROXIMAL_CELL: f64 = 0.012;
pub const FIRST_DISTAL_CELL: f64 = 0.010;
pub const CELL_PITCH: f64 = 0.008;
/// Cells per link.
pub const PROXIMAL_CELLS: usize = 5;
pub const DISTAL_CELLS: usize = 3;

/// The hand with the left finger (actuator 1, cells 1–8) at −x and the right (actuator 2,
/// cells 9–16) at +x, and each finger's fitted gains.
pub fn layout(left: Gains, right: Gains) -> HandLayout {
    let finger = |x: f64, closes_towards: f64, gains: Gains| FingerLayout {
        base: Point2::new(x, 0.0),
        closes_towards,
        rest_angle: REST_ANGLE,
        proximal_length: PROXIMAL_LENGTH,
        proximal_limit: PROXIMAL_LIMIT,
        distal_limit: DISTAL_LIMIT,
        proximal_pad: PROXIMAL_PAD,
        distal_pad: DISTAL_PAD,
        proximal_cells: (0..PROXIMAL_CELLS)
            .map(|k| FIRST_PROXIMAL_CELL + CELL_PITCH * k as f64)
            .collect(),
        distal_cells: (0..DISTAL_CELLS)
            .map(|k| FIRST_DISTAL_CELL + CELL_PITCH * k as f64)
            .collect(),
        gains,
    };
    HandLayout {
        fingers: vec![
            finger(-BASE_HALF_SPAN, 1.0, left),
            finger(BASE_HALF_SPAN, -1.0, right),
        ],
    }
}

/// The parametric scheme's force thresholds for this hand's TakkTile cells (newtons):
/// a cell is in contact above 0.05 N (five times the cells' 0.01 N noise); a link's summed
/// force stops its joint above 0.2 N. 002 determined theirs experimentally and does not
/// publish them; these were chosen before any experiment ran.
pub const THRESHOLDS: Thresholds = Thresholds {
    contact: 0.05,
    proximal: 0.2,
    distal: 0.2,
};

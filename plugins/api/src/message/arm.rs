//! Arm state and command, in joint space and in Cartesian space.

use serde::{Deserialize, Serialize};

use super::JointStates;

/// A pose of the tool frame in the arm's base frame: position (m) and unit quaternion
/// `[x, y, z, w]` (the storage order of nalgebra's `Quaternion::coords`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CartesianPose {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

/// What an arm reports each cycle.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ArmState {
    pub joints: JointStates,
    /// The tool frame in the base frame, when the driver knows it.
    pub tool: Option<CartesianPose>,
    /// True while a commanded motion is still in progress.
    pub moving: bool,
}

/// What an arm can be told to do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ArmCommand {
    /// Move the joints to `positions` at most at `velocities` (one entry per joint).
    Joint {
        positions: Vec<f64>,
        velocities: Vec<f64>,
    },
    /// Move the tool to `pose` in a straight line at `speed_m_s`.
    Cartesian { pose: CartesianPose, speed_m_s: f64 },
    /// Stop where you are (always allowed).
    Stop,
}

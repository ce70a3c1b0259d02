//! Hand (gripper) state and command.

use serde::{Deserialize, Serialize};

/// Measured joint positions (rad or m), velocities (rad/s or m/s) and efforts (N·m or N),
/// one entry per joint.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointStates {
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub efforts: Vec<f64>,
}

/// Commanded joint motion: move each joint to `positions`, at most at `velocities` (speeds,
/// ≥ 0), applying at most `efforts` (≥ 0; for a hand this is the grip force it may exert).
/// All three vectors have one entry per joint.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTargets {
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub efforts: Vec<f64>,
}

/// The values of one sensor (strain gauge, proximity, tactile cell group, ...) of a hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorArray {
    /// Index into the description's sensors.
    pub sensor: u32,
    pub values: Vec<f64>,
}

/// What a hand reports each cycle.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct HandState {
    pub joints: JointStates,
    pub sensors: Vec<SensorArray>,
    /// True while a commanded motion is still in progress.
    pub moving: bool,
}

/// What a hand can be told to do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum HandCommand {
    /// Move the joints to targets.
    Move(JointTargets),
    /// Stop where you are (always allowed).
    Stop,
}

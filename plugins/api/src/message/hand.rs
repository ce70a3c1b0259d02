//! Hand (gripper) state and command.

use serde::{Deserialize, Serialize};

use crate::GraspMode;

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

/// What a hand reports each cycle. `joints` are its actuators (the description's `joints`);
/// the mechanism's other joints it measures come in `linkage`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandState {
    pub joints: JointStates,
    pub sensors: Vec<SensorArray>,
    /// True while a commanded motion is still in progress.
    pub moving: bool,
    /// The positions of the linkage joints the device measures (those the description's
    /// `linkage` marks `measured`), in linkage order; empty when it measures none.
    pub linkage: Vec<f64>,
    /// Whether the hand is activated; a hand that needs no activation
    /// (`DeviceDescription::needs_activation` false) always is.
    pub activated: bool,
    /// The grasp mode it is in; `None` for a hand of one fixed mode.
    pub mode: Option<GraspMode>,
    /// What each finger found, one per finger of the description (a Robotiq's object
    /// detection); empty when the hand does not say.
    pub contact: Vec<FingerContact>,
}

impl Default for HandState {
    /// No joints, no sensors, at rest, activated, of one fixed mode, no contact reported.
    fn default() -> Self {
        HandState {
            joints: JointStates::default(),
            sensors: Vec::new(),
            moving: false,
            linkage: Vec::new(),
            activated: true,
            mode: None,
            contact: Vec::new(),
        }
    }
}

/// What a finger found on its way to its target, as the hand itself detects it (a Robotiq's
/// `gDTA`..`gDTC`): from the motor's current and position, not from a model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FingerContact {
    /// On its way, nothing found yet.
    Moving,
    /// Stopped by an object while opening.
    StoppedOpening,
    /// Stopped by an object while closing: it holds something.
    StoppedClosing,
    /// At its target: nothing found on the way.
    AtTarget,
}

/// What a hand can be told to do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum HandCommand {
    /// Move the joints to targets.
    Move(JointTargets),
    /// Activate the hand (a Robotiq's `rACT`): it moves its fingers through their range to
    /// find them, so the watchdog watches it like any motion. For a hand that
    /// `needs_activation`; others refuse it.
    Activate,
    /// Set the fingers out for `GraspMode` (moves the spread or scissor axis the hand's own
    /// way); one of the modes the description lists.
    SetMode(GraspMode),
    /// Stop where you are (always allowed).
    Stop,
}

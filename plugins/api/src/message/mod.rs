//! The messages devices exchange with tendon: one state and one command type per device kind,
//! gathered into [`DeviceState`] and [`DeviceCommand`] so the host can route them without
//! knowing the kind in advance. All quantities are SI (m, rad, N, N·m, s).
//!
//! Joint vectors are indexed like [`DeviceDescription::joints`](crate::DeviceDescription),
//! sensor vectors like its `sensors`.

mod arm;
mod hand;
mod reading;
mod sensor;

pub use arm::{ArmCommand, ArmState, CartesianPose, TrajectoryPoint};
pub use hand::{FingerContact, HandCommand, HandState, JointStates, JointTargets, SensorArray};
pub use reading::{Reading, ReadingCounter};
pub use sensor::{MotionCounts, ProximityReading, SensorCommand, TactileFrame, Wrench};

use serde::{Deserialize, Serialize};

use crate::DeviceKind;

/// What one device measured in one sample (its [`Reading`] says when and which).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DeviceState {
    Hand(HandState),
    Arm(ArmState),
    Wrench(Wrench),
    Motion(MotionCounts),
    Proximity(ProximityReading),
    Tactile(TactileFrame),
}

impl DeviceState {
    /// The kind of device this state comes from.
    pub fn kind(&self) -> DeviceKind {
        match self {
            DeviceState::Hand(_) => DeviceKind::Hand,
            DeviceState::Arm(_) => DeviceKind::Arm,
            DeviceState::Wrench(_) => DeviceKind::Wrench,
            DeviceState::Motion(_) => DeviceKind::Motion,
            DeviceState::Proximity(_) => DeviceKind::Proximity,
            DeviceState::Tactile(_) => DeviceKind::Tactile,
        }
    }

    /// True while the device is executing a motion; the host's watchdog watches exactly this.
    /// Sensors never move.
    pub fn is_moving(&self) -> bool {
        match self {
            DeviceState::Hand(hand) => hand.moving,
            DeviceState::Arm(arm) => arm.moving,
            _ => false,
        }
    }
}

/// A command for one device: hands and arms move; sensors (and a hand's own sensor arrays)
/// take sensor commands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DeviceCommand {
    Hand(HandCommand),
    Arm(ArmCommand),
    Sensor(SensorCommand),
    /// Clears a fault the device reported as recoverable
    /// ([`ErrorKind::Recoverable`](crate::ErrorKind)), once its cause is gone: a UR's
    /// unlock of a protective stop, a Robotiq's re-activation. Moves nothing.
    ResetFault,
}

impl DeviceCommand {
    /// What the command is for, in messages: "hand", "arm" or "sensor".
    pub fn kind_name(&self) -> &'static str {
        match self {
            DeviceCommand::Hand(_) => "hand",
            DeviceCommand::Arm(_) => "arm",
            DeviceCommand::Sensor(_) => "sensor",
            DeviceCommand::ResetFault => "fault reset",
        }
    }

    /// Whether a device of `kind` can take the command: a hand's or an arm's for that kind;
    /// a sensor command for any device with sensors to tare (every kind but an arm and a
    /// motion sensor, whose counts are relative already).
    pub fn fits(&self, kind: DeviceKind) -> bool {
        match self {
            DeviceCommand::Hand(_) => kind == DeviceKind::Hand,
            DeviceCommand::Arm(_) => kind == DeviceKind::Arm,
            DeviceCommand::Sensor(_) => !matches!(kind, DeviceKind::Arm | DeviceKind::Motion),
            DeviceCommand::ResetFault => true,
        }
    }

    /// True for `Stop`: the host executes it through [`Driver::stop`](crate::Driver::stop),
    /// the driver's safe-state routine, rather than `write`.
    pub fn is_stop(&self) -> bool {
        matches!(
            self,
            DeviceCommand::Hand(HandCommand::Stop) | DeviceCommand::Arm(ArmCommand::Stop)
        )
    }
}

//! Sensor readings: force/torque, motion counts, proximity, tactile.

use serde::{Deserialize, Serialize};

/// A force (N) and torque (N·m) in the sensor frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

/// Motion-sensor displacement counts since the previous sample. Velocities and
/// accelerations come from the sample's device time ([`Reading`](crate::Reading)), not from
/// when the host read it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MotionCounts {
    pub dx: i32,
    pub dy: i32,
    /// Surface quality if the sensor reports one (low means lifted or out of range).
    pub surface_quality: Option<u8>,
}

/// One value per proximity sensor (m, or the sensor's raw units when uncalibrated), indexed
/// like the description's sensors.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ProximityReading {
    pub values: Vec<f64>,
}

/// One frame of a tactile array: cell values laid out as the description's
/// [`CellLayout`](crate::CellLayout) for `sensor` says.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TactileFrame {
    /// Index into the description's sensors.
    pub sensor: u32,
    pub cells: Vec<f64>,
}

/// A command for a device's sensors. None moves anything, so the safety envelope has nothing
/// to check in one; a driver whose device cannot do it refuses it
/// ([`DriverError::rejected`](crate::DriverError::rejected)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SensorCommand {
    /// Zero the sensor at its present reading (an F/T's bias, a tactile array's baseline):
    /// readings from the next one on are relative to it.
    Tare,
    /// Drop the tare: readings are absolute again.
    ClearTare,
    /// Use the device's calibration number `n` (a Net F/T holds up to 16).
    SelectCalibration(u32),
}

//! The driver trait a plugin author implements: safe Rust, no FFI in sight. The
//! [`export_plugin!`](crate::export_plugin) macro turns implementations into the C ABI.

use std::{ffi::CStr, sync::Arc};

use serde::{Deserialize, Serialize, de::DeserializeOwned};

use crate::{DeviceCommand, DeviceDescription, DeviceKind, Reading};

/// A device driver.
///
/// Lifecycle, as the tendon driver host runs it, one call at a time, on the device's own I/O
/// thread (a device of a lock-step simulation also on the thread that steps the world):
/// `open(config)` → `start()` → (`write(cmd)`* `read(readings)`)* at the rig's rate → `stop()` →
/// drop. `stop()` is also how the host brings the device to its safe state (watchdog, fault,
/// halt): it must be idempotent, and reads and writes may follow it. Every command a driver
/// receives has already passed the rig's safety envelope.
///
/// Any `Err` from `start`, `read` or `write` marks the device faulted with the error's message
/// (a driver that reports a fault); a panic does the same. Two exceptions: a
/// [`DriverError::rejected`] from `write`: the device refused that one command (a goal the
/// controller cannot reach, a mode it is not in) and stays healthy; the leaf that sent it
/// fails with the driver's reason. And a [`DriverError::recoverable`] from `read` or `write`:
/// the device reports a fault it can be reset from, with its code; the host stops it and
/// holds it, still reading, until a [`DeviceCommand::ResetFault`] that `write` accepts. A call that does not return within the rig's call timeout
/// marks the device faulted and its thread is abandoned; the host then halts the device
/// through its [`EmergencyStop`], if it has one — so return promptly, and do blocking I/O with
/// timeouts.
pub trait Driver: Send + Sized + 'static {
    /// The name rigs use for this driver, e.g. `c"sim-gripper"`.
    const NAME: &'static CStr;
    /// The kind of device it drives.
    const KIND: DeviceKind;
    /// A human-readable description of the config, in RON shape, shown to users when their
    /// config does not fit, e.g. `c"(fingers: u32, max_aperture_m: f64)"`. A top-level
    /// field typed `Path` (`c"(calibration: Path, rate: f64)"`) is a file path: the host
    /// joins a relative one to the rig file's directory before `open`, so a rig works from
    /// any working directory.
    const CONFIG_SCHEMA: &'static CStr;
    /// The driver's configuration, deserialised from the rig file's `config: (...)` with ron.
    /// Its serde shape is the config schema that the host checks before opening anything.
    type Config: DeserializeOwned;

    /// Connects to the device (or, for a simulated one, builds it). Must not move anything.
    fn open(config: Self::Config) -> Result<Self, DriverError>;
    /// Starts I/O: enables the device so that reads return fresh data.
    fn start(&mut self) -> Result<(), DriverError>;
    /// Appends to `readings` (empty on entry) every sample the device took since the
    /// previous call, oldest first, each exactly once. Called once per cycle at the rig's
    /// rate. A hand or an arm delivers at least one, its state now: the host's watchdog and
    /// envelope work from it. A sensor that streams faster than it is read delivers the whole
    /// batch (a 7 kHz F/T read at 1 kHz: about seven), and none when nothing new came (never
    /// repeat a sample to fill a cycle). The host refuses, by faulting the device, a reading
    /// whose device sequence does not increase or whose device time goes back.
    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError>;
    /// Executes a command that has passed the safety envelope. `Stop` commands do not come
    /// here: the host calls [`Driver::stop`] for them. An arm driver passes on the speed and
    /// acceleration each command states (the envelope checked those, not the controller's
    /// defaults), and refuses with [`DriverError::rejected`] a mode its device does not
    /// have (a servo stream on a controller without one).
    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError>;
    /// Brings the device to its safe state: motion halted. Idempotent. The host calls it for a
    /// `Stop` command, a halt, a watchdog trip, after a fault, and at shutdown.
    fn stop(&mut self) -> Result<(), DriverError>;
    /// Describes the device: joints and their limits, geometry, sensor layouts, rates.
    fn describe(&self) -> DeviceDescription;
    /// A way to halt the device from another thread while one of this driver's calls is
    /// blocked (see [`EmergencyStop`]). Asked once, right after `open`. `None`, the default,
    /// means there is none: a hung call then leaves the motion to the hardware's own
    /// protections, and the host says so when it faults the device.
    fn emergency_stop(&self) -> Option<Arc<dyn EmergencyStop>> {
        None
    }
}

/// Halting a device without its driver's I/O thread, which may be blocked in a call: over a
/// second connection (the UR dashboard's `stop`, a CAN broadcast to the pucks, a Modbus
/// write on a fresh socket), or by cutting the command stream the controller times out on.
/// The host calls these from its own threads, concurrently with whatever call is blocked, and
/// only while the driver is open.
pub trait EmergencyStop: Send + Sync + 'static {
    /// Halts the device's motion. Returns promptly; idempotent.
    fn halt(&self) -> Result<(), DriverError>;
    /// Whether the device is at rest now, measured without the blocked call (e.g. the
    /// controller's own joint speeds over the second connection); `None` if it cannot tell.
    fn at_rest(&self) -> Result<Option<bool>, DriverError>;
}

/// An error a driver reports; its message is what the user sees on the faulted device, or,
/// for a rejection, what the leaf that sent the command fails with.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
#[error("{message}")]
pub struct DriverError {
    pub message: String,
    pub kind: ErrorKind,
    /// The device's own fault code, where it gives one (a Robotiq's gFLT, a UR's safety
    /// mode, a Dynamixel's error byte).
    pub code: Option<u32>,
}

/// What a driver's error means for its device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ErrorKind {
    /// The device is faulted: it takes no more commands.
    Fault,
    /// `write` only: the device refused this one command and is otherwise fine. From any
    /// other call it counts as a fault.
    Rejected,
    /// `read` or `write` only: the device reports a fault it can be reset from (a protective
    /// stop, an overload, a lost activation). The host brings it to its safe state and holds
    /// it there, taking only `Stop` and `ResetFault`, until a `ResetFault` the driver accepts.
    /// From any other call it counts as a fault.
    Recoverable,
}

impl DriverError {
    /// A fault: the device takes no more commands.
    pub fn new(message: impl Into<String>) -> Self {
        DriverError {
            message: message.into(),
            kind: ErrorKind::Fault,
            code: None,
        }
    }

    /// A fault the device can be reset from, with its fault `code` if it gives one.
    pub fn recoverable(code: Option<u32>, message: impl Into<String>) -> Self {
        DriverError {
            message: message.into(),
            kind: ErrorKind::Recoverable,
            code,
        }
    }

    /// A refusal of the one command `write` was given; the device stays healthy.
    pub fn rejected(message: impl Into<String>) -> Self {
        DriverError {
            message: message.into(),
            kind: ErrorKind::Rejected,
            code: None,
        }
    }
}

impl From<String> for DriverError {
    fn from(message: String) -> Self {
        DriverError::new(message)
    }
}

impl From<&str> for DriverError {
    fn from(message: &str) -> Self {
        DriverError::new(message)
    }
}

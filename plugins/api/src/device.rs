//! What a device is: its kind, and the description a driver gives of it (joints and their
//! limits, finger geometry, sensor layouts, rates).
//!
//! The description is what the driver knows about its hardware; the rig file's limits are what
//! the lab allows. The host enforces the rig's limits; descriptions feed geometry to the leaves.

use std::{fmt, str::FromStr};

use serde::{Deserialize, Serialize};

/// The kinds of device tendon drives. A tree names devices by kind (`"hand"`, `"arm"`, ...),
/// a rig declares each device's kind, and each driver declares the kind it drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeviceKind {
    /// A gripper or multi-fingered hand: joints, fingers, maybe per-finger sensors.
    Hand,
    /// A manipulator arm: joints and a tool frame.
    Arm,
    /// A six-axis force/torque sensor.
    Wrench,
    /// An optical motion sensor (a mouse sensor in the palm): counts with timestamps.
    Motion,
    /// Proximity (pretouch) sensors.
    Proximity,
    /// Tactile arrays.
    Tactile,
}

impl DeviceKind {
    /// Every kind, in declaration order.
    pub const ALL: [DeviceKind; 6] = [
        DeviceKind::Hand,
        DeviceKind::Arm,
        DeviceKind::Wrench,
        DeviceKind::Motion,
        DeviceKind::Proximity,
        DeviceKind::Tactile,
    ];

    /// The kind's name as written in tree and rig files.
    pub const fn as_str(self) -> &'static str {
        match self {
            DeviceKind::Hand => "hand",
            DeviceKind::Arm => "arm",
            DeviceKind::Wrench => "wrench",
            DeviceKind::Motion => "motion",
            DeviceKind::Proximity => "proximity",
            DeviceKind::Tactile => "tactile",
        }
    }

    /// True for the kinds that take commands (and so need limits): hands and arms.
    pub const fn takes_commands(self) -> bool {
        matches!(self, DeviceKind::Hand | DeviceKind::Arm)
    }

    /// The kind's name as a C string, for the plugin declaration.
    pub const fn as_c_str(self) -> &'static std::ffi::CStr {
        match self {
            DeviceKind::Hand => c"hand",
            DeviceKind::Arm => c"arm",
            DeviceKind::Wrench => c"wrench",
            DeviceKind::Motion => c"motion",
            DeviceKind::Proximity => c"proximity",
            DeviceKind::Tactile => c"tactile",
        }
    }
}

impl fmt::Display for DeviceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A name that is not a device kind.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown device kind `{0}` (expected one of: hand, arm, wrench, motion, proximity, tactile)"
)]
pub struct UnknownDeviceKind(pub String);

impl FromStr for DeviceKind {
    type Err = UnknownDeviceKind;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        DeviceKind::ALL
            .into_iter()
            .find(|kind| kind.as_str() == s)
            .ok_or_else(|| UnknownDeviceKind(s.to_string()))
    }
}

/// Everything a driver can say about its device.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeviceDescription {
    pub kind: DeviceKind,
    /// Vendor model, e.g. "BH8-280" or "sim-gripper".
    pub model: String,
    /// Joints in the order of every joint vector in states and commands.
    pub joints: Vec<JointDescription>,
    /// Finger geometry (hands only).
    pub fingers: Vec<FingerGeometry>,
    /// Sensors in the order of every sensor array in states.
    pub sensors: Vec<SensorLayout>,
    /// The rates the device supports, in Hz.
    pub rates: Rates,
    /// An arm's kinematics, when the driver knows them: the host checks the tool path of a
    /// joint command against the rig's workspace box, and the joint path of a Cartesian
    /// command against the joint limits, with them.
    pub kinematics: Option<ArmKinematics>,
    /// A hand's open shape, as spheres in its palm (tool) frame, z out of the palm, that
    /// together hold the palm and every finger at every spread while the hand is open: what a
    /// leaf checks its approach's clearance with, whatever hand the rig has. Empty for arms and
    /// sensors (and for a hand whose driver does not know it: leaves then ask for its reach).
    pub open_envelope: Vec<EnvelopeSphere>,
}

/// One sphere of a hand's open envelope (see [`DeviceDescription::open_envelope`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeSphere {
    /// Centre in the palm frame (m).
    pub centre: [f64; 3],
    pub radius_m: f64,
}

/// A serial arm of revolute joints in standard (distal) Denavit–Hartenberg form: joint `i`
/// moves link `i` by `Rz(q_i + theta_offset) Tz(d) Tx(a) Rx(alpha)`. The tool pose is
/// `base · T_1(q_1) ⋯ T_n(q_n) · tool`, in the frame the arm's tool poses are reported and
/// commanded in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmKinematics {
    /// One per joint, in the joint order.
    pub links: Vec<DhLink>,
    /// The chain's base in the tool poses' frame (the mount; identity for a real arm's base
    /// frame).
    pub base: crate::CartesianPose,
    /// The tool frame in the last link's frame (the flange to the tool centre point).
    pub tool: crate::CartesianPose,
}

/// One standard DH link (m, rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DhLink {
    pub a_m: f64,
    pub alpha_rad: f64,
    pub d_m: f64,
    pub theta_offset_rad: f64,
}

/// One joint and the hardware's own limits on it (SI units: rad or m, rad/s or m/s; efforts in
/// [`JointDescription::effort_unit`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointDescription {
    pub name: String,
    pub min_position: f64,
    pub max_position: f64,
    pub max_velocity: f64,
    /// The fastest acceleration the hardware allows (rad/s² or m/s²); 0 if it gives none.
    pub max_acceleration: f64,
    /// The largest effort the joint takes, in its `effort_unit`.
    pub max_effort: f64,
    /// What the joint's efforts (commanded and measured) are.
    pub effort_unit: EffortUnit,
}

/// The unit of a joint's efforts. A hand's grip-force limit is in newtons at the fingertip;
/// the host refers a torque to the fingertip to check it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EffortUnit {
    /// A force (N): a prismatic joint's, or a finger drive commanded by the force it presses
    /// at its fingertip (Robotiq's force setting, a tendon's pull referred to the tip).
    Newton,
    /// A torque (N·m): a revolute joint's. For a finger joint, the force it presses at the
    /// fingertip is the torque over the finger's links from that joint outward (the extended
    /// finger's tip; a contact nearer the joint presses harder, as on every hand whose grip
    /// is specified at the fingertip).
    NewtonMetre,
}

impl EffortUnit {
    /// The unit's symbol, for messages.
    pub const fn symbol(self) -> &'static str {
        match self {
            EffortUnit::Newton => "N",
            EffortUnit::NewtonMetre => "N·m",
        }
    }
}

/// A finger's kinematic chain: which joints move it and its link lengths (m), base first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FingerGeometry {
    pub name: String,
    /// Indices into [`DeviceDescription::joints`].
    pub joints: Vec<usize>,
    pub link_lengths_m: Vec<f64>,
}

/// Where a sensor sits and how its values are laid out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorLayout {
    pub name: String,
    /// The link or frame the sensor is mounted on, e.g. "finger_1_distal" or "palm".
    pub mounted_on: String,
    pub cells: CellLayout,
}

/// The arrangement of a sensor's values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum CellLayout {
    /// One value.
    Single,
    /// A row-major grid of `rows × cols` cells of `pitch_m` spacing (tactile arrays).
    Grid { rows: u32, cols: u32, pitch_m: f64 },
    /// Cells at explicit positions (m) in the mounting frame.
    Points(Vec<[f64; 3]>),
}

impl CellLayout {
    /// Number of values a reading of this layout carries.
    pub fn len(&self) -> usize {
        match self {
            CellLayout::Single => 1,
            CellLayout::Grid { rows, cols, .. } => (*rows as usize) * (*cols as usize),
            CellLayout::Points(points) => points.len(),
        }
    }

    /// True when the layout has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The I/O rates a device supports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rates {
    /// The rate the driver runs at unless the rig says otherwise (Hz).
    pub default_hz: f64,
    /// The fastest rate the device supports (Hz).
    pub max_hz: f64,
    /// How often the device itself takes samples when it streams faster than it is read (a
    /// Net F/T's RDT at up to 7 kHz, read at 1 kHz in batches); `None`: one sample per read.
    /// The host sizes its sample queue from it.
    pub sample_hz: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_names_round_trip_through_from_str() {
        for kind in DeviceKind::ALL {
            assert_eq!(kind.as_str().parse::<DeviceKind>(), Ok(kind));
            assert_eq!(kind.as_c_str().to_str().unwrap(), kind.as_str());
        }
        let err = "gripper".parse::<DeviceKind>().unwrap_err();
        assert!(err.to_string().contains("unknown device kind `gripper`"));
    }

    #[test]
    fn kinds_are_written_in_lower_case_in_ron() {
        assert_eq!(ron::to_string(&DeviceKind::Hand).unwrap(), "hand");
        assert_eq!(
            ron::from_str::<DeviceKind>("proximity").unwrap(),
            DeviceKind::Proximity
        );
    }
}

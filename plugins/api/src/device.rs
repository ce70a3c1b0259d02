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
    /// A hand's mechanism joints where they are not its actuators: `joints` are what is
    /// commanded and reported (the actuator space); an underactuated or coupled hand moves
    /// more joints than it has actuators (a BH8's three flexion motors and its spread move
    /// eight joints), and `linkage` names each of those joints, the actuator that drives it
    /// and how. Empty when every joint is an actuator (an arm, a parallel gripper).
    pub linkage: Vec<LinkageJoint>,
    /// The grasp modes a hand can be put in ([`HandCommand::SetMode`](crate::HandCommand));
    /// empty for a hand of one fixed mode.
    pub grasp_modes: Vec<GraspMode>,
    /// Whether the hand must be activated ([`HandCommand::Activate`](crate::HandCommand))
    /// before it moves (a Robotiq after power-up or a fault); its state says when it is.
    pub needs_activation: bool,
}

impl DeviceDescription {
    /// A description of a `kind` device with nothing in it yet, for drivers to fill in.
    pub fn new(kind: DeviceKind, model: impl Into<String>, rates: Rates) -> DeviceDescription {
        DeviceDescription {
            kind,
            model: model.into(),
            joints: Vec::new(),
            fingers: Vec::new(),
            sensors: Vec::new(),
            rates,
            kinematics: None,
            open_envelope: Vec::new(),
            linkage: Vec::new(),
            grasp_modes: Vec::new(),
            needs_activation: false,
        }
    }

    /// The first joint that plays `role`, by index: how a leaf finds a hand's spread or a
    /// gripper's aperture without knowing the hand.
    pub fn joint_with_role(&self, role: JointRole) -> Option<usize> {
        self.joints.iter().position(|j| j.role == role)
    }

    /// The actuator that closes finger `finger`: its first joint of role
    /// [`JointRole::Flexion`].
    pub fn flexion_of(&self, finger: usize) -> Option<usize> {
        self.fingers.get(finger)?.joints.iter().copied().find(|&j| {
            self.joints
                .get(j)
                .is_some_and(|j| j.role == JointRole::Flexion)
        })
    }

    /// The sensor (index into `sensors`) of `role` on finger `finger`.
    pub fn sensor_on(&self, finger: usize, role: SensorRole) -> Option<usize> {
        self.sensors
            .iter()
            .position(|s| s.role == role && s.finger == Some(finger as u32))
    }

    /// How many linkage joints the device measures: the length of every
    /// [`HandState::linkage`](crate::HandState).
    pub fn measured_linkage(&self) -> usize {
        self.linkage.iter().filter(|j| j.measured).count()
    }

    /// What makes the description inconsistent, if anything: an index that points nowhere,
    /// a range the wrong way round, an envelope sphere of no size. The host refuses to run
    /// a device whose driver describes it so.
    pub fn problem(&self) -> Option<String> {
        let joints = self.joints.len();
        for j in &self.joints {
            if !(j.min_position <= j.max_position) {
                return Some(format!(
                    "joint `{}` has the range [{}, {}]",
                    j.name, j.min_position, j.max_position
                ));
            }
        }
        for f in &self.fingers {
            if let Some(j) = f.joints.iter().find(|&&j| j >= joints) {
                return Some(format!("finger `{}` names joint {j} of {joints}", f.name));
            }
        }
        let fingers = self.fingers.len();
        for s in &self.sensors {
            if let Some(f) = s.finger.filter(|&f| f as usize >= fingers) {
                return Some(format!("sensor `{}` is on finger {f} of {fingers}", s.name));
            }
        }
        for l in &self.linkage {
            if l.actuator as usize >= joints {
                return Some(format!(
                    "linkage joint `{}` is driven by joint {} of {joints}",
                    l.name, l.actuator
                ));
            }
            if let Some(f) = l.finger.filter(|&f| f as usize >= fingers) {
                return Some(format!(
                    "linkage joint `{}` is on finger {f} of {fingers}",
                    l.name
                ));
            }
            if !(l.min_position <= l.max_position) || !l.free_ratio.is_finite() {
                return Some(format!(
                    "linkage joint `{}` has the range [{}, {}] and ratio {}",
                    l.name, l.min_position, l.max_position, l.free_ratio
                ));
            }
        }
        if let Some(s) = self.open_envelope.iter().find(|s| {
            !(s.radius_m.is_finite() && s.radius_m > 0.0) || !s.centre.iter().all(|c| c.is_finite())
        }) {
            return Some(format!(
                "an open-envelope sphere {s:?} is not a finite sphere"
            ));
        }
        None
    }
}

/// What a joint does, so that leaves find a hand's channels by role rather than by position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum JointRole {
    /// Closes a finger: its actuator (the finger whose [`FingerGeometry::joints`] name it),
    /// or a joint of its chain (in [`DeviceDescription::linkage`]).
    Flexion,
    /// Turns fingers about the palm normal (a BH8's spread, a Robotiq's scissor axis).
    Spread,
    /// Opens and closes a parallel gripper's jaws.
    Aperture,
    /// A joint of an arm's serial chain.
    Arm,
}

/// One joint of a hand's mechanism that is not an actuator (see
/// [`DeviceDescription::linkage`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkageJoint {
    pub name: String,
    pub role: JointRole,
    /// The finger it belongs to (index into `fingers`), if any.
    pub finger: Option<u32>,
    /// The actuator (index into `joints`) that drives it.
    pub actuator: u32,
    /// How far it turns per unit of its actuator while the finger moves freely (a BH8's
    /// outer link: 1/3); once a link is stopped the mechanism decides (a TorqueSwitch, an
    /// underactuated finger's wrap), which is why a measured joint is worth reporting.
    pub free_ratio: f64,
    pub min_position: f64,
    pub max_position: f64,
    /// Whether the device measures it (an encoder on the joint): the measured joints'
    /// positions come in [`HandState::linkage`](crate::HandState), in linkage order.
    pub measured: bool,
}

/// A hand's grasp mode: how its fingers are set out before it closes (a Robotiq 3-finger's
/// scissor configuration).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum GraspMode {
    /// The fingers B and C side by side, facing A (power and fingertip grasps).
    Basic,
    /// B and C close together, for small objects between the fingertips.
    Pinch,
    /// B and C spread wide, for long or wide objects.
    Wide,
    /// B and C close on each other, A still: a scissor grasp of thin objects.
    Scissor,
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
    /// What the joint does (see [`JointRole`]).
    pub role: JointRole,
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
    /// What it senses, so leaves find it by role rather than by position.
    pub role: SensorRole,
    /// The finger it is on (index into `fingers`), if any.
    pub finger: Option<u32>,
    pub cells: CellLayout,
}

/// What a sensor senses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SensorRole {
    /// Optical proximity (pre-touch): distance to a surface before contact.
    Proximity,
    /// Tactile cells: pressure at contact.
    Tactile,
    /// Strain gauges of a finger drive: the torque it bears.
    Strain,
    /// A six-axis force/torque sensor.
    Wrench,
    /// Optical motion counts.
    Motion,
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

    /// A two-finger hand: each finger's actuator, then a spread; a proximity array on the
    /// second finger; each finger's outer joint coupled to its actuator.
    fn two_finger_hand() -> DeviceDescription {
        let joint = |name: &str, role| JointDescription {
            name: name.into(),
            min_position: 0.0,
            max_position: 2.0,
            max_velocity: 1.0,
            max_acceleration: 0.0,
            max_effort: 10.0,
            effort_unit: EffortUnit::Newton,
            role,
        };
        let rates = Rates {
            default_hz: 100.0,
            max_hz: 100.0,
            sample_hz: None,
        };
        let mut d = DeviceDescription::new(DeviceKind::Hand, "two", rates);
        d.joints = vec![
            joint("spread", JointRole::Spread),
            joint("a", JointRole::Flexion),
            joint("b", JointRole::Flexion),
        ];
        d.fingers = ["A", "B"]
            .iter()
            .enumerate()
            .map(|(i, name)| FingerGeometry {
                name: (*name).into(),
                joints: vec![i + 1],
                link_lengths_m: vec![0.05, 0.04],
            })
            .collect();
        d.sensors = vec![SensorLayout {
            name: "B_proximity".into(),
            mounted_on: "B".into(),
            role: SensorRole::Proximity,
            finger: Some(1),
            cells: CellLayout::Single,
        }];
        d.linkage = (0..2)
            .map(|f| LinkageJoint {
                name: format!("outer_{f}"),
                role: JointRole::Flexion,
                finger: Some(f),
                actuator: f + 1,
                free_ratio: 1.0 / 3.0,
                min_position: 0.0,
                max_position: 0.8,
                measured: f == 0,
            })
            .collect();
        d
    }

    #[test]
    fn channels_are_found_by_role_wherever_they_are() {
        let d = two_finger_hand();
        assert_eq!(d.problem(), None);
        assert_eq!(d.joint_with_role(JointRole::Spread), Some(0));
        assert_eq!(d.flexion_of(0), Some(1));
        assert_eq!(d.flexion_of(1), Some(2));
        assert_eq!(d.flexion_of(2), None);
        assert_eq!(d.sensor_on(1, SensorRole::Proximity), Some(0));
        assert_eq!(d.sensor_on(0, SensorRole::Proximity), None);
        assert_eq!(d.sensor_on(1, SensorRole::Tactile), None);
        assert_eq!(d.measured_linkage(), 1);
    }

    #[test]
    fn an_inconsistent_description_says_what_points_nowhere() {
        let mut d = two_finger_hand();
        d.fingers[1].joints = vec![3];
        assert_eq!(d.problem().unwrap(), "finger `B` names joint 3 of 3");
        let mut d = two_finger_hand();
        d.sensors[0].finger = Some(2);
        assert!(d.problem().unwrap().contains("on finger 2 of 2"));
        let mut d = two_finger_hand();
        d.linkage[1].actuator = 7;
        assert!(d.problem().unwrap().contains("driven by joint 7 of 3"));
        let mut d = two_finger_hand();
        d.joints[2].max_position = -1.0;
        assert!(
            d.problem()
                .unwrap()
                .contains("joint `b` has the range [0, -1]")
        );
        let mut d = two_finger_hand();
        d.open_envelope = vec![EnvelopeSphere {
            centre: [0.0, 0.0, f64::NAN],
            radius_m: 0.05,
        }];
        assert!(d.problem().unwrap().contains("not a finite sphere"));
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

//! World files (`trees/worlds/*.ron`): the scenario a simulated rig runs in — the table, the
//! objects with their physical properties, the robots (arm + hand + wrist F/T + palm mouse
//! sensor) and the scripted agents. Parsed with serde + ron; every error names line:col.
//!
//! ```ron
//! World(
//!     name: "example",
//!     table: (height: 0.75, size: (1.2, 0.8)),
//!     objects: [
//!         (name: "soup_can", shape: Cylinder(diameter: 0.066, height: 0.101),
//!          pose: (xyz: (0.6, 0.0, 0.0)), mass: 0.35, stiffness: 49400.0),
//!     ],
//!     robots: [
//!         (name: "arm", arm: Ur5, joints: [0.0, -1.2, 1.4, -1.77, -1.57, 0.0],
//!          hand: Some((name: "hand", model: Robotiq3f(pads: RobotiqPads))),
//!          ft: Some((name: "ft")), mouse: None),
//!     ],
//!     agents: [],
//! )
//! ```
//! A fixed object (a fixture that never moves, see [`crate::objects::ObjectSpec::fixed`]),
//! e.g. 000's calibration card on a post, absolute pose:
//!
//! ```ron
//! (name: "card", shape: Box(size: (0.08, 0.08, 0.005)),
//!  pose: (xyz: (0.7, 0.0, 0.95), rpy: (0.0, 1.5708, 0.0)), fixed: true, on_table: false,
//!  mass: 0.05, reflectivity: 1.0)
//! ```
//! Objects may touch, not interpenetrate: a file whose objects overlap where it places them
//! (by more than 1 mm) is an error at the second one. An object can stand flush against an
//! earlier one (000 placed "some objects flush against each other"): it moves with that
//! object's placement draw and is slid along the line between their origins until they touch
//! ([`crate::placement`]), so its pose gives only the side and the height:
//!
//! ```ron
//! (name: "can", shape: Cylinder(diameter: 0.066, height: 0.12),
//!  pose: (xyz: (0.6, 0.3, 0.0)), mass: 0.35, flush_against: Some("soup_can"))
//! ```
//! Units are SI (metres, kilograms, seconds, newtons, radians). Object sizes in the bundled
//! worlds are the published ones (see `object_sets`).

use serde::{Deserialize, Serialize};

use crate::agents::AgentSpec;
use crate::arms::ArmKind;
use crate::objects::{ObjectSpec, PoseSpec, TableSpec};

/// A whole world file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename = "World")]
pub struct WorldSpec {
    /// Scenario name.
    pub name: String,
    /// Free text: which document/experiment this world reproduces.
    #[serde(default)]
    pub description: String,
    /// Gravity [m/s²].
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// Ambient IR at the proximity detectors [10-bit counts]: removed by the sensors'
    /// background subtraction, but it adds noise and brings saturation closer.
    #[serde(default = "default_ambient_ir")]
    pub ambient_ir: f64,
    /// The table.
    pub table: TableSpec,
    /// The objects.
    #[serde(default)]
    pub objects: Vec<ObjectSpec>,
    /// The robots.
    #[serde(default)]
    pub robots: Vec<RobotSpec>,
    /// Scripted agents.
    #[serde(default)]
    pub agents: Vec<AgentSpec>,
}

fn default_gravity() -> f64 {
    9.81
}
fn default_ambient_ir() -> f64 {
    crate::sensors::proximity::DEFAULT_AMBIENT_COUNTS
}
fn default_serial() -> u64 {
    1
}

/// An arm with its end effector and wrist sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSpec {
    /// Arm device name.
    pub name: String,
    /// Which arm.
    pub arm: ArmKind,
    /// Pose of the arm base in the world.
    #[serde(default)]
    pub base: PoseSpec,
    /// Initial joint values [rad].
    pub joints: Vec<f64>,
    /// The hand on the flange.
    #[serde(default)]
    pub hand: Option<HandSpec>,
    /// A wrist force/torque sensor between flange and hand.
    #[serde(default)]
    pub ft: Option<FtSpec>,
    /// A palm optical mouse sensor (003).
    #[serde(default)]
    pub mouse: Option<MouseSpec>,
}

/// Which hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum HandModelSpec {
    /// Barrett BH8 with fingertip optical proximity sensors (000).
    Bh8,
    /// ReFlex SF: 3 tendon fingers, passive distal joints, shared pre-shape (003).
    ReflexSf,
    /// Two ReFlex fingers on an OpenHand T42 base with 8 TakkTile each (002).
    T42,
    /// Robotiq 3-finger adaptive gripper with a tactile layout (004).
    Robotiq3f { pads: RobotiqPadsSpec },
}

/// Tactile layout on the Robotiq 3F (004).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RobotiqPadsSpec {
    /// Robotiq tactile pads on distal and intermediate links (6 pads, 3×3 cells).
    RobotiqPads,
    /// TakkTile kit: 3 sensors on the distal links, 6 cells each.
    TakkTileKit,
    /// No tactile sensing.
    None,
}

/// The hand on a robot's flange.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandSpec {
    /// Hand device name.
    pub name: String,
    /// Which hand.
    pub model: HandModelSpec,
    /// Palm frame relative to the flange (default: on the flange, approach along flange z).
    #[serde(default)]
    pub mount: PoseSpec,
    /// Proximity sensor noise, standard deviation in 10-bit counts.
    #[serde(default = "default_proximity_noise")]
    pub proximity_noise: f64,
    /// Tactile noise, standard deviation [N].
    #[serde(default = "default_tactile_noise")]
    pub tactile_noise: f64,
    /// The hand's serial number: its proximity sensors' gains and its dead tactile cells
    /// are drawn from it, so the same serial is the same physical hand in every world and trial
    /// (a calibration recorded on serial 1 belongs to serial 1).
    #[serde(default = "default_serial")]
    pub serial: u64,
}

fn default_proximity_noise() -> f64 {
    crate::sensors::proximity::DEFAULT_NOISE_COUNTS
}
fn default_tactile_noise() -> f64 {
    crate::sensors::tactile::TAKKTILE_RESOLUTION
}

/// Wrist F/T sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FtSpec {
    /// Device name.
    pub name: String,
    /// Force noise standard deviation [N].
    #[serde(default = "default_ft_force_noise")]
    pub force_noise: f64,
    /// Torque noise standard deviation [N·m].
    #[serde(default = "default_ft_torque_noise")]
    pub torque_noise: f64,
    /// Constant bias (fx, fy, fz) [N] that a leaf must tare away.
    #[serde(default)]
    pub force_bias: (f64, f64, f64),
    /// Random-walk drift of the force zero, σ [N/√s] on each axis (strain-gauge creep); 0:
    /// none, and no draws.
    #[serde(default = "default_ft_drift")]
    pub force_drift: f64,
    /// Offset of the force zero (fx, fy, fz) [N] once the sensor has warmed up; it grows as
    /// `1 − e^(−t / warm_up_s)` from the world's start (power-on).
    #[serde(default = "default_ft_thermal_offset")]
    pub thermal_offset: (f64, f64, f64),
    /// Time constant of the warm-up [s].
    #[serde(default = "default_ft_warm_up")]
    pub warm_up_s: f64,
}

fn default_ft_drift() -> f64 {
    crate::sensors::ft::DEFAULT_FORCE_DRIFT
}
fn default_ft_thermal_offset() -> (f64, f64, f64) {
    crate::sensors::ft::DEFAULT_THERMAL_OFFSET
}
fn default_ft_warm_up() -> f64 {
    crate::sensors::ft::DEFAULT_WARM_UP_S
}

fn default_ft_force_noise() -> f64 {
    crate::sensors::ft::GAMMA_FORCE_NOISE
}
fn default_ft_torque_noise() -> f64 {
    crate::sensors::ft::GAMMA_TORQUE_NOISE
}

/// Palm optical mouse sensor (003 §4: ADNS-2051 at 400 cpi).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MouseSpec {
    /// Device name.
    pub name: String,
    /// Counts per inch.
    #[serde(default = "default_cpi")]
    pub cpi: f64,
    /// Largest surface distance at which it still tracks [m].
    #[serde(default = "default_mouse_range")]
    pub range: f64,
    /// Seconds without motion before it idles.
    #[serde(default = "default_idle")]
    pub idle_after: f64,
    /// Position on the palm (palm frame) [m].
    #[serde(default)]
    pub position: (f64, f64),
    /// Count noise: standard deviation [counts] per 10 ms of tracking a moving surface (one
    /// 100 Hz read of 003), on each axis; drawn from the sensor-noise stream only while it
    /// counts (see [`crate::sensors::mouse`]). Default
    /// [`crate::sensors::mouse::DEFAULT_NOISE_COUNTS`]; 0: exact counts, and no draws.
    #[serde(default = "default_mouse_noise")]
    pub noise_counts: f64,
}

fn default_mouse_noise() -> f64 {
    crate::sensors::mouse::DEFAULT_NOISE_COUNTS
}
fn default_cpi() -> f64 {
    crate::sensors::mouse::ADNS2051_CPI
}
fn default_mouse_range() -> f64 {
    crate::sensors::mouse::TRACKING_RANGE
}
fn default_idle() -> f64 {
    crate::sensors::mouse::IDLE_AFTER
}

/// A world file error with its position.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldFileError {
    /// File name (or a label such as `inline`).
    pub file: String,
    /// 1-based line, 0 if unknown.
    pub line: usize,
    /// 1-based column, 0 if unknown.
    pub col: usize,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for WorldFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line > 0 {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file, self.line, self.col, self.message
            )
        } else {
            write!(f, "{}: {}", self.file, self.message)
        }
    }
}

impl std::error::Error for WorldFileError {}

/// Find the line:col of the first occurrence of `name: "<value>"` so validation errors point
/// at the object or robot they concern.
fn locate(text: &str, value: &str) -> (usize, usize) {
    let needle = format!("\"{value}\"");
    for (i, line) in text.lines().enumerate() {
        if let Some(c) = line.find(&needle) {
            return (i + 1, c + 1);
        }
    }
    (0, 0)
}

/// Parse and validate a world from text; `file` is used in messages.
pub fn parse_world(text: &str, file: &str) -> Result<WorldSpec, WorldFileError> {
    let spec: WorldSpec = ron::Options::default()
        .from_str(text)
        .map_err(|e| WorldFileError {
            file: file.to_string(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })?;
    spec.validate().map_err(|(anchor, message)| {
        let (line, col) = locate(text, &anchor);
        WorldFileError {
            file: file.to_string(),
            line,
            col,
            message,
        }
    })?;
    Ok(spec)
}

/// Read and parse a world file.
pub fn load_world(path: &std::path::Path) -> Result<WorldSpec, WorldFileError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| WorldFileError {
        file: file.clone(),
        line: 0,
        col: 0,
        message: e.to_string(),
    })?;
    parse_world(&text, &file)
}

impl WorldSpec {
    /// Semantic checks; the error carries the name to anchor its position on.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let t = &self.table;
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err((self.name.clone(), "gravity must be ≥ 0".into()));
        }
        if !(t.height.is_finite()
            && t.size.0 > 0.0
            && t.size.1 > 0.0
            && t.size.0.is_finite()
            && t.size.1.is_finite())
        {
            return Err((
                self.name.clone(),
                "table height must be finite and its size positive".into(),
            ));
        }
        if let Err(m) = t.validate_optics() {
            return Err((self.name.clone(), format!("table: {m}")));
        }
        if !(self.ambient_ir.is_finite() && (0.0..=1023.0).contains(&self.ambient_ir)) {
            return Err((
                self.name.clone(),
                format!(
                    "ambient_ir must be in [0, 1023] counts, got {}",
                    self.ambient_ir
                ),
            ));
        }
        let mut names: Vec<&str> = Vec::new();
        for o in &self.objects {
            o.validate()
                .map_err(|m| (o.name.clone(), format!("object \"{}\": {m}", o.name)))?;
            if names.contains(&o.name.as_str()) {
                return Err((
                    o.name.clone(),
                    format!("object name \"{}\" is used twice", o.name),
                ));
            }
            names.push(&o.name);
        }
        // Where the file places them, before any noise: flush objects slid against theirs.
        let nominal =
            crate::placement::place_objects(&self.objects, t.height, |_| (0.0, 0.0, 0.0))?;
        if let Some((i, j, depth)) = crate::placement::overlap(&nominal) {
            let (a, b) = (&self.objects[i].name, &self.objects[j].name);
            return Err((
                b.clone(),
                format!(
                    "objects \"{a}\" and \"{b}\" overlap by {:.1} mm where the file places \
                     them (objects may touch, not interpenetrate)",
                    depth * 1e3
                ),
            ));
        }
        let mut devices: Vec<&str> = Vec::new();
        for r in &self.robots {
            let model = crate::arms::ArmModel::of(r.arm);
            model.check_joints(&r.joints).map_err(|e| {
                (
                    r.name.clone(),
                    format!("robot \"{}\": initial joints: {e}", r.name),
                )
            })?;
            let mut own = vec![r.name.as_str()];
            if let Some(h) = &r.hand {
                own.push(&h.name);
                if !(h.proximity_noise >= 0.0 && h.tactile_noise >= 0.0) {
                    return Err((h.name.clone(), "sensor noise must be ≥ 0".into()));
                }
            }
            if let Some(f) = &r.ft {
                own.push(&f.name);
                if !(f.force_noise >= 0.0 && f.torque_noise >= 0.0) {
                    return Err((f.name.clone(), "F/T noise must be ≥ 0".into()));
                }
            }
            if let Some(m) = &r.mouse {
                own.push(&m.name);
                if r.hand.is_none() {
                    return Err((
                        m.name.clone(),
                        format!("mouse \"{}\" needs a hand (it sits on the palm)", m.name),
                    ));
                }
                if !(m.cpi > 0.0 && m.range > 0.0 && m.idle_after > 0.0) {
                    return Err((
                        m.name.clone(),
                        "mouse cpi, range and idle_after must be positive".into(),
                    ));
                }
                if !(m.noise_counts.is_finite() && m.noise_counts >= 0.0) {
                    return Err((
                        m.name.clone(),
                        "mouse noise_counts must be finite and not negative".into(),
                    ));
                }
            }
            for d in own {
                if devices.contains(&d) {
                    return Err((d.to_string(), format!("device name \"{d}\" is used twice")));
                }
                devices.push(d);
            }
        }
        for a in &self.agents {
            a.validate(&names, &self.robots)
                .map_err(|m| (a.anchor().to_string(), m))?;
            // A fixed object cannot be handed over or released to fall.
            if let AgentSpec::Receiver { object, .. } | AgentSpec::Drop { object, .. } = a
                && self.objects.iter().any(|o| &o.name == object && o.fixed)
            {
                return Err((
                    object.clone(),
                    format!(
                        "object \"{object}\" is fixed: no receiver can take it, no drop release it"
                    ),
                ));
            }
        }
        Ok(())
    }
}

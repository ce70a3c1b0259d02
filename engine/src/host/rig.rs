//! Rig files (`trees/rigs/*.ron`): the hardware a tree runs on — its devices, the plugin and
//! driver behind each, the driver's config, and the limits of its safety envelope.
//!
//! # Format
//!
//! ```ron
//! (
//!     name: "example_gripper",
//!     // Extra directories searched for plugins, relative to this file (optional).
//!     plugin_dirs: ["../../target/debug"],
//!     devices: [
//!         (
//!             name: "gripper",               // letters, digits, `-`, `_`
//!             kind: hand,                    // hand | arm | wrench | motion | proximity | tactile
//!             plugin: "tendon-plugin-example", // library libtendon_plugin_example.so
//!             driver: "sim-gripper",         // one of the drivers the plugin declares
//!             rate_hz: 100.0,                // the device's I/O loop rate
//!             config: (max_aperture_m: 0.085, max_speed_m_s: 0.15, max_force_n: 60.0),
//!             limits: (                      // the safety envelope; required for hands and arms
//!                 joints: [(name: "aperture", min: 0.0, max: 0.085, max_speed: 0.1)],
//!                 max_grip_force_n: 40.0,    // hands: the largest effort a command may ask
//!                 // arms: every joint also has max_acceleration (rad/s²), and
//!                 workspace: (min: (-0.5, -0.5, 0.0), max: (0.5, 0.5, 0.8)), // m
//!                 max_tool_speed_m_s: 0.25,  // Cartesian speed
//!                 max_tool_acceleration_m_s2: 1.0, // Cartesian acceleration
//!                 // arms, optional: the payload a command may set (kg), and the TCP the
//!                 // driver must describe (flange frame)
//!                 // max_payload_kg: 5.0,
//!                 // tool_centre_point: (position: (0, 0, 0.15), orientation: (0, 0, 0, 1)),
//!             ),
//!             // optional: the device's frame in another's (a hand's palm in its arm's tool frame)
//!             // mounted_on: (device: "arm", transform: (position: (0, 0, 0.02), orientation: (0, 0, 0, 1))),
//!             // optional, the defaults: also open_timeout_s: 10.0, start_timeout_s: 30.0
//!             // and rest_timeout_s: 2.0
//!             watchdog: (command_timeout_s: 0.5, call_timeout_s: 1.0),
//!             max_age_s: 0.05,               // optional: readings older than this are never used
//!             queue_depth: 2048,             // optional: samples held for each consumer (default 1 s of them)
//!         ),
//!     ],
//! )
//! ```
//!
//! Optional fields are written bare (`max_grip_force_n: 40.0`, not `Some(40.0)`): tendon's
//! files use ron's `implicit_some`. `config` is the driver's own: the rig loader keeps it as
//! raw RON text together with where it starts in the file, and the driver's plugin checks it
//! against the driver's config type; an error in it is reported at its rig-file line and
//! column (see [`DriverConfig::rig_position`]). The fields its schema types `Path` are
//! relative to the rig file (see [`super::config_paths`]).
//!
//! A hand's `limits.joints` has one entry per driver joint, named as the driver names it, in
//! the driver's order; commands are checked against them, narrowed to the driver's own
//! limits, by [`super::envelope`]. A rig naming other joints is refused when the driver
//! describes its device. An arm's joints each need a `max_acceleration`; Cartesian arm commands
//! are accepted only when `workspace`, `max_tool_speed_m_s` and `max_tool_acceleration_m_s2`
//! are all given.

use std::{
    collections::HashSet,
    fmt,
    path::{Path, PathBuf},
};

use ron::value::RawValue;
use serde::{Deserialize, Serialize};
use tendon_plugin_api::DeviceKind;

/// A rig: a named set of devices.
#[derive(Debug, Clone)]
pub struct Rig {
    /// The rig's name (used in transport key expressions, so it is validated like a device
    /// name).
    pub name: String,
    /// The file it was loaded from.
    pub path: PathBuf,
    /// Plugin directories named by the rig, resolved against the rig file's directory.
    pub plugin_dirs: Vec<PathBuf>,
    devices: Vec<DeviceSpec>,
}

/// One device of a rig.
#[derive(Debug, Clone)]
pub struct DeviceSpec {
    pub name: String,
    pub kind: DeviceKind,
    /// Plugin name: a package name such as `tendon-plugin-example`, never a path.
    pub plugin: String,
    /// Driver name within the plugin.
    pub driver: String,
    pub rate_hz: f64,
    pub config: DriverConfig,
    pub limits: Limits,
    pub watchdog: WatchdogSettings,
    /// The oldest reading a leaf may use; `None`: the transport's default for the rate.
    pub max_age: Option<std::time::Duration>,
    /// How many samples the host and each client hold for a consumer that has not read them
    /// yet; `None`: [`DEFAULT_QUEUE_SPAN_S`](super::device::DEFAULT_QUEUE_SPAN_S) of them.
    pub queue_depth: Option<usize>,
    /// Where it is fixed to another device, if the rig says.
    pub mounted_on: Option<Mount>,
    /// Where the device's entry (its `name`) is in the rig file: 1-based line and column.
    pub position: (usize, usize),
}

/// A driver config as written in the rig file: raw RON text, checked by the driver's plugin.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DriverConfig {
    pub text: String,
    /// 1-based line of the config's first character in the rig file.
    pub line: usize,
    /// 1-based column (in characters) of the config's first character in the rig file.
    pub col: usize,
}

impl DriverConfig {
    /// Maps a 1-based (line, col) within the config text to the rig file: the config's first
    /// line starts at its column in the file, its later lines are whole file lines. ron reports
    /// an error at the whitespace before the offending value; this points at the value itself.
    pub fn rig_position(&self, line: usize, col: usize) -> (usize, usize) {
        let (line, col) = skip_whitespace(&self.text, line, col);
        if line <= 1 {
            (self.line, self.col + col.saturating_sub(1))
        } else {
            (self.line + line - 1, col)
        }
    }
}

/// The safety envelope of one device, from the rig file's `limits`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// One per driver joint, in the driver's joint order.
    #[serde(default)]
    pub joints: Vec<JointLimit>,
    /// The box (m, arm base frame) the tool must stay in for Cartesian commands.
    #[serde(default)]
    pub workspace: Option<WorkspaceBox>,
    /// Largest force (N) a hand command may ask any finger to press with at its fingertip;
    /// a joint torque is referred to the fingertip first (see [`super::envelope`]).
    #[serde(default)]
    pub max_grip_force_n: Option<f64>,
    /// Fastest Cartesian tool speed (m/s).
    #[serde(default)]
    pub max_tool_speed_m_s: Option<f64>,
    /// Largest Cartesian tool acceleration (m/s²) a command may ramp at.
    #[serde(default)]
    pub max_tool_acceleration_m_s2: Option<f64>,
    /// For an arm whose driver describes no kinematics: accept joint commands without holding
    /// their tool path to the workspace box, and Cartesian commands without checking their
    /// joint path. Without it, such an arm takes neither (see [`super::envelope`]).
    #[serde(default)]
    pub without_kinematics: bool,
    /// The heaviest payload (kg) an arm may be told it carries
    /// ([`ArmCommand::SetPayload`](tendon_plugin_api::ArmCommand)): what its rating and the
    /// lab's tooling allow. Without it, an arm takes no payload command.
    #[serde(default)]
    pub max_payload_kg: Option<f64>,
    /// The tool centre point the lab has fitted (in the flange frame): the arm's driver must
    /// describe this tool in its kinematics (within 1 mm and 0.01 rad), since the workspace
    /// box and every path check hold that point. A driver that sets another TCP on its
    /// controller does not start.
    #[serde(default)]
    pub tool_centre_point: Option<tendon_plugin_api::CartesianPose>,
}

/// The range, speed and acceleration allowed for one joint (rad or m, rad/s or m/s, rad/s²
/// or m/s²).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimit {
    pub name: String,
    pub min: f64,
    pub max: f64,
    pub max_speed: f64,
    /// Required for an arm's joints (arm commands carry accelerations); a hand's commands
    /// carry none, so a hand needs none.
    #[serde(default)]
    pub max_acceleration: Option<f64>,
}

/// An axis-aligned box in the arm's base frame (m).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl WorkspaceBox {
    pub fn contains(&self, point: [f64; 3]) -> bool {
        (0..3).all(|i| self.min[i] <= point[i] && point[i] <= self.max[i])
    }
}

/// How long the host waits before it intervenes.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WatchdogSettings {
    /// While the device moves, a gap of this long between commands brings it to its safe
    /// state (s).
    pub command_timeout_s: f64,
    /// A `read`, `write`, `stop` or `describe` call that has not returned after this long
    /// faults the device (s).
    pub call_timeout_s: f64,
    /// The same for `open`, which may connect to the device (s).
    pub open_timeout_s: f64,
    /// The same for `start`, which may home the device (s).
    pub start_timeout_s: f64,
    /// After a hung call, how long the device's emergency stop has to bring it to rest (s).
    pub rest_timeout_s: f64,
}

impl Default for WatchdogSettings {
    fn default() -> Self {
        WatchdogSettings {
            command_timeout_s: 0.5,
            call_timeout_s: 1.0,
            open_timeout_s: 10.0,
            start_timeout_s: 30.0,
            rest_timeout_s: 2.0,
        }
    }
}

impl WatchdogSettings {
    /// How long `call` may take, and the setting that says so.
    pub fn timeout_of(&self, call: super::device::DriverCall) -> (f64, &'static str) {
        use super::device::DriverCall;
        match call {
            DriverCall::Open => (self.open_timeout_s, "open_timeout_s"),
            DriverCall::Start => (self.start_timeout_s, "start_timeout_s"),
            _ => (self.call_timeout_s, "call_timeout_s"),
        }
    }
}

/// A rig file that cannot be used, with where in the file the problem is.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct RigError {
    pub path: PathBuf,
    /// 1-based line and column, when the problem has a place in the file.
    pub position: Option<(usize, usize)>,
    pub message: String,
}

impl fmt::Display for RigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Some((line, col)) => {
                write!(f, "{}:{line}:{col}: {}", self.path.display(), self.message)
            }
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

/// The file as written, borrowing each config's raw text from the source.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigFile<'a> {
    name: String,
    #[serde(default)]
    plugin_dirs: Vec<PathBuf>,
    #[serde(borrow)]
    devices: Vec<DeviceFile<'a>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DeviceFile<'a> {
    name: String,
    kind: DeviceKind,
    plugin: String,
    driver: String,
    rate_hz: f64,
    #[serde(borrow)]
    config: &'a RawValue,
    #[serde(default)]
    limits: Limits,
    #[serde(default)]
    watchdog: WatchdogSettings,
    #[serde(default)]
    max_age_s: Option<f64>,
    #[serde(default)]
    queue_depth: Option<usize>,
    #[serde(default)]
    mounted_on: Option<Mount>,
}

/// Where a device is fixed to another: its frame (a hand's palm frame, z out of the palm; a
/// sensor's measuring frame) in the other device's frame (an arm's tool frame, the one its
/// tool poses report; a hand's palm frame). Leaves that move a hand with its arm go through
/// it: the palm is the arm's tool pose times the mount.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mount {
    /// The device it is fixed to.
    pub device: String,
    /// Its frame in that device's frame: position (m) and unit quaternion `[x, y, z, w]`.
    pub transform: tendon_plugin_api::CartesianPose,
}

impl Rig {
    /// Reads and validates a rig file.
    pub fn load(path: impl AsRef<Path>) -> Result<Rig, RigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| RigError {
            path: path.to_path_buf(),
            position: None,
            message: format!("cannot read rig file: {e}"),
        })?;
        Rig::parse(&text, path)
    }

    /// Parses and validates rig text; `path` names it in errors and anchors `plugin_dirs`.
    pub fn parse(text: &str, path: impl AsRef<Path>) -> Result<Rig, RigError> {
        let path = path.as_ref();
        let error = |position, message: String| RigError {
            path: path.to_path_buf(),
            position,
            message,
        };
        let file: RigFile<'_> = tendon_plugin_api::ron_options()
            .from_str(text)
            .map_err(|e| {
                error(
                    Some((e.span.start.line, e.span.start.col)),
                    e.code.to_string(),
                )
            })?;
        if !is_valid_name(&file.name) {
            return Err(error(
                locate(text, &file.name, text.len()),
                format!("rig name `{}` {NAME_RULE}", file.name),
            ));
        }
        let base = path.parent().unwrap_or(Path::new(""));
        let plugin_dirs = file.plugin_dirs.iter().map(|dir| base.join(dir)).collect();
        let mut names = HashSet::new();
        let mut devices = Vec::with_capacity(file.devices.len());
        for device in file.devices {
            let raw = device.config.get_ron();
            let offset = offset_in(text, raw);
            let position = locate(text, &device.name, offset).unwrap_or((1, 1));
            let (line, col) = line_col(text, offset);
            let max_age = match device.max_age_s {
                None => None,
                Some(s) if s > 0.0 && s <= MAX_AGE_LIMIT_S => {
                    Some(std::time::Duration::from_secs_f64(s))
                }
                Some(s) => {
                    return Err(error(
                        Some(position),
                        format!(
                            "device `{}`: max_age_s must be more than 0 and at most {MAX_AGE_LIMIT_S} s, not {s}",
                            device.name
                        ),
                    ));
                }
            };
            if let Some(depth) = device.queue_depth
                && !(1..=MAX_QUEUE_DEPTH).contains(&depth)
            {
                return Err(error(
                    Some(position),
                    format!(
                        "device `{}`: queue_depth must be at least 1 and at most {MAX_QUEUE_DEPTH} samples, not {depth}",
                        device.name
                    ),
                ));
            }
            let spec = DeviceSpec {
                name: device.name,
                kind: device.kind,
                plugin: device.plugin,
                driver: device.driver,
                rate_hz: device.rate_hz,
                config: DriverConfig {
                    text: raw.to_string(),
                    line,
                    col,
                },
                limits: device.limits,
                watchdog: device.watchdog,
                max_age,
                queue_depth: device.queue_depth,
                mounted_on: device.mounted_on,
                position,
            };
            if !names.insert(spec.name.clone()) {
                return Err(error(
                    Some(position),
                    format!("device `{}` is declared twice", spec.name),
                ));
            }
            validate_device(&spec).map_err(|message| {
                error(Some(position), format!("device `{}`: {message}", spec.name))
            })?;
            devices.push(spec);
        }
        for device in &devices {
            check_mount(device, &devices).map_err(|message| {
                error(
                    Some(device.position),
                    format!("device `{}`: mounted_on: {message}", device.name),
                )
            })?;
        }
        Ok(Rig {
            name: file.name,
            path: path.to_path_buf(),
            plugin_dirs,
            devices,
        })
    }

    /// The devices, in file order.
    pub fn devices(&self) -> &[DeviceSpec] {
        &self.devices
    }

    /// The device called `name`.
    pub fn device(&self, name: &str) -> Option<&DeviceSpec> {
        self.devices.iter().find(|device| device.name == name)
    }

    /// The distinct plugin names the rig needs, in first-use order.
    pub fn plugins(&self) -> Vec<&str> {
        let mut plugins: Vec<&str> = Vec::new();
        for device in &self.devices {
            if !plugins.contains(&device.plugin.as_str()) {
                plugins.push(&device.plugin);
            }
        }
        plugins
    }
}

const NAME_RULE: &str = "must be non-empty and use only letters, digits, `-` and `_`";

/// Rig, device and plugin names become key-expression segments and file names.
fn is_valid_name(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// The longest watchdog timeout a rig may give (an hour): a longer one is no watchdog, and
/// the host's durations must hold it.
const MAX_TIMEOUT_S: f64 = 3600.0;

/// The largest `queue_depth` a rig may give: 16 s of a 7 kHz F/T, and at most a few hundred
/// MB even for large tactile frames.
pub const MAX_QUEUE_DEPTH: usize = 1 << 17;

/// The largest `max_age_s` a rig may give: older data is never fit to act on.
const MAX_AGE_LIMIT_S: f64 = 60.0;

/// A device's mount names another device of the rig, does not lead back to itself through
/// the devices it is mounted on, and is a pose (finite, its quaternion of unit length).
fn check_mount(device: &DeviceSpec, devices: &[DeviceSpec]) -> Result<(), String> {
    let Some(mount) = &device.mounted_on else {
        return Ok(());
    };
    let t = &mount.transform;
    let norm = t.orientation.iter().map(|q| q * q).sum::<f64>().sqrt();
    if !t.position.iter().all(|x| x.is_finite()) || !((norm - 1.0).abs() < 1e-6) {
        return Err(format!(
            "transform {t:?} is not a pose (a finite position and a unit quaternion [x, y, z, w])"
        ));
    }
    let mut chain = vec![device.name.as_str()];
    let mut at = mount;
    loop {
        let Some(parent) = devices.iter().find(|d| d.name == at.device) else {
            return Err(format!("no device `{}` in the rig", at.device));
        };
        if chain.contains(&parent.name.as_str()) {
            chain.push(&parent.name);
            return Err(format!("the mounts go round: {}", chain.join(" → ")));
        }
        chain.push(&parent.name);
        match &parent.mounted_on {
            Some(next) => at = next,
            None => return Ok(()),
        }
    }
}

/// Checks what serde cannot: names, rates, and limits that make sense for the kind.
fn validate_device(device: &DeviceSpec) -> Result<(), String> {
    if !is_valid_name(&device.name) {
        return Err(format!("name {NAME_RULE}"));
    }
    if !is_valid_name(&device.plugin) {
        return Err(format!(
            "plugin `{}` {NAME_RULE}: name a plugin, not a path (plugin directories come from \
             the rig's plugin_dirs, --plugin-dir and TENDON_PLUGIN_PATH)",
            device.plugin
        ));
    }
    let rates = crate::runtime::RATE_RANGE_HZ;
    if !rates.contains(&device.rate_hz) {
        return Err(format!(
            "rate_hz must be between {} and {} Hz, not {}",
            rates.start(),
            rates.end(),
            device.rate_hz
        ));
    }
    let watchdog = &device.watchdog;
    for (field, value) in [
        ("command_timeout_s", watchdog.command_timeout_s),
        ("call_timeout_s", watchdog.call_timeout_s),
        ("open_timeout_s", watchdog.open_timeout_s),
        ("start_timeout_s", watchdog.start_timeout_s),
        ("rest_timeout_s", watchdog.rest_timeout_s),
    ] {
        if !(value > 0.0 && value <= MAX_TIMEOUT_S) {
            return Err(format!(
                "watchdog {field} must be more than 0 and at most {MAX_TIMEOUT_S} s, not {value}"
            ));
        }
    }
    let limits = &device.limits;
    for joint in &limits.joints {
        let finite = joint.min.is_finite() && joint.max.is_finite() && joint.max_speed.is_finite();
        if !finite || joint.min > joint.max || joint.max_speed <= 0.0 {
            return Err(format!(
                "joint limit `{}` needs finite min ≤ max and a positive max_speed (min {}, max {}, \
                 max_speed {})",
                joint.name, joint.min, joint.max, joint.max_speed
            ));
        }
        match joint.max_acceleration {
            Some(a) if !(a.is_finite() && a > 0.0) => {
                return Err(format!(
                    "joint limit `{}` max_acceleration must be finite and positive, not {a}",
                    joint.name
                ));
            }
            None if device.kind == DeviceKind::Arm => {
                return Err(format!(
                    "joint limit `{}` needs a max_acceleration (rad/s²): an arm's commands carry \
                     accelerations, and the envelope holds them to it",
                    joint.name
                ));
            }
            _ => {}
        }
    }
    if let Some(workspace) = &limits.workspace {
        let ordered = (0..3).all(|i| {
            workspace.min[i].is_finite()
                && workspace.max[i].is_finite()
                && workspace.min[i] < workspace.max[i]
        });
        if !ordered {
            return Err(format!(
                "workspace box needs finite min < max on every axis (min {:?}, max {:?})",
                workspace.min, workspace.max
            ));
        }
    }
    for (field, value) in [
        ("max_grip_force_n", limits.max_grip_force_n),
        ("max_tool_speed_m_s", limits.max_tool_speed_m_s),
        ("max_payload_kg", limits.max_payload_kg),
    ] {
        if let Some(value) = value
            && !(value.is_finite() && value >= 0.0)
        {
            return Err(format!("{field} must be non-negative, not {value}"));
        }
    }
    if let Some(value) = limits.max_tool_acceleration_m_s2
        && !(value.is_finite() && value > 0.0)
    {
        return Err(format!(
            "max_tool_acceleration_m_s2 must be finite and positive, not {value}"
        ));
    }
    match device.kind {
        DeviceKind::Hand | DeviceKind::Arm if limits.joints.is_empty() => Err(format!(
            "a device of kind {} takes commands, so its limits must list every joint: limits: (joints: [(name: \
             ..., min: ..., max: ..., max_speed: ...)])",
            device.kind
        )),
        DeviceKind::Hand if limits.max_grip_force_n.is_none() => {
            Err("a hand's limits need max_grip_force_n".to_string())
        }
        _ => Ok(()),
    }
}

/// The first non-whitespace position at or after 1-based (line, col) in `text`.
fn skip_whitespace(text: &str, line: usize, col: usize) -> (usize, usize) {
    let line_start: usize = text
        .split_inclusive('\n')
        .take(line.saturating_sub(1))
        .map(str::len)
        .sum();
    let Some(rest) = text.get(line_start..) else {
        return (line, col);
    };
    let offset = line_start
        + rest
            .char_indices()
            .nth(col.saturating_sub(1))
            .map_or(rest.len(), |(i, _)| i);
    match text[offset..]
        .char_indices()
        .find(|(_, c)| !c.is_whitespace())
    {
        Some((skip, _)) => line_col(text, offset + skip),
        None => (line, col),
    }
}

/// Byte offset of `part` in `whole`; `part` must be a subslice of `whole` (ron's borrowed
/// `RawValue` is). Falls back to a search if it is not.
fn offset_in(whole: &str, part: &str) -> usize {
    let start = whole.as_ptr() as usize;
    let at = part.as_ptr() as usize;
    if at >= start && at + part.len() <= start + whole.len() {
        at - start
    } else {
        whole.find(part).unwrap_or(0)
    }
}

/// 1-based line and column (in characters, as ron counts them) of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = 1 + before.matches('\n').count();
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, 1 + before[line_start..].chars().count())
}

/// Position of the last string literal `"name"` before `limit`: where an entry is named.
fn locate(text: &str, name: &str, limit: usize) -> Option<(usize, usize)> {
    let literal = format!("\"{name}\"");
    let offset = text[..limit.min(text.len())].rfind(&literal)?;
    Some(line_col(text, offset))
}

#[cfg(test)]
mod tests {
    use super::*;

    const RIG: &str = r#"(
    name: "bench",
    plugin_dirs: ["plugins"],
    devices: [
        (
            name: "gripper",
            kind: hand,
            plugin: "tendon-plugin-example",
            driver: "sim-gripper",
            rate_hz: 100.0,
            config: (max_aperture_m: 0.085,
                max_speed_m_s: 0.15, max_force_n: 60.0),
            limits: (
                joints: [(name: "aperture", min: 0.0, max: 0.085, max_speed: 0.1)],
                max_grip_force_n: 40.0,
            ),
        ),
    ],
)"#;

    /// The bench rig with a second device, `ft`, and each device's `mounted_on` as given.
    fn mounted(gripper_on: &str, ft_on: &str) -> Result<Rig, RigError> {
        let ft = r#"
        (
            name: "ft",
            kind: wrench,
            plugin: "tendon-plugin-example",
            driver: "streaming-ft",
            rate_hz: 100.0,
            config: (),
            MOUNT
        ),
    ],"#;
        let text = RIG
            .replace(
                "rate_hz: 100.0,\n            config: (max_aperture_m",
                &format!("rate_hz: 100.0, {gripper_on}\n            config: (max_aperture_m"),
            )
            .replacen("\n    ],", &ft.replace("MOUNT", ft_on), 1);
        Rig::parse(&text, "r.ron")
    }

    #[test]
    fn a_device_is_mounted_on_another_by_a_pose_and_mounts_are_checked() {
        const ON_FT: &str = r#"mounted_on: (device: "ft", transform: (position: (0, 0, 0.04), orientation: (0, 0, 0, 1))),"#;
        let rig = mounted(ON_FT, "").unwrap();
        let mount = rig.devices()[0].mounted_on.as_ref().unwrap();
        assert_eq!(mount.device, "ft");
        assert_eq!(mount.transform.position, [0.0, 0.0, 0.04]);
        assert_eq!(rig.devices()[1].mounted_on, None);
        let err = |gripper: &str, ft: &str| mounted(gripper, ft).unwrap_err().to_string();
        let e = err(&ON_FT.replace("\"ft\"", "\"arm\""), "");
        assert!(e.starts_with("r.ron:6:19: "), "{e}");
        assert!(
            e.contains("device `gripper`: mounted_on: no device `arm` in the rig"),
            "{e}"
        );
        let e = err(ON_FT, &ON_FT.replace("\"ft\"", "\"gripper\""));
        assert!(
            e.contains("the mounts go round: gripper → ft → gripper"),
            "{e}"
        );
        let e = err(&ON_FT.replace("(0, 0, 0, 1)", "(0, 0, 0, 2)"), "");
        assert!(e.contains("is not a pose"), "{e}");
        let e = err(&ON_FT.replace("\"ft\"", "\"gripper\""), "");
        assert!(e.contains("the mounts go round: gripper → gripper"), "{e}");
    }

    #[test]
    fn a_device_may_set_its_maximum_data_age_within_bounds() {
        let rig = Rig::parse(
            &RIG.replace("rate_hz: 100.0,", "rate_hz: 100.0, max_age_s: 0.2,"),
            "r.ron",
        )
        .unwrap();
        assert_eq!(
            rig.devices()[0].max_age,
            Some(std::time::Duration::from_millis(200))
        );
        assert_eq!(Rig::parse(RIG, "r.ron").unwrap().devices()[0].max_age, None);
        let err = Rig::parse(
            &RIG.replace("rate_hz: 100.0,", "rate_hz: 100.0, max_age_s: -1.0,"),
            "r.ron",
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("max_age_s must be more than 0"),
            "{err}"
        );
    }

    #[test]
    fn a_device_may_set_its_queue_depth_within_bounds() {
        let with = |depth: &str| {
            Rig::parse(
                &RIG.replace(
                    "rate_hz: 100.0,",
                    &format!("rate_hz: 100.0, queue_depth: {depth},"),
                ),
                "r.ron",
            )
        };
        assert_eq!(with("4096").unwrap().devices()[0].queue_depth, Some(4096));
        assert_eq!(
            Rig::parse(RIG, "r.ron").unwrap().devices()[0].queue_depth,
            None
        );
        for bad in ["0", "1000000"] {
            let err = with(bad).unwrap_err().to_string();
            assert!(
                err.starts_with("r.ron:") && err.contains("queue_depth must be at least 1"),
                "{err}"
            );
        }
        // A negative depth is ron's error, located at the value.
        let err = with("-3").unwrap_err().to_string();
        assert!(
            err.starts_with("r.ron:10:") && err.contains("out of bounds"),
            "{err}"
        );
    }

    #[test]
    fn extreme_rates_and_timeouts_are_located_errors_not_panics() {
        for (from, to, says) in [
            (
                "rate_hz: 100.0",
                "rate_hz: 1e-300",
                "rate_hz must be between",
            ),
            (
                "rate_hz: 100.0",
                "rate_hz: 1e300",
                "rate_hz must be between",
            ),
            (
                "rate_hz: 100.0,",
                "rate_hz: 100.0, watchdog: (command_timeout_s: 0.5, call_timeout_s: 1e20),",
                "call_timeout_s must be more than 0 and at most 3600",
            ),
            (
                "rate_hz: 100.0,",
                "rate_hz: 100.0, watchdog: (command_timeout_s: -1.0, call_timeout_s: 1.0),",
                "command_timeout_s must be more than 0",
            ),
            (
                "rate_hz: 100.0,",
                "rate_hz: 100.0, watchdog: (start_timeout_s: 1e20),",
                "start_timeout_s must be more than 0 and at most 3600",
            ),
        ] {
            let err = Rig::parse(&RIG.replace(from, to), "r.ron").unwrap_err();
            assert!(err.to_string().contains(says), "{to}: {err}");
            assert!(err.to_string().contains("r.ron:"), "located: {err}");
        }
    }

    #[test]
    fn loads_devices_with_their_raw_config_and_its_position() {
        let rig = Rig::parse(RIG, "/rigs/bench.ron").unwrap();
        assert_eq!(rig.name, "bench");
        assert_eq!(rig.plugin_dirs, vec![PathBuf::from("/rigs/plugins")]);
        let gripper = &rig.devices()[0];
        assert_eq!(
            (gripper.name.as_str(), gripper.kind),
            ("gripper", DeviceKind::Hand)
        );
        assert!(gripper.config.text.starts_with("(max_aperture_m: 0.085,"));
        assert_eq!((gripper.config.line, gripper.config.col), (11, 21));
        assert_eq!(gripper.config.rig_position(2, 17), (12, 17));
        assert_eq!(gripper.config.rig_position(1, 3), (11, 23));
        // From the whitespace ron reports to the value after it, across lines too.
        assert_eq!(gripper.config.rig_position(1, 24), (12, 17));
        assert_eq!(gripper.position, (6, 19));
        assert_eq!(gripper.limits.max_grip_force_n, Some(40.0));
        assert_eq!(gripper.watchdog, WatchdogSettings::default());
    }

    #[test]
    fn syntax_errors_name_file_line_and_column() {
        let broken = RIG.replace("rate_hz: 100.0", "rate_hz: fast");
        let err = Rig::parse(&broken, "bench.ron").unwrap_err();
        assert_eq!(err.position.map(|p| p.0), Some(10));
        assert!(err.to_string().starts_with("bench.ron:10:"), "{err}");
    }

    #[test]
    fn unknown_kinds_are_refused_with_their_position() {
        let broken = RIG.replace("kind: hand", "kind: gripper");
        let err = Rig::parse(&broken, "bench.ron").unwrap_err();
        assert!(err.to_string().starts_with("bench.ron:7:"), "{err}");
    }

    #[test]
    fn hands_without_a_grip_force_limit_are_refused() {
        let broken = RIG.replace("max_grip_force_n: 40.0,", "");
        let err = Rig::parse(&broken, "bench.ron").unwrap_err();
        assert_eq!(
            err.to_string(),
            "bench.ron:6:19: device `gripper`: a hand's limits need max_grip_force_n"
        );
    }

    #[test]
    fn plugin_paths_are_refused() {
        let broken = RIG.replace("\"tendon-plugin-example\"", "\"/tmp/evil.so\"");
        let err = Rig::parse(&broken, "bench.ron").unwrap_err();
        assert!(err.message.contains("name a plugin, not a path"), "{err}");
    }

    #[test]
    fn an_arms_joints_need_an_acceleration_limit_and_a_hands_do_not() {
        // The same joint list on an arm: arm commands carry accelerations.
        let arm = RIG.replace("kind: hand", "kind: arm");
        let err = Rig::parse(&arm, "bench.ron").unwrap_err();
        assert_eq!(
            err.to_string(),
            "bench.ron:6:19: device `gripper`: joint limit `aperture` needs a max_acceleration \
             (rad/s²): an arm's commands carry accelerations, and the envelope holds them to it"
        );
        let limited = arm.replace("max_speed: 0.1)", "max_speed: 0.1, max_acceleration: 0.5)");
        let rig = Rig::parse(&limited, "bench.ron").unwrap();
        assert_eq!(rig.devices[0].limits.joints[0].max_acceleration, Some(0.5));
        for bad in ["0.0", "-1.0", "inf"] {
            let broken = arm.replace(
                "max_speed: 0.1)",
                &format!("max_speed: 0.1, max_acceleration: {bad})"),
            );
            let err = Rig::parse(&broken, "bench.ron").unwrap_err();
            assert!(
                err.message.contains("must be finite and positive"),
                "{bad}: {err}"
            );
        }
        assert!(Rig::parse(RIG, "bench.ron").is_ok());
    }

    #[test]
    fn inverted_joint_limits_are_refused() {
        let broken = RIG.replace("min: 0.0, max: 0.085", "min: 0.1, max: 0.0");
        let err = Rig::parse(&broken, "bench.ron").unwrap_err();
        assert!(err.message.contains("joint limit `aperture`"), "{err}");
    }
}

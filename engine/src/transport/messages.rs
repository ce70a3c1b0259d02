//! The payload of every key in [`super::keys`], and the one codec they are written in:
//! [`tendon_plugin_api::codec`] (postcard behind a version byte), the same bytes the plugin
//! ABI uses. postcard is not self-describing, so a reader knows a payload's type from its key
//! ([`super::keys::Topic`]); [`describe`] does exactly that for `tendon echo`.

use serde::{Deserialize, Serialize};
use tendon_plugin_api::{
    DeviceCommand, DeviceDescription, DeviceKind, DeviceState, codec::CodecError,
};

use super::keys::Topic;
use crate::host::DeviceStatus;

/// A device's status as it travels (mirrors [`DeviceStatus`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Health {
    Starting,
    Running,
    SafeStopped(String),
    /// A fault the device can be reset from (see [`DeviceStatus::DeviceFault`]).
    DeviceFault {
        code: Option<u32>,
        message: String,
    },
    Faulted(String),
    Stopped,
}

impl From<&DeviceStatus> for Health {
    fn from(s: &DeviceStatus) -> Self {
        match s {
            DeviceStatus::Starting => Health::Starting,
            DeviceStatus::Running => Health::Running,
            DeviceStatus::SafeStopped(r) => Health::SafeStopped(r.clone()),
            DeviceStatus::DeviceFault { code, message } => Health::DeviceFault {
                code: *code,
                message: message.clone(),
            },
            DeviceStatus::Faulted(m) => Health::Faulted(m.clone()),
            DeviceStatus::Stopped => Health::Stopped,
        }
    }
}

impl std::fmt::Display for Health {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Health::Starting => f.write_str("starting"),
            Health::Running => f.write_str("running"),
            Health::SafeStopped(r) => write!(f, "safe-stopped: {r}"),
            Health::DeviceFault { code, message } => {
                write!(f, "device fault")?;
                if let Some(code) = code {
                    write!(f, " (code {code})")?;
                }
                write!(f, ": {message}")
            }
            Health::Faulted(m) => write!(f, "faulted: {m}"),
            Health::Stopped => f.write_str("stopped"),
        }
    }
}

/// `tendon/<rig>/dev/<device>/state`: the device's samples since the previous message, and
/// its status. Published by the host when the device produces new samples or its status
/// changes (a status change alone comes with no samples).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateMsg {
    pub health: Health,
    /// Oldest first, numbered by the host without gaps: a gap between two messages is
    /// samples the host's queue dropped before it could publish them, or messages the
    /// transport lost, and clients count it.
    pub samples: Vec<SampleMsg>,
}

impl StateMsg {
    /// A message of one sample, `sequence` both by the host and by the device, `age_ns` old,
    /// taken at device time 0 (for tests and tools that publish like a host).
    pub fn one(health: Health, sequence: u64, age_ns: u64, state: DeviceState) -> StateMsg {
        StateMsg {
            health,
            samples: vec![SampleMsg {
                sequence,
                age_ns,
                stamp_unix_ns: 0,
                device_time_ns: 0,
                device_sequence: sequence,
                status: 0,
                state,
            }],
        }
    }

    /// The newest sample's number, if the message carries any.
    pub fn newest_sequence(&self) -> Option<u64> {
        self.samples.last().map(|s| s.sequence)
    }
}

/// One sample of a device as it travels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleMsg {
    /// The host's count of the device's samples (from 1).
    pub sequence: u64,
    /// How old the sample was when the host published it (ns). A receiver dates it as
    /// `arrival - age_ns`: no clock synchronisation is needed across machines, and the time
    /// in flight is not counted (µs on one machine).
    pub age_ns: u64,
    /// Wall-clock time the host received it (ns since the Unix epoch), for people and logs.
    pub stamp_unix_ns: u64,
    /// When the device took it, by the device's own clock (ns, arbitrary origin).
    pub device_time_ns: u64,
    /// Its number in the device's own stream.
    pub device_sequence: u64,
    /// The device's status word with it (0: nothing to report).
    pub status: u32,
    pub state: DeviceState,
}

/// The request of the `tendon/<rig>/session` queryable: a run asks the rig's host for the
/// origin its commands will carry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionMsg {
    /// The tree that will command, for the host's log.
    pub tree: String,
}

/// The reply of `tendon/<rig>/session`: the origin the host issued. It refuses a command whose
/// origin it did not issue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionGrantMsg {
    pub origin: u64,
    /// Who issued it: program, pid, zenoh id.
    pub host: String,
}

/// `tendon/<rig>/dev/<device>/cmd`: a command from a tree's device client.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandMsg {
    /// The origin the rig's host issued the sending run (`tendon/<rig>/session`): acks reach
    /// their sender by it, and the e-stop latch remembers runs by it.
    pub origin: u64,
    /// The client's command counter (from 1).
    pub sequence: u64,
    pub command: DeviceCommand,
}

/// `tendon/<rig>/dev/<device>/ack`: whether the host accepted a command (safety envelope,
/// device status, kind); the error is the reason a leaf fails with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AckMsg {
    pub origin: u64,
    pub sequence: u64,
    /// `Ok(n)`: accepted, and every reading with sequence `n` or later was taken after the
    /// device's driver got the command (earlier ones may predate it).
    pub result: Result<u64, String>,
}

/// The reply of a host's `tendon/<rig>/host/<zid>/claim` queryable: who serves the rig
/// (see [`super::rig_claim`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HostClaimMsg {
    /// The program, its pid and its zenoh id.
    pub identity: String,
    /// When it claimed the rig (ns since the Unix epoch): of two hosts still starting, the
    /// earlier claim keeps the rig.
    pub claimed_unix_ns: u64,
    /// Whether it has finished its check and serves the rig: one that serves keeps it.
    pub serving: bool,
}

/// The reply of the `tendon/<rig>/dev/<device>/info` queryable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InfoMsg {
    pub rig: String,
    pub device: String,
    /// Who serves it: the host's program, pid and zenoh id.
    pub host: String,
    pub kind: DeviceKind,
    pub plugin: String,
    pub driver: String,
    pub rate_hz: f64,
    /// A reading older than this is refused by every client (ns).
    pub max_age_ns: u64,
    /// How many samples the host holds for its publisher, and each client for its readers:
    /// a reader that falls further behind is told how many it missed.
    pub queue_depth: u64,
    /// Samples the device numbered that never reached the host, so far.
    pub device_lost: u64,
    /// The host's watchdog: a moving device with no command for this long is stopped (s).
    pub command_timeout_s: f64,
    pub health: Health,
    /// True for a simulated rig stepped in lock-step over `sim/step`.
    pub simulated: bool,
    /// The safety envelope, as text.
    pub limits: String,
    pub description: Option<DeviceDescription>,
    /// Where the rig fixes the device to another (a hand to its arm's tool frame).
    pub mounted_on: Option<crate::host::Mount>,
}

/// `tendon/<rig>/tree/<tree>/status`: one node's status transition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreeStatusMsg {
    pub tree: String,
    /// Time on the tree's clock (s).
    pub clock_s: f64,
    pub node: u32,
    pub path: String,
    pub from: String,
    pub to: String,
}

/// `tendon/<rig>/tree/<tree>/bb/<key>`: a blackboard value, as JSON text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlackboardMsg {
    pub tree: String,
    pub key: String,
    pub version: u64,
    pub value_json: String,
}

/// `tendon/<rig>/tree/<tree>/failure`: why a device leaf failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureMsg {
    pub tree: String,
    pub node: String,
    pub reason: String,
}

/// `tendon/<rig>/estop`: halt every device of the rig now.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstopMsg {
    pub reason: String,
    /// Who pressed it (e.g. `tendon stop` on host x, pid y).
    pub origin: String,
}

/// The reply of the `tendon/<rig>/estop` queryable: a host halted the rig and latched the
/// e-stop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstopAckMsg {
    /// The host that acknowledged (program, pid, zenoh id).
    pub host: String,
    /// The devices it halted.
    pub halted: Vec<String>,
    /// The latch as it now stands: who pressed, and why.
    pub latched: String,
}

/// `tendon/<rig>/estop/state`: the host's e-stop latch, published when it changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstopStateMsg {
    pub host: String,
    /// `Some(who and why)` while latched; `None` once released.
    pub latched: Option<String>,
}

/// The request of the `tendon/<rig>/reset` queryable: release the e-stop latch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResetMsg {
    /// Who releases it (e.g. `tendon reset`, pid y).
    pub origin: String,
}

/// The reply of the `tendon/<rig>/reset` queryable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResetAckMsg {
    pub host: String,
    /// The latch it released, or `None`: the rig was not e-stopped.
    pub released: Option<String>,
}

/// The request of the `tendon/<rig>/sim/reset` queryable: start a new trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimResetMsg {
    /// The world file, as its text (the tree side chooses it, so a split run is as
    /// reproducible as a one-process run), or `None` for the host's own.
    pub world: Option<String>,
    pub seed: u64,
}

/// The request of the `tendon/<rig>/sim/step` queryable: advance the world by `dt_ns`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimStepMsg {
    pub step: u64,
    pub dt_ns: u64,
}

/// The reply of `sim/reset` and `sim/step`: the world's step count, or why it could not.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimReplyMsg {
    pub result: Result<u64, String>,
    /// Each device's reading sequence once the world reached this step: the tree waits for
    /// these before its tick, so it reads the world as of the step.
    pub readings: Vec<(String, u64)>,
}

/// `tendon/<rig>/sim/truth`: the simulated world's ground truth, as JSON text (for tests and
/// reports, never for leaves).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimTruthMsg {
    pub step: u64,
    pub json: String,
}

/// What travels on `sim/reset` and `sim/step`, requests and replies alike (one enum, so that
/// a reader of either key can tell a request from a reply).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SimMsg {
    Reset(SimResetMsg),
    Step(SimStepMsg),
    Reply(SimReplyMsg),
}

/// Encodes a message with the project codec.
pub fn encode<T: Serialize>(msg: &T) -> Vec<u8> {
    // postcard cannot fail on these types (no maps with non-string keys, no unsized
    // sequences); an empty payload would be refused by every reader.
    tendon_plugin_api::codec::encode(msg).unwrap_or_default()
}

/// Decodes a message written by [`encode`].
pub fn decode<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, CodecError> {
    tendon_plugin_api::codec::decode(bytes)
}

/// Decodes the payload of `key` by its topic and renders it as one line of JSON: what
/// `tendon echo` prints. Errors say what the key is and why the bytes do not decode.
pub fn describe(key: &str, bytes: &[u8]) -> Result<String, String> {
    let topic = Topic::parse(key).ok_or_else(|| format!("`{key}` is not a tendon key"))?;
    fn show<T: serde::de::DeserializeOwned + Serialize>(
        topic: &Topic,
        bytes: &[u8],
    ) -> Result<String, String> {
        let msg: T = decode(bytes).map_err(|e| format!("cannot decode a {topic}: {e}"))?;
        serde_json::to_string(&msg).map_err(|e| format!("cannot render a {topic}: {e}"))
    }
    match &topic {
        Topic::DeviceToken { .. } | Topic::TreeToken { .. } | Topic::HostToken { .. } => {
            Ok("alive".to_string())
        }
        Topic::HostClaim { .. } => show::<HostClaimMsg>(&topic, bytes),
        Topic::State { .. } => show::<StateMsg>(&topic, bytes),
        Topic::Command { .. } => show::<CommandMsg>(&topic, bytes),
        Topic::Ack { .. } => show::<AckMsg>(&topic, bytes),
        Topic::Info { .. } => show::<InfoMsg>(&topic, bytes),
        Topic::TreeStatus { .. } => show::<TreeStatusMsg>(&topic, bytes),
        Topic::TreeFailure { .. } => show::<FailureMsg>(&topic, bytes),
        Topic::Blackboard { .. } => show::<BlackboardMsg>(&topic, bytes),
        Topic::SimReset { .. } | Topic::SimStep { .. } => show::<SimMsg>(&topic, bytes),
        Topic::SimTruth { .. } => show::<SimTruthMsg>(&topic, bytes),
        Topic::Estop { .. } => show::<EstopMsg>(&topic, bytes),
        Topic::EstopState { .. } => show::<EstopStateMsg>(&topic, bytes),
    }
}

/// Nanoseconds since the Unix epoch, now (0 if the clock is before 1970).
pub fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

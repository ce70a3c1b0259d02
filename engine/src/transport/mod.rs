//! The zenoh transport: how leaves and drivers talk.
#![doc = include_str!("README.md")]

/// The device message types the clients speak (re-exported for leaf crates).
pub use tendon_plugin_api as api;

pub mod clients;
pub mod host_side;
pub mod keys;
pub mod messages;
pub mod query;
pub mod rig_claim;
pub mod secure;
pub mod session;
pub mod stop_socket;
pub mod tree_side;

pub use clients::{
    ArmClient, Batch, CommandId, DeviceError, DeviceLink, HandClient, MotionClient,
    ProximityClient, Sample, StateOf, Stream, TactileClient, WrenchClient,
};
pub use host_side::{
    BridgeError, BridgeOptions, HostBridge, LocalSimulation, SimControl, default_max_age,
};
pub use keys::{RigKeys, Topic};
pub use messages::describe;
pub use session::{Mode, SessionError, SessionOptions};
#[cfg(feature = "ground-truth")]
pub use tree_side::SimLink;
#[cfg(not(feature = "ground-truth"))]
pub(crate) use tree_side::SimLink;
pub use tree_side::{StatusPublisher, TreeOptions, TreeTransport, TreeTransportError};

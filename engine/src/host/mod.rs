//! The driver host: how vendor hardware reaches tendon.
//!
//! - [`rig`]: rig files — the devices, their plugins, drivers, configs and limits.
//! - [`search`] and [`workspace_build`]: where plugin libraries are found, and building the
//!   workspace's own plugins so that one `cargo run` produces what it loads.
//! - [`loader`]: loading a plugin library and checking its declaration (refusals with reasons).
//! - [`driver`]: a driver instance behind safe methods over the C ABI.
//! - [`envelope`]: the safety envelope every command passes before a driver sees it.
//! - [`kinematics`]: an arm's forward and inverse kinematics from its description, for the
//!   envelope's path checks.
//! - [`reading`]: the shape and finiteness every reading must have before anyone uses it.
//! - [`device`]: one device's I/O loop and watchdog on its own thread.
//! - [`sample_queue`]: every sample kept for every consumer, or counted as missed.
//! - [`hung_driver`]: halting a device whose driver call hangs, through its emergency stop.
//! - [`driver_host`]: [`DriverHost`], the API the engine (and later the transport) uses.
//! - [`sim_control`]: [`PluginSimulation`], a plugin's lock-step simulation control (`sim/reset`,
//!   `sim/step`, `sim/truth`) for a rig of simulated devices.
//!
//! The ABI itself is documented in the `tendon-plugin-api` crate.

pub mod config_paths;
pub mod device;
pub mod driver;
pub mod driver_host;
pub mod emergency;
pub mod envelope;
pub(crate) mod hung_driver;
pub mod kinematics;
pub mod loader;
pub mod reading;
pub mod rig;
pub mod sample_queue;
pub mod search;
pub mod sim_control;
pub mod workspace_build;

pub use device::{DeviceStatus, StateSample};
pub use driver_host::{DriverHost, HostError, Location, Rejected};
pub use envelope::{SafetyEnvelope, Violation};
pub use loader::{LoadError, Plugin, load_plugin};
pub use rig::{DeviceSpec, Limits, Mount, Rig, RigError};
pub use search::{PLUGIN_PATH_ENV, PluginSearch, SearchOrigin};
pub use sim_control::{PluginSimulation, SimulationError, SimulationMix};
pub use workspace_build::WorkspaceBuild;

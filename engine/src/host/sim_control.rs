//! Lock-step simulation control over the plugin ABI: [`PluginSimulation`] wraps the optional
//! simulation interface a plugin exports (`tendon_plugin_simulation_v1`, see the
//! `tendon_plugin_api::simulation` docs) behind safe methods — `reset`, `step`, `truth`. The
//! transport serves it as the rig's `SimControl` (`transport::host_side::HostSimulation`, which
//! adds the freshness barrier: after each step, every device has read the new world). The host
//! does not depend on the transport: the chain runs plugin api ← loader ← devices ← driver
//! host ← transport.
//!
//! A rig's simulated devices come from one plugin and share its world, so
//! [`DriverHost::simulation`](super::DriverHost::simulation) hands out one `PluginSimulation`
//! per host. A rig that mixes devices of a simulation plugin with devices of real hardware (or
//! of two simulation plugins) gets a [`SimulationMix`] instead, saying which devices are which:
//! stepping one world in lock-step while real devices run in real time would make a run
//! neither deterministic nor physical.
//!
//! Every call crosses as the ABI prescribes — the world as UTF-8 bytes, the truth as UTF-8
//! JSON bytes freed by the plugin, errors as C strings freed by the plugin — and a panic in the
//! simulation is caught on the plugin side and arrives here as [`SimulationError::Panicked`].

use std::{
    ffi::{CStr, c_char},
    fmt,
    time::Duration,
};

use tendon_plugin_api::abi::{ByteBuffer, CallStatus, SimulationDeclaration};

use tendon_plugin_api::DeviceCommand;

use super::{
    device::{DeviceShared, DeviceStatus},
    loader::Plugin,
};

/// A loaded plugin's lock-step simulation control.
///
/// Got from [`DriverHost::simulation`](super::DriverHost::simulation), it also knows the rig's
/// devices, and [`step`](Self::step) first writes every command the host accepted to its
/// driver — so which step a command lands in depends on when it was sent relative to the step
/// calls, not on how the device threads happened to be scheduled. A step runs its devices'
/// cycles on the calling thread (delivery before the world moves, a reading after), so that a
/// run's readings are one per step and device, whatever the machine's load.
pub struct PluginSimulation {
    plugin: &'static Plugin,
    declaration: &'static SimulationDeclaration,
    /// The rig devices whose commands a step waits for.
    devices: Vec<std::sync::Arc<DeviceShared>>,
    /// Simulated time stepped so far (µs): the devices' watchdogs count it.
    stepped_us: std::sync::Arc<std::sync::atomic::AtomicU64>,
}

impl fmt::Debug for PluginSimulation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PluginSimulation")
            .field("plugin", &self.plugin.name)
            .finish_non_exhaustive()
    }
}

/// A simulation call that failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SimulationError {
    /// The simulation refused the call (a bad world text, a bad step, no open devices...).
    #[error("plugin `{plugin}`: {message}")]
    Refused { plugin: String, message: String },
    /// The simulation panicked; the plugin's glue caught it.
    #[error("plugin `{plugin}`: {message}")]
    Panicked { plugin: String, message: String },
    /// The plugin broke the ABI contract (unknown status, missing message, not UTF-8).
    #[error("plugin `{plugin}` broke the simulation ABI: {message}")]
    Protocol { plugin: String, message: String },
    /// The host could not express the request across the ABI.
    #[error("plugin `{plugin}`: {message}")]
    Request { plugin: String, message: String },
}

/// Why a rig has no single simulation to step.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SimulationMix {
    #[error(
        "rig `{rig}` mixes simulated and real devices: {} from plugin `{plugin}` share its \
         simulated world, stepped in lock-step, but {} run in real time; a lock-step run of \
         this rig would be neither deterministic nor physical — use only simulated devices, \
         or run the rig without lock-step control",
        list(.simulated), list_with_plugins(.real)
    )]
    SimulatedAndReal {
        rig: String,
        plugin: String,
        simulated: Vec<String>,
        /// (device, plugin)
        real: Vec<(String, String)>,
    },
    #[error(
        "rig `{rig}` has devices of several simulation plugins ({}), each with its own world; \
         lock-step control steps one — take every simulated device from one plugin",
        list_with_plugins(.devices)
    )]
    SeveralSimulations {
        rig: String,
        /// (device, plugin)
        devices: Vec<(String, String)>,
    },
}

fn list(devices: &[String]) -> String {
    let quoted: Vec<String> = devices.iter().map(|d| format!("`{d}`")).collect();
    format!(
        "device{} {}",
        if devices.len() == 1 { "" } else { "s" },
        quoted.join(", ")
    )
}

fn list_with_plugins(devices: &[(String, String)]) -> String {
    devices
        .iter()
        .map(|(device, plugin)| format!("`{device}` ({plugin})"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Takes the plugin's error message, if it wrote one, and frees it in the plugin.
fn take_message(declaration: &SimulationDeclaration, text: *mut c_char) -> Option<String> {
    if text.is_null() {
        return None;
    }
    // Safety: a nul-terminated string from the plugin's glue, freed exactly once, here.
    let message = unsafe { CStr::from_ptr(text) }
        .to_string_lossy()
        .into_owned();
    unsafe { (declaration.free_string)(text) };
    Some(message)
}

impl PluginSimulation {
    pub(crate) fn new(
        plugin: &'static Plugin,
        declaration: &'static SimulationDeclaration,
    ) -> PluginSimulation {
        PluginSimulation {
            plugin,
            declaration,
            devices: Vec::new(),
            stepped_us: Default::default(),
        }
    }

    /// The same control, synchronised with the rig's device loops.
    pub(crate) fn with_devices(mut self, devices: Vec<std::sync::Arc<DeviceShared>>) -> Self {
        for d in &devices {
            d.use_sim_clock(self.stepped_us.clone());
        }
        self.devices = devices;
        self
    }

    /// Reads every device of the rig afresh (on the calling thread, see
    /// `DeviceShared::cycle_here`), so that
    /// [`DriverHost::latest_state`](super::DriverHost::latest_state) shows the world as of the
    /// last step. (A faulted or stopped device is not waited for.)
    pub fn await_fresh_readings(&self) -> Result<(), SimulationError> {
        for device in &self.devices {
            device.read_fresh_here();
        }
        Ok(())
    }

    fn request_error(&self, message: String) -> SimulationError {
        SimulationError::Request {
            plugin: self.plugin.name.clone(),
            message,
        }
    }

    /// The plugin whose world this controls.
    pub fn plugin(&self) -> &'static Plugin {
        self.plugin
    }

    fn failure(&self, status: CallStatus, error: *mut c_char) -> SimulationError {
        let plugin = self.plugin.name.clone();
        let message = take_message(self.declaration, error);
        match (status, message) {
            (CallStatus::ERROR, Some(message)) => SimulationError::Refused { plugin, message },
            (CallStatus::PANIC, Some(message)) => SimulationError::Panicked { plugin, message },
            (CallStatus(status), message) => SimulationError::Protocol {
                plugin,
                message: format!(
                    "call status {status} with {}",
                    message.map_or("no message".to_string(), |m| format!("message: {m}"))
                ),
            },
        }
    }

    /// Starts a new trial: rebuilds the world from `world` (a world file's text) or, with
    /// `None`, from the world file the rig's devices name, seeded with `seed`; commands still
    /// pending are dropped. Returns the step count (0).
    ///
    /// A device the old world brought into a fault it can be reset from (an arm's protective
    /// stop) is sent a `ResetFault`, written at its next cycle: the fault was the old world's,
    /// and a trial must not inherit it from the trials before it.
    pub fn reset(&self, world: Option<&str>, seed: u64) -> Result<u64, SimulationError> {
        let (ptr, len) = world.map_or((std::ptr::null(), 0), |text| (text.as_ptr(), text.len()));
        let (mut steps, mut error) = (0u64, std::ptr::null_mut());
        // Safety: `len` readable bytes (or null) and valid output slots for the call.
        let status = unsafe { (self.declaration.reset)(ptr, len, seed, &mut steps, &mut error) };
        if status != CallStatus::OK {
            return Err(self.failure(status, error));
        }
        for device in &self.devices {
            if matches!(device.status(), DeviceStatus::DeviceFault { .. }) {
                device
                    .admit(DeviceCommand::ResetFault, None)
                    .map_err(|refused| self.request_error(refused.0))?;
            }
        }
        Ok(steps)
    }

    /// Writes every command the host accepted to its driver, then applies the
    /// commands the devices accepted since the last step and advances the world by `dt`.
    /// Returns the new step count.
    pub fn step(&self, dt: Duration) -> Result<u64, SimulationError> {
        for device in &self.devices {
            device.deliver_here();
        }
        let dt_ns = u64::try_from(dt.as_nanos()).map_err(|_| SimulationError::Request {
            plugin: self.plugin.name.clone(),
            message: format!("a step of {dt:?} is too long to pass as nanoseconds"),
        })?;
        let (mut steps, mut error) = (0u64, std::ptr::null_mut());
        // Safety: valid output slots for the call.
        let status = unsafe { (self.declaration.step)(dt_ns, &mut steps, &mut error) };
        match status {
            CallStatus::OK => {
                let us = u64::try_from(dt.as_micros()).unwrap_or(u64::MAX);
                self.stepped_us
                    .fetch_add(us, std::sync::atomic::Ordering::SeqCst);
                Ok(steps)
            }
            status => Err(self.failure(status, error)),
        }
    }

    /// The ground truth now, as JSON text — for tests and reports, never for leaves.
    pub fn truth(&self) -> Result<String, SimulationError> {
        let (mut out, mut error) = (ByteBuffer::EMPTY, std::ptr::null_mut());
        // Safety: valid output slots for the call.
        let status = unsafe { (self.declaration.truth)(&mut out, &mut error) };
        if status != CallStatus::OK {
            return Err(self.failure(status, error));
        }
        // Safety: the buffer came from the plugin's glue and is freed exactly once, here.
        let bytes = unsafe { out.as_bytes() }.to_vec();
        unsafe { (self.declaration.free_buffer)(out) };
        String::from_utf8(bytes).map_err(|e| SimulationError::Protocol {
            plugin: self.plugin.name.clone(),
            message: format!("the truth is not UTF-8: {e}"),
        })
    }
}

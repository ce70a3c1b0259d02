//! The driver host: opens every device of a rig on its own I/O thread and is the only way to
//! reach them — commands go in through [`DriverHost::send`], which checks them against the
//! device's safety envelope first; readings come out through [`DriverHost::latest_state`].
//! Both are non-blocking, so a tree tick (or, later, a transport callback) can call them.
//!
//! Faults stay local. A driver that reports an error or panics faults its own device (see
//! [`super::device`]). A driver call that does not return within the device's
//! `call_timeout_s` is found by the host's supervisor thread, which faults the device and gives
//! up on its I/O thread: a thread cannot be killed, so it is left blocked in the plugin (the
//! plugin stays loaded, so that is safe) and the host carries on without it; the device's
//! motion is then stopped through the driver's emergency stop (see [`super::hung_driver`]).

use std::{
    fmt,
    path::{Path, PathBuf},
    sync::{Arc, Mutex},
    thread::JoinHandle,
    time::{Duration, Instant},
};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use tendon_plugin_api::{DeviceCommand, DeviceDescription, DeviceKind};

use super::{
    config_paths,
    device::{DeviceShared, DeviceStatus, DriverCall, RefusalReply, StateSample, run_device},
    driver::check_config,
    envelope::Violation,
    hung_driver,
    loader::{DriverInfo, LoadError, Plugin, load_plugin},
    rig::Rig,
    sample_queue::Taken,
    search::{PluginSearch, library_file_name},
    sim_control::{PluginSimulation, SimulationMix},
    workspace_build::BuildError,
};

/// A place in a rig file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub path: PathBuf,
    pub line: usize,
    pub col: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.path.display(), self.line, self.col)
    }
}

/// Why the host could not start a rig. Each names the rig-file place of the device concerned.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HostError {
    #[error(transparent)]
    Build(#[from] BuildError),
    #[error(
        "{at}: device `{device}`: plugin `{plugin}` not found: no {file_name} in {searched}; \
         build it, or point tendon at its directory with --plugin-dir DIR or TENDON_PLUGIN_PATH"
    )]
    PluginNotFound {
        at: Location,
        device: String,
        plugin: String,
        file_name: String,
        searched: String,
    },
    #[error("{at}: device `{device}`: {source}")]
    Load {
        at: Location,
        device: String,
        source: LoadError,
    },
    #[error(
        "{at}: device `{device}`: plugin `{plugin}` has no driver `{driver}`; it provides: \
         {available}"
    )]
    UnknownDriver {
        at: Location,
        device: String,
        plugin: String,
        driver: String,
        available: String,
    },
    #[error(
        "{at}: device `{device}` is declared with kind {declared}, but driver `{driver}` drives \
         kind {driven}"
    )]
    KindMismatch {
        at: Location,
        device: String,
        driver: String,
        declared: DeviceKind,
        driven: DeviceKind,
    },
    #[error(
        "{at}: device `{device}`: config does not fit driver `{driver}`: {message}; the driver \
         expects {schema}"
    )]
    Config {
        at: Location,
        device: String,
        driver: String,
        message: String,
        schema: String,
    },
    #[error("cannot start a thread for device `{device}`: {message}")]
    Spawn { device: String, message: String },
}

/// Why a command did not reach its device. The text is the reason a leaf fails with.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Rejected {
    #[error("no device `{device}` in rig `{rig}` (devices: {known})")]
    UnknownDevice {
        rig: String,
        device: String,
        known: String,
    },
    #[error("device `{device}` is of kind {kind} and cannot take a command for kind {command}")]
    WrongKind {
        device: String,
        kind: DeviceKind,
        command: &'static str,
    },
    #[error("device `{device}`: command outside the safety envelope: {violation}")]
    Envelope {
        device: String,
        violation: Violation,
    },
    #[error("device `{device}` is faulted: {message}")]
    Faulted { device: String, message: String },
    #[error(
        "device `{device}` reports a fault{}: {message}; it takes only Stop and ResetFault until \
         a reset clears it",
        code.map(|c| format!(" (code {c})")).unwrap_or_default()
    )]
    DeviceFault {
        device: String,
        code: Option<u32>,
        message: String,
    },
    #[error("device `{device}` is stopped")]
    Stopped { device: String },
    #[error("device `{device}` reports no fault to reset")]
    NoFault { device: String },
}

struct DeviceSlot {
    shared: Arc<DeviceShared>,
    thread: Option<JoinHandle<()>>,
}

/// A running rig. Dropping it stops every device.
pub struct DriverHost {
    rig: String,
    devices: Vec<DeviceSlot>,
    /// Dropping it tells every device loop to stop.
    stop_devices: Option<Sender<()>>,
    /// Dropping it stops the supervisor.
    stop_supervisor: Option<Sender<()>>,
    /// The threads halting abandoned devices through their emergency stops: waited for when
    /// the host stops, so the process does not exit before the halt.
    emergencies: Arc<Mutex<Vec<JoinHandle<()>>>>,
    supervisor: Option<JoinHandle<()>>,
    /// The rig's lock-step simulation, decided once at start.
    simulation: Result<Option<Arc<PluginSimulation>>, SimulationMix>,
}

/// The simulation of a rig whose devices come from `device_plugins` (device, plugin).
fn rig_simulation(
    rig: &str,
    device_plugins: &[(String, &'static Plugin)],
) -> Result<Option<PluginSimulation>, SimulationMix> {
    let simulated: Vec<&(String, &'static Plugin)> = device_plugins
        .iter()
        .filter(|(_, plugin)| plugin.simulation().is_some())
        .collect();
    let Some((_, first)) = simulated.first() else {
        return Ok(None);
    };
    if simulated.iter().any(|(_, p)| p.path != first.path) {
        return Err(SimulationMix::SeveralSimulations {
            rig: rig.to_string(),
            devices: simulated
                .iter()
                .map(|(d, p)| (d.clone(), p.name.clone()))
                .collect(),
        });
    }
    if simulated.len() < device_plugins.len() {
        return Err(SimulationMix::SimulatedAndReal {
            rig: rig.to_string(),
            plugin: first.name.clone(),
            simulated: simulated.iter().map(|(d, _)| d.clone()).collect(),
            real: device_plugins
                .iter()
                .filter(|(_, p)| p.simulation().is_none())
                .map(|(d, p)| (d.clone(), p.name.clone()))
                .collect(),
        });
    }
    Ok(first.simulation())
}

impl DriverHost {
    /// Loads every plugin the rig needs, checks every driver and config, and only then opens
    /// and starts each device on its own thread. Returns once every device is running or
    /// faulted (a device whose driver fails to open or start is faulted, not an error: the
    /// rig was valid, the hardware was not there).
    // Runs once per rig; a large error with the whole story is worth more than a small one.
    #[allow(clippy::result_large_err)]
    pub fn start(rig: &Rig, search: &PluginSearch) -> Result<DriverHost, HostError> {
        if let Some(workspace) = search.workspace_build() {
            workspace.build_plugins(&rig.plugins())?;
        }
        let mut resolved: Vec<(Arc<DeviceShared>, &'static DriverInfo)> = Vec::new();
        let mut device_plugins: Vec<(String, &'static Plugin)> = Vec::new();
        for device in rig.devices() {
            let at = Location {
                path: rig.path.clone(),
                line: device.position.0,
                col: device.position.1,
            };
            let path = search
                .find(&device.plugin)
                .ok_or_else(|| HostError::PluginNotFound {
                    at: at.clone(),
                    device: device.name.clone(),
                    plugin: device.plugin.clone(),
                    file_name: library_file_name(&device.plugin)
                        .to_string_lossy()
                        .into_owned(),
                    searched: search.describe(),
                })?;
            let plugin = load_plugin(&path).map_err(|source| HostError::Load {
                at: at.clone(),
                device: device.name.clone(),
                source,
            })?;
            let info = plugin
                .driver(&device.driver)
                .ok_or_else(|| HostError::UnknownDriver {
                    at: at.clone(),
                    device: device.name.clone(),
                    plugin: device.plugin.clone(),
                    driver: device.driver.clone(),
                    available: plugin.driver_names().join(", "),
                })?;
            if info.kind != device.kind {
                return Err(HostError::KindMismatch {
                    at,
                    device: device.name.clone(),
                    driver: info.name.clone(),
                    declared: device.kind,
                    driven: info.kind,
                });
            }
            check_config(info, &device.config.text).map_err(|error| {
                let (line, col) = device.config.rig_position(error.line, error.col);
                HostError::Config {
                    at: Location {
                        path: rig.path.clone(),
                        line,
                        col,
                    },
                    device: device.name.clone(),
                    driver: info.name.clone(),
                    message: error.message,
                    schema: info.config_schema.clone(),
                }
            })?;
            // Checked as written (its errors point into the rig file), opened with its
            // path fields resolved against the rig file.
            let mut opened = device.clone();
            opened.config.text = config_paths::resolve(
                &device.config.text,
                &config_paths::path_fields(&info.config_schema),
                rig.path.parent().unwrap_or(Path::new("")),
            );
            resolved.push((Arc::new(DeviceShared::new(opened)), info));
            device_plugins.push((device.name.clone(), plugin));
        }

        let (stop_devices, stop_signal) = crossbeam_channel::bounded::<()>(0);
        let emergencies = Arc::new(Mutex::new(Vec::new()));
        let (stop_supervisor, supervisor_signal) = crossbeam_channel::bounded::<()>(0);
        let shared: Vec<Arc<DeviceShared>> = resolved.iter().map(|(s, _)| s.clone()).collect();
        super::emergency::register(&shared);
        let supervisor = std::thread::Builder::new()
            .name("tendon-host-supervisor".to_string())
            .spawn({
                let emergencies = emergencies.clone();
                move || supervise(shared, supervisor_signal, emergencies)
            })
            .map_err(|e| HostError::Spawn {
                device: "(supervisor)".to_string(),
                message: e.to_string(),
            })?;
        let mut host = DriverHost {
            rig: rig.name.clone(),
            devices: Vec::new(),
            stop_devices: Some(stop_devices),
            stop_supervisor: Some(stop_supervisor),
            emergencies,
            supervisor: Some(supervisor),
            simulation: rig_simulation(&rig.name, &device_plugins).map(|simulation| {
                let devices = resolved.iter().map(|(shared, _)| shared.clone()).collect();
                simulation.map(|s| Arc::new(s.with_devices(devices)))
            }),
        };
        if let Err(mix) = &host.simulation {
            tracing::warn!(%mix, "no lock-step simulation for this rig");
        }
        for (shared, info) in resolved {
            let signal = stop_signal.clone();
            let device = shared.clone();
            let thread = std::thread::Builder::new()
                .name(format!("tendon-device-{}", shared.spec.name))
                .spawn(move || run_device(device, info, signal))
                .map_err(|e| HostError::Spawn {
                    device: shared.spec.name.clone(),
                    message: e.to_string(),
                })?;
            host.devices.push(DeviceSlot {
                shared,
                thread: Some(thread),
            });
        }
        // Every device leaves Starting: its driver starts, fails, or overruns its call timeout
        // and the supervisor faults it. A device thread that ended without leaving Starting
        // (a host bug) faults its device rather than hang the start.
        loop {
            let mut starting = false;
            for slot in &host.devices {
                if slot.shared.status() == DeviceStatus::Starting {
                    if slot.thread.as_ref().is_some_and(JoinHandle::is_finished) {
                        slot.shared
                            .fault("the device thread ended while starting".to_string());
                    } else {
                        starting = true;
                    }
                }
            }
            if !starting {
                return Ok(host);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn slot(&self, device: &str) -> Option<&DeviceSlot> {
        self.devices
            .iter()
            .find(|slot| slot.shared.spec.name == device)
    }

    /// The rig's name.
    pub fn rig_name(&self) -> &str {
        &self.rig
    }

    /// The lock-step simulation of the rig's world: `Ok(Some)` when every device comes from
    /// one plugin that exports a simulation (the devices share its world, which only
    /// [`PluginSimulation::step`] advances), `Ok(None)` for a rig of real hardware, and a
    /// [`SimulationMix`] naming the devices when the rig mixes simulated and real devices or
    /// two simulation plugins. Every call returns the same simulation.
    pub fn simulation(&self) -> Result<Option<Arc<PluginSimulation>>, SimulationMix> {
        self.simulation.clone()
    }

    /// The devices' names and kinds, in rig order.
    pub fn devices(&self) -> impl Iterator<Item = (&str, DeviceKind)> {
        self.devices
            .iter()
            .map(|slot| (slot.shared.spec.name.as_str(), slot.shared.spec.kind))
    }

    /// Checks `command` against the device's kind, status and safety envelope, then queues it
    /// for the device's next cycle (superseding a command still pending). Never blocks.
    pub fn send(&self, device: &str, command: DeviceCommand) -> Result<(), Rejected> {
        self.send_then(device, command, None).map(|_| ())
    }

    /// [`DriverHost::send`], and if the driver then refuses the command (a transient refusal,
    /// not a fault), `on_refusal` gets its reason on the thread running the device's cycle (see
    /// `DeviceShared::admit`). Returns the sequence
    /// of the device's first reading taken after the driver got the command (unless a newer
    /// command or a halt supersedes it first).
    pub fn send_then(
        &self,
        device: &str,
        command: DeviceCommand,
        on_refusal: Option<RefusalReply>,
    ) -> Result<u64, Rejected> {
        let slot = self.slot(device).ok_or_else(|| Rejected::UnknownDevice {
            rig: self.rig.clone(),
            device: device.to_string(),
            known: self
                .devices
                .iter()
                .map(|slot| slot.shared.spec.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        })?;
        let shared = &slot.shared;
        match shared.status() {
            DeviceStatus::Faulted(message) => {
                return Err(Rejected::Faulted {
                    device: device.to_string(),
                    message,
                });
            }
            DeviceStatus::Stopped => {
                return Err(Rejected::Stopped {
                    device: device.to_string(),
                });
            }
            // Held in its safe state: only a stop, or the reset that ends it.
            DeviceStatus::DeviceFault { code, message }
                if !command.is_stop() && command != DeviceCommand::ResetFault =>
            {
                return Err(Rejected::DeviceFault {
                    device: device.to_string(),
                    code,
                    message,
                });
            }
            // Only a device fault is reset: a driver need not know the command otherwise.
            _ if command == DeviceCommand::ResetFault
                && !matches!(shared.status(), DeviceStatus::DeviceFault { .. }) =>
            {
                return Err(Rejected::NoFault {
                    device: device.to_string(),
                });
            }
            DeviceStatus::Starting
            | DeviceStatus::Running
            | DeviceStatus::SafeStopped(_)
            | DeviceStatus::DeviceFault { .. } => {}
        }
        if !command.fits(shared.spec.kind) {
            return Err(Rejected::WrongKind {
                device: device.to_string(),
                kind: shared.spec.kind,
                command: command.kind_name(),
            });
        }
        shared
            .admit(command, on_refusal)
            .map_err(|violation| Rejected::Envelope {
                device: device.to_string(),
                violation,
            })
    }

    /// Brings every device that takes commands to its safe state at its next cycle, whatever
    /// commands are pending (an emergency stop or a halted tree); each becomes
    /// [`DeviceStatus::SafeStopped`] with `reason`, until its next accepted command.
    pub fn halt_all(&self, reason: &str) {
        for slot in &self.devices {
            if slot.shared.spec.kind.takes_commands() {
                slot.shared.request_halt(format!("halted: {reason}"));
            }
        }
    }

    /// Sends `signal` a message after every new reading of any device, so a publisher can
    /// wait for readings instead of polling for them.
    pub fn signal_readings(&self, signal: crossbeam_channel::Sender<()>) {
        for slot in &self.devices {
            slot.shared.signal_readings(signal.clone());
        }
    }

    /// The device's latest reading.
    pub fn latest_state(&self, device: &str) -> Option<StateSample> {
        self.slot(device)?.shared.latest()
    }

    /// Every sample of the device numbered after `after` (oldest first), and how many after
    /// it its queue no longer holds (see [`super::sample_queue`]).
    pub fn samples_since(&self, device: &str, after: u64) -> Option<Taken<StateSample>> {
        Some(self.slot(device)?.shared.samples_since(after))
    }

    /// How many samples the device's queue holds for a consumer that has not read them.
    pub fn queue_depth(&self, device: &str) -> Option<usize> {
        Some(self.slot(device)?.shared.queue_depth())
    }

    /// Samples the device numbered that never reached the host (see `Reading::device_sequence`).
    pub fn device_lost(&self, device: &str) -> Option<u64> {
        Some(self.slot(device)?.shared.device_lost())
    }

    /// The device's status.
    pub fn status(&self, device: &str) -> Option<DeviceStatus> {
        Some(self.slot(device)?.shared.status())
    }

    /// The reasons of the watchdog's stops of the device so far, oldest first.
    pub fn watchdog_stops(&self, device: &str) -> Vec<String> {
        self.slot(device)
            .map(|d| d.shared.watchdog_stops())
            .unwrap_or_default()
    }

    /// The limits the device's envelope enforces (see [`DeviceShared::enforced_limits`]).
    pub fn enforced_limits(&self, device: &str) -> Option<super::rig::Limits> {
        Some(self.slot(device)?.shared.enforced_limits())
    }

    /// The device's description, as its driver gave it when opened.
    pub fn description(&self, device: &str) -> Option<DeviceDescription> {
        self.slot(device)?.shared.description()
    }

    /// Stops every device: each loop brings its device to its safe state, closes its driver
    /// and ends. Waits for each at most its call timeout (twice: stop, then close) plus one
    /// period; a thread still busy then is abandoned. Idempotent.
    pub fn stop_all(&mut self) {
        drop(self.stop_devices.take());
        for slot in &mut self.devices {
            let Some(thread) = slot.thread.take() else {
                continue;
            };
            let spec = &slot.shared.spec;
            let patience =
                Duration::from_secs_f64(2.0 * spec.watchdog.call_timeout_s + 1.0 / spec.rate_hz);
            let deadline = Instant::now() + patience;
            while !thread.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(1));
            }
            if thread.is_finished() {
                let _ = thread.join();
            } else {
                // Detach: it is blocked in the driver, which stays loaded.
                tracing::warn!(device = %spec.name, "device thread did not finish; abandoned");
            }
        }
        drop(self.stop_supervisor.take());
        if let Some(supervisor) = self.supervisor.take() {
            let _ = supervisor.join();
        }
        // A device abandoned on the way (its final stop hung) is being halted through its
        // emergency stop: wait for that, within the emergency calls' own timeouts.
        let patience = self
            .devices
            .iter()
            .map(|slot| {
                let w = slot.shared.spec.watchdog;
                2.0 * w.call_timeout_s + w.rest_timeout_s + 1.0
            })
            .fold(0.0, f64::max);
        let deadline = Instant::now() + Duration::from_secs_f64(patience);
        let halting: Vec<JoinHandle<()>> =
            lock_ignoring_poison(&self.emergencies).drain(..).collect();
        for thread in halting {
            while !thread.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(1));
            }
            if thread.is_finished() {
                let _ = thread.join();
            } else {
                tracing::error!("an emergency stop did not finish before the host stopped");
            }
        }
    }
}

fn lock_ignoring_poison<T>(mutex: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(|p| p.into_inner())
}

impl Drop for DriverHost {
    fn drop(&mut self) {
        self.stop_all();
    }
}

/// Watches every device's driver call in progress; one that overruns its call timeout faults
/// the device and abandons its thread.
fn supervise(
    devices: Vec<Arc<DeviceShared>>,
    stop: Receiver<()>,
    emergencies: Arc<Mutex<Vec<JoinHandle<()>>>>,
) {
    let shortest = devices
        .iter()
        .map(|d| d.spec.watchdog.call_timeout_s)
        .fold(f64::INFINITY, f64::min);
    // Check often enough to notice an overrun within a tenth of the shortest timeout.
    let poll = Duration::from_secs_f64((shortest / 10.0).clamp(0.001, 0.05));
    loop {
        match stop.recv_timeout(poll) {
            Err(RecvTimeoutError::Timeout) => {}
            Ok(()) | Err(RecvTimeoutError::Disconnected) => return,
        }
        for device in &devices {
            if device.is_abandoned() {
                continue;
            }
            let watchdog = device.spec.watchdog;
            let Some(call) = device.abandon_if_overrunning(|call| watchdog.timeout_of(call)) else {
                continue;
            };
            // Nothing moves before `open` returns, and `close` may not run beside the
            // emergency stop; every other call may have left a motion going, which must end.
            if matches!(call, DriverCall::Open | DriverCall::Close) {
                continue;
            }
            let hung = device.clone();
            let spawned = std::thread::Builder::new()
                .name(format!("tendon-hung-{}", device.spec.name))
                .spawn(move || hung_driver::stop_hung_device(&hung));
            match spawned {
                Ok(thread) => lock_ignoring_poison(&emergencies).push(thread),
                Err(e) => device.amend_fault(&format!(
                    "no thread could be started for its emergency stop ({e}): motion may \
                     continue; use the hardware e-stop"
                )),
            }
        }
    }
}

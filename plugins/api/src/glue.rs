//! The plugin-side glue that [`export_plugin!`](crate::export_plugin) instantiates for each
//! driver: `extern "C"` functions, generic over the [`Driver`], that decode their inputs,
//! call the safe trait method inside `catch_unwind`, and encode the outcome.
//!
//! Since Rust 1.81 a panic that reaches an `extern "C"` boundary aborts the process, so the
//! host cannot catch it: every panic must be caught here, on the plugin side, and turned into
//! [`CallStatus::PANIC`] with the panic's message. Plugins must be built with
//! `panic = "unwind"` (the default) for that to work.

use std::{
    any::Any,
    ffi::{CStr, c_char},
    panic::{AssertUnwindSafe, catch_unwind},
    sync::Arc,
};

use serde::Serialize;

use crate::{
    ConfigError, DeviceCommand, Driver, DriverError, EmergencyStop, ErrorKind, Simulation,
    abi::{
        ByteBuffer, ByteSlice, CallStatus, DriverDeclaration, DriverHandle, PluginDeclaration,
        SIMULATION_ABI_VERSION, SimulationDeclaration,
    },
    codec, config,
};

impl DriverDeclaration {
    /// The declaration of driver `D`, pointing at this module's glue instantiated for `D`.
    pub const fn of<D: Driver>() -> DriverDeclaration {
        DriverDeclaration {
            name: D::NAME.as_ptr(),
            kind: D::KIND.as_c_str().as_ptr(),
            config_schema: D::CONFIG_SCHEMA.as_ptr(),
            check_config: check_config::<D>,
            open: open::<D>,
            start: start::<D>,
            read: read::<D>,
            write: write::<D>,
            stop: stop::<D>,
            describe: describe::<D>,
            close: close::<D>,
            emergency_stop: emergency_stop::<D>,
            at_rest: at_rest::<D>,
        }
    }
}

impl PluginDeclaration {
    /// The declaration of a plugin named `name` (nul-terminated) providing `drivers`.
    pub const fn new(name: &'static str, drivers: &'static [DriverDeclaration]) -> Self {
        let bytes = name.as_bytes();
        assert!(
            !bytes.is_empty() && bytes[bytes.len() - 1] == 0,
            "plugin name must be nul-terminated"
        );
        PluginDeclaration {
            abi_version: crate::abi::ABI_VERSION,
            declaration_size: size_of::<PluginDeclaration>() as u32,
            api_version: crate::abi::API_VERSION_C.as_ptr(),
            api_fingerprint: crate::abi::API_FINGERPRINT,
            panic_unwind: cfg!(panic = "unwind") as u8,
            plugin_name: bytes.as_ptr().cast(),
            drivers: drivers.as_ptr(),
            driver_count: drivers.len(),
            free_buffer,
        }
    }
}

/// Frees a buffer this library handed out.
///
/// # Safety
/// `buffer` must come from this library's glue and not have been freed.
pub unsafe extern "C" fn free_buffer(buffer: ByteBuffer) {
    // Dropping a Vec<u8> cannot panic; nothing to catch.
    drop(unsafe { buffer.into_vec() });
}

/// A call's outcome before it crosses the boundary: result bytes, or error bytes.
type Outcome = Result<Vec<u8>, Vec<u8>>;

fn encoded<T: Serialize>(value: &T) -> Vec<u8> {
    codec::encode(value).unwrap_or_default()
}

fn driver_error(error: DriverError) -> Vec<u8> {
    encoded(&error)
}

fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(message) = payload.downcast_ref::<&str>() {
        (*message).to_string()
    } else if let Some(message) = payload.downcast_ref::<String>() {
        message.clone()
    } else {
        "a panic with a non-string payload".to_string()
    }
}

/// Runs `body` with every panic caught, and writes its outcome to `out`.
fn guarded(out: *mut ByteBuffer, body: impl FnOnce() -> Outcome) -> CallStatus {
    guarded_status(out, || body().map_err(|error| (CallStatus::ERROR, error)))
}

/// [`guarded`] for a body that picks its own failure status.
fn guarded_status(
    out: *mut ByteBuffer,
    body: impl FnOnce() -> Result<Vec<u8>, (CallStatus, Vec<u8>)>,
) -> CallStatus {
    let (status, bytes) = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(result)) => (CallStatus::OK, result),
        Ok(Err((status, error))) => (status, error),
        Err(payload) => {
            let message = panic_message(payload.as_ref());
            // The payload's own destructor could panic; do not let that escape either.
            let _ = catch_unwind(AssertUnwindSafe(move || drop(payload)));
            (CallStatus::PANIC, driver_error(DriverError::new(message)))
        }
    };
    if !out.is_null() {
        // Safety: the host passes a valid pointer to a buffer slot for the result.
        unsafe { out.write(ByteBuffer::from_vec(bytes)) };
    }
    status
}

fn config_text<'a>(config: *const c_char) -> Result<&'a str, ConfigError> {
    let error = |message: String| ConfigError {
        message,
        line: 1,
        col: 1,
    };
    if config.is_null() {
        return Err(error("no config (null pointer)".to_string()));
    }
    // Safety: the host passes a nul-terminated string valid for the duration of the call.
    let text = unsafe { CStr::from_ptr(config) };
    text.to_str()
        .map_err(|e| error(format!("config is not UTF-8: {e}")))
}

fn parse<D: Driver>(config: *const c_char) -> Result<D::Config, ConfigError> {
    config::parse_config::<D::Config>(config_text(config)?)
}

/// # Safety
/// The host must pass a nul-terminated string valid for the call and a valid `out` slot.
pub unsafe extern "C" fn check_config<D: Driver>(
    config: *const c_char,
    out: *mut ByteBuffer,
) -> CallStatus {
    guarded(out, || {
        parse::<D>(config)
            .map(|_| Vec::new())
            .map_err(|e| encoded(&e))
    })
}

/// # Safety
/// As [`check_config`], and `driver` must be a valid slot for the new handle.
pub unsafe extern "C" fn open<D: Driver>(
    config: *const c_char,
    driver: *mut DriverHandle,
    out: *mut ByteBuffer,
) -> CallStatus {
    guarded(out, || {
        let config = parse::<D>(config)
            .map_err(|e| driver_error(DriverError::new(format!("config {e}"))))?;
        let opened = D::open(config).map_err(driver_error)?;
        let emergency = opened.emergency_stop();
        let instance = Instance {
            driver: opened,
            emergency,
        };
        let handle: DriverHandle = Box::into_raw(Box::new(instance)).cast();
        // Safety: the host passes a valid slot.
        unsafe { driver.write(handle) };
        Ok(Vec::new())
    })
}

/// What a driver handle points at: the driver and its emergency stop, asked for once at
/// `open` and never changed. They are separate fields so that the emergency functions, which
/// may run on another thread during a driver call, never touch the driver.
struct Instance<D> {
    driver: D,
    emergency: Option<Arc<dyn EmergencyStop>>,
}

/// Runs `call` on the driver behind `handle`.
fn with_driver<D: Driver>(
    handle: DriverHandle,
    out: *mut ByteBuffer,
    call: impl FnOnce(&mut D) -> Outcome,
) -> CallStatus {
    guarded(out, || {
        if handle.is_null() {
            return Err(driver_error(DriverError::new("null driver handle")));
        }
        // Safety: the handle came from `open::<D>`, and the host makes the driver calls one
        // at a time; the borrow covers the `driver` field only, never the `emergency` field
        // another thread may be reading.
        let driver = unsafe { &mut (*handle.cast::<Instance<D>>()).driver };
        call(driver)
    })
}

/// Runs `call` on the emergency stop behind `handle`; `UNSUPPORTED` if there is none.
fn with_emergency<D: Driver>(
    handle: DriverHandle,
    out: *mut ByteBuffer,
    call: impl FnOnce(&dyn EmergencyStop) -> Outcome,
) -> CallStatus {
    guarded_status(out, || {
        if handle.is_null() {
            return Err((
                CallStatus::ERROR,
                driver_error(DriverError::new("null driver handle")),
            ));
        }
        // Safety: the handle came from `open::<D>` and is not closed (the host's contract);
        // `emergency` is never written after `open`, so a shared borrow of it is sound while
        // another thread holds the `driver` field.
        let emergency = unsafe { &(*handle.cast::<Instance<D>>()).emergency };
        match emergency {
            None => Err((CallStatus::UNSUPPORTED, Vec::new())),
            Some(stop) => call(stop.as_ref()).map_err(|e| (CallStatus::ERROR, e)),
        }
    })
}

/// # Safety
/// `driver` must come from `open::<D>` and not be closed; `out` must be a valid slot.
pub unsafe extern "C" fn start<D: Driver>(
    driver: DriverHandle,
    out: *mut ByteBuffer,
) -> CallStatus {
    with_driver::<D>(driver, out, |d| {
        d.start().map(|()| Vec::new()).map_err(driver_error)
    })
}

/// # Safety
/// As [`start`].
pub unsafe extern "C" fn read<D: Driver>(driver: DriverHandle, out: *mut ByteBuffer) -> CallStatus {
    with_driver::<D>(driver, out, |d| {
        let mut readings = Vec::new();
        d.read(&mut readings)
            .map(|()| encoded(&readings))
            .map_err(driver_error)
    })
}

/// # Safety
/// As [`start`], and `command` must be valid for the call.
pub unsafe extern "C" fn write<D: Driver>(
    driver: DriverHandle,
    command: ByteSlice,
    out: *mut ByteBuffer,
) -> CallStatus {
    let mut rejected = false;
    let status = with_driver::<D>(driver, out, |d| {
        // Safety: the host passes a slice valid for the call.
        let bytes = unsafe { command.as_bytes() };
        let command: DeviceCommand = codec::decode(bytes)
            .map_err(|e| driver_error(DriverError::new(format!("undecodable command: {e}"))))?;
        d.write(&command).map(|()| Vec::new()).map_err(|error| {
            rejected = error.kind == ErrorKind::Rejected;
            driver_error(error)
        })
    });
    match status {
        CallStatus::ERROR if rejected => CallStatus::REJECTED,
        status => status,
    }
}

/// # Safety
/// As [`start`].
pub unsafe extern "C" fn stop<D: Driver>(driver: DriverHandle, out: *mut ByteBuffer) -> CallStatus {
    with_driver::<D>(driver, out, |d| {
        d.stop().map(|()| Vec::new()).map_err(driver_error)
    })
}

/// # Safety
/// As [`start`].
pub unsafe extern "C" fn describe<D: Driver>(
    driver: DriverHandle,
    out: *mut ByteBuffer,
) -> CallStatus {
    with_driver::<D>(driver, out, |d| Ok(encoded(&d.describe())))
}

/// # Safety
/// As [`start`]; the handle is invalid afterwards.
pub unsafe extern "C" fn close<D: Driver>(
    driver: DriverHandle,
    out: *mut ByteBuffer,
) -> CallStatus {
    guarded(out, || {
        if !driver.is_null() {
            // Safety: the handle came from `Box::into_raw` in `open::<D>`.
            drop(unsafe { Box::from_raw(driver.cast::<Instance<D>>()) });
        }
        Ok(Vec::new())
    })
}

/// # Safety
/// `driver` must come from `open::<D>` and not be closed, now or during the call; `out` must
/// be a valid slot. May run concurrently with any other call but `close`.
pub unsafe extern "C" fn emergency_stop<D: Driver>(
    driver: DriverHandle,
    out: *mut ByteBuffer,
) -> CallStatus {
    with_emergency::<D>(driver, out, |stop| {
        stop.halt().map(|()| Vec::new()).map_err(driver_error)
    })
}

/// # Safety
/// As [`emergency_stop`].
pub unsafe extern "C" fn at_rest<D: Driver>(
    driver: DriverHandle,
    out: *mut ByteBuffer,
) -> CallStatus {
    with_emergency::<D>(driver, out, |stop| {
        stop.at_rest()
            .map(|rest| encoded(&rest))
            .map_err(driver_error)
    })
}

impl SimulationDeclaration {
    /// The simulation declaration of `S`, pointing at this module's glue instantiated for `S`.
    pub const fn of<S: Simulation>() -> SimulationDeclaration {
        SimulationDeclaration {
            abi_version: SIMULATION_ABI_VERSION,
            declaration_size: size_of::<SimulationDeclaration>() as u32,
            reset: simulation_reset::<S>,
            step: simulation_step::<S>,
            truth: simulation_truth::<S>,
            free_buffer,
            free_string,
        }
    }
}

/// Frees an error string this library handed out.
///
/// # Safety
/// `text` must be null or come from this library's simulation glue, and not be freed yet.
pub unsafe extern "C" fn free_string(text: *mut c_char) {
    if !text.is_null() {
        // Safety: guaranteed by the caller: the string came from `CString::into_raw`.
        drop(unsafe { std::ffi::CString::from_raw(text) });
    }
}

/// Runs a simulation call with every panic caught; writes its error, if any, to `error` as a
/// C string the host frees with [`free_string`].
fn guarded_simulation(
    error: *mut *mut c_char,
    body: impl FnOnce() -> Result<(), String>,
) -> CallStatus {
    let (status, message) = match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => return CallStatus::OK,
        Ok(Err(message)) => (CallStatus::ERROR, message),
        Err(payload) => {
            let message = panic_message(payload.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(move || drop(payload)));
            (
                CallStatus::PANIC,
                format!("the simulation panicked: {message}"),
            )
        }
    };
    if !error.is_null() {
        // A message cannot carry NUL bytes as a C string; show them escaped.
        let text = std::ffi::CString::new(message.replace('\0', "\\0")).unwrap_or_default();
        // Safety: the host passes a valid slot for the message.
        unsafe { error.write(text.into_raw()) };
    }
    status
}

/// # Safety
/// `world` must be null or point at `world_len` readable bytes for the call; `steps` and
/// `error` must be valid slots.
pub unsafe extern "C" fn simulation_reset<S: Simulation>(
    world: *const u8,
    world_len: usize,
    seed: u64,
    steps: *mut u64,
    error: *mut *mut c_char,
) -> CallStatus {
    guarded_simulation(error, || {
        let text = if world.is_null() {
            None
        } else {
            // Safety: the host passes `world_len` bytes valid for the call.
            let bytes = unsafe {
                ByteSlice {
                    ptr: world,
                    len: world_len,
                }
                .as_bytes()
            };
            Some(
                std::str::from_utf8(bytes)
                    .map_err(|e| format!("the world text is not UTF-8: {e}"))?,
            )
        };
        let count = S::reset(text, seed)?;
        if !steps.is_null() {
            // Safety: the host passes a valid slot.
            unsafe { steps.write(count) };
        }
        Ok(())
    })
}

/// # Safety
/// `steps` and `error` must be valid slots.
pub unsafe extern "C" fn simulation_step<S: Simulation>(
    dt_ns: u64,
    steps: *mut u64,
    error: *mut *mut c_char,
) -> CallStatus {
    guarded_simulation(error, || {
        let count = S::step(std::time::Duration::from_nanos(dt_ns))?;
        if !steps.is_null() {
            // Safety: the host passes a valid slot.
            unsafe { steps.write(count) };
        }
        Ok(())
    })
}

/// # Safety
/// `out` and `error` must be valid slots.
pub unsafe extern "C" fn simulation_truth<S: Simulation>(
    out: *mut ByteBuffer,
    error: *mut *mut c_char,
) -> CallStatus {
    guarded_simulation(error, || {
        let json = S::truth()?;
        if !out.is_null() {
            // Safety: the host passes a valid slot.
            unsafe { out.write(ByteBuffer::from_vec(json.into_bytes())) };
        }
        Ok(())
    })
}

/// Exports a plugin: generates the C entry point returning the plugin's static declaration,
/// and the panic-catching glue for each driver.
///
/// ```ignore
/// tendon_plugin_api::export_plugin! {
///     name: "acme-grippers",
///     drivers: [AcmeParallelGripper, AcmeVacuumCup],
/// }
/// ```
///
/// A plugin whose devices share a simulated world also names its
/// [`Simulation`](crate::Simulation), which exports the optional second entry point
/// `tendon_plugin_simulation_v1` (lock-step `reset` / `step` / `truth`):
///
/// ```ignore
/// tendon_plugin_api::export_plugin! {
///     name: "tendon-sim-plugin",
///     drivers: [SimArm, SimHand],
///     simulation: LockStepWorld,
/// }
/// ```
///
/// The crate must be a `cdylib` (`[lib] crate-type = ["cdylib"]`).
#[macro_export]
macro_rules! export_plugin {
    (
        name: $name:literal,
        drivers: [$($driver:ty),+ $(,)?],
        simulation: $simulation:ty $(,)?
    ) => {
        $crate::export_plugin! { name: $name, drivers: [$($driver),+] }

        /// The tendon simulation entry point, generated by `tendon_plugin_api::export_plugin!`.
        #[unsafe(no_mangle)]
        pub extern "C" fn tendon_plugin_simulation_v1()
        -> *const $crate::abi::SimulationDeclaration {
            static SIMULATION: $crate::abi::SimulationDeclaration =
                $crate::abi::SimulationDeclaration::of::<$simulation>();
            &SIMULATION
        }
    };
    (name: $name:literal, drivers: [$($driver:ty),+ $(,)?] $(,)?) => {
        /// The tendon plugin entry point, generated by `tendon_plugin_api::export_plugin!`.
        #[unsafe(no_mangle)]
        pub extern "C" fn tendon_plugin_declaration_v3() -> *const $crate::abi::PluginDeclaration {
            static DRIVERS: &[$crate::abi::DriverDeclaration] =
                &[$($crate::abi::DriverDeclaration::of::<$driver>()),+];
            static DECLARATION: $crate::abi::PluginDeclaration =
                $crate::abi::PluginDeclaration::new(concat!($name, "\0"), DRIVERS);
            &DECLARATION
        }
    };
}

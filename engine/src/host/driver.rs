//! A driver instance seen from the host: safe methods over the plugin's C functions. Each call
//! passes codec bytes in, takes the plugin's result buffer, copies it, and hands the buffer
//! straight back to the plugin's `free_buffer` (whoever allocates frees).

use std::{ffi::CString, fmt};

use tendon_plugin_api::{
    ConfigError, DeviceCommand, DeviceDescription, DriverError, ErrorKind, Reading,
    abi::{ByteBuffer, ByteSlice, CallStatus, DriverHandle},
    codec,
};

use super::loader::DriverInfo;

/// How a driver call failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CallFailure {
    /// The driver returned an error (it reports a fault).
    Error(String),
    /// The driver panicked; the plugin's glue caught it.
    Panic(String),
    /// `write` only: the driver refused this command; the device is otherwise healthy.
    Rejected(String),
    /// `read` or `write` only: the device reports a fault it can be reset from, with its
    /// fault code if it gives one.
    Recoverable { code: Option<u32>, message: String },
    /// The plugin broke the ABI contract (undecodable bytes, unknown status).
    Protocol(String),
}

impl fmt::Display for CallFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CallFailure::Error(message)
            | CallFailure::Panic(message)
            | CallFailure::Rejected(message)
            | CallFailure::Recoverable { message, .. } => f.write_str(message),
            CallFailure::Protocol(message) => write!(f, "plugin broke the ABI: {message}"),
        }
    }
}

/// Copies a plugin buffer and frees it in the plugin.
fn take(info: &DriverInfo, buffer: ByteBuffer) -> Vec<u8> {
    // Safety: the buffer came from this plugin's glue and is freed exactly once, here.
    let bytes = unsafe { buffer.as_bytes() }.to_vec();
    unsafe { (info.free_buffer)(buffer) };
    bytes
}

/// Turns a call's status and output into its result bytes or failure.
fn outcome(status: CallStatus, bytes: Vec<u8>) -> Result<Vec<u8>, CallFailure> {
    let decoded = || codec::decode::<DriverError>(&bytes);
    let error = || match decoded() {
        Ok(error) => error.message,
        Err(e) => format!("(undecodable error message: {e})"),
    };
    match status {
        CallStatus::OK => Ok(bytes),
        CallStatus::ERROR => Err(match decoded() {
            Ok(DriverError {
                kind: ErrorKind::Recoverable,
                code,
                message,
            }) => CallFailure::Recoverable { code, message },
            _ => CallFailure::Error(error()),
        }),
        CallStatus::PANIC => Err(CallFailure::Panic(error())),
        CallStatus::REJECTED => Err(CallFailure::Rejected(error())),
        CallStatus(other) => Err(CallFailure::Protocol(format!(
            "unknown call status {other}"
        ))),
    }
}

/// Config text as the C string the ABI passes.
fn config_c_string(config: &str) -> Result<CString, String> {
    CString::new(config).map_err(|_| "config contains a NUL character".to_string())
}

/// Checks `config` (RON text) against `info`'s config schema, in the plugin. The error's
/// line and column are within `config`.
pub fn check_config(info: &DriverInfo, config: &str) -> Result<(), ConfigError> {
    let config = config_c_string(config).map_err(|message| ConfigError {
        message,
        line: 1,
        col: 1,
    })?;
    let mut out = ByteBuffer::EMPTY;
    // Safety: a valid C string and output slot for the duration of the call.
    let status = unsafe { (info.declaration.check_config)(config.as_ptr(), &mut out) };
    let bytes = take(info, out);
    match status {
        CallStatus::OK => Ok(()),
        CallStatus::ERROR => {
            Err(
                codec::decode::<ConfigError>(&bytes).unwrap_or_else(|e| ConfigError {
                    message: format!("(undecodable config error: {e})"),
                    line: 1,
                    col: 1,
                }),
            )
        }
        status => Err(ConfigError {
            message: outcome(status, bytes)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default(),
            line: 1,
            col: 1,
        }),
    }
}

/// An open driver. Owned by its device's I/O loop, behind the loop's lock: calls are made one
/// at a time, from whichever thread runs the cycle.
pub struct DriverInstance {
    info: &'static DriverInfo,
    handle: DriverHandle,
}

// Safety: the `Driver` trait requires `Send`, so the instance behind the handle may move to
// the device thread (or be called, under the loop's lock, from a lock-step step's); the host
// never calls it from two threads at once.
unsafe impl Send for DriverInstance {}

impl DriverInstance {
    /// Opens a driver from its RON config text.
    pub fn open(info: &'static DriverInfo, config: &str) -> Result<DriverInstance, CallFailure> {
        let config = config_c_string(config).map_err(CallFailure::Error)?;
        let mut handle: DriverHandle = std::ptr::null_mut();
        let mut out = ByteBuffer::EMPTY;
        // Safety: valid C string, handle slot and output slot for the duration of the call.
        let status = unsafe { (info.declaration.open)(config.as_ptr(), &mut handle, &mut out) };
        outcome(status, take(info, out))?;
        if handle.is_null() {
            return Err(CallFailure::Protocol(
                "open returned a null driver".to_string(),
            ));
        }
        Ok(DriverInstance { info, handle })
    }

    /// Calls one of the `(driver, out)` functions.
    fn call(
        &mut self,
        function: unsafe extern "C" fn(DriverHandle, *mut ByteBuffer) -> CallStatus,
    ) -> Result<Vec<u8>, CallFailure> {
        let mut out = ByteBuffer::EMPTY;
        // Safety: a live handle from `open` and a valid output slot.
        let status = unsafe { function(self.handle, &mut out) };
        outcome(status, take(self.info, out))
    }

    pub fn start(&mut self) -> Result<(), CallFailure> {
        self.call_no_reject(self.info.declaration.start).map(drop)
    }

    /// Appends the samples the device took since the last read to `readings`.
    pub fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), CallFailure> {
        let bytes = self.call_no_reject(self.info.declaration.read)?;
        let batch: Vec<Reading> = codec::decode(&bytes)
            .map_err(|e| CallFailure::Protocol(format!("undecodable readings: {e}")))?;
        readings.extend(batch);
        Ok(())
    }

    /// Writes a command; [`CallFailure::Rejected`] is the one failure that leaves the device
    /// healthy.
    pub fn write(&mut self, command: &DeviceCommand) -> Result<(), CallFailure> {
        let bytes = codec::encode(command)
            .map_err(|e| CallFailure::Protocol(format!("unencodable command: {e}")))?;
        let mut out = ByteBuffer::EMPTY;
        // Safety: a live handle, a valid slice and output slot.
        let status =
            unsafe { (self.info.declaration.write)(self.handle, ByteSlice::new(&bytes), &mut out) };
        outcome(status, take(self.info, out)).map(drop)
    }

    /// Every call but `write` may only succeed or fault: a rejection from one is a fault.
    fn call_no_reject(
        &mut self,
        function: unsafe extern "C" fn(DriverHandle, *mut ByteBuffer) -> CallStatus,
    ) -> Result<Vec<u8>, CallFailure> {
        self.call(function).map_err(|failure| match failure {
            CallFailure::Rejected(message) => CallFailure::Protocol(format!(
                "a call other than write returned a rejection: {message}"
            )),
            other => other,
        })
    }

    pub fn stop(&mut self) -> Result<(), CallFailure> {
        self.call_no_reject(self.info.declaration.stop).map(drop)
    }

    /// The driver's emergency stop, for the host's other threads (see [`EmergencyLine`]).
    pub fn emergency_line(&self) -> EmergencyLine {
        EmergencyLine {
            info: self.info,
            handle: self.handle,
        }
    }

    pub fn describe(&mut self) -> Result<DeviceDescription, CallFailure> {
        let bytes = self.call_no_reject(self.info.declaration.describe)?;
        codec::decode(&bytes)
            .map_err(|e| CallFailure::Protocol(format!("undecodable description: {e}")))
    }
}

impl Drop for DriverInstance {
    fn drop(&mut self) {
        let mut out = ByteBuffer::EMPTY;
        // Safety: a live handle, closed exactly once; it is not used afterwards.
        let status = unsafe { (self.info.declaration.close)(self.handle, &mut out) };
        if let Err(failure) = outcome(status, take(self.info, out)) {
            tracing::warn!(driver = %self.info.name, %failure, "driver failed to close");
        }
    }
}

/// A driver instance's emergency stop, usable from any thread while the instance's own thread
/// is blocked in a call. It does not own the instance: the host uses it only for a device
/// whose I/O thread it has given up on, and such an instance is never closed.
#[derive(Clone, Copy)]
pub struct EmergencyLine {
    info: &'static DriverInfo,
    handle: DriverHandle,
}

// Safety: the ABI allows `emergency_stop` and `at_rest` from any thread, concurrently with
// the instance's other calls; the glue touches only the `Send + Sync` emergency stop.
unsafe impl Send for EmergencyLine {}
unsafe impl Sync for EmergencyLine {}

/// How an emergency-stop call failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EmergencyFailure {
    /// The driver has no emergency stop.
    Unsupported,
    Failed(CallFailure),
}

impl EmergencyLine {
    /// Calls one of the two emergency functions.
    ///
    /// # Safety
    /// The instance must still be open (the host's contract: see the type's docs).
    unsafe fn call(
        &self,
        function: unsafe extern "C" fn(DriverHandle, *mut ByteBuffer) -> CallStatus,
    ) -> Result<Vec<u8>, EmergencyFailure> {
        let mut out = ByteBuffer::EMPTY;
        // Safety: a live handle (the caller's promise) and a valid output slot.
        let status = unsafe { function(self.handle, &mut out) };
        let bytes = take(self.info, out);
        if status == CallStatus::UNSUPPORTED {
            return Err(EmergencyFailure::Unsupported);
        }
        outcome(status, bytes).map_err(EmergencyFailure::Failed)
    }

    /// Halts the device without its I/O thread.
    ///
    /// # Safety
    /// The instance must still be open.
    pub unsafe fn halt(&self) -> Result<(), EmergencyFailure> {
        // Safety: passed on from the caller.
        unsafe { self.call(self.info.declaration.emergency_stop) }.map(drop)
    }

    /// Whether the device is at rest, as its emergency stop measures it.
    ///
    /// # Safety
    /// The instance must still be open.
    pub unsafe fn at_rest(&self) -> Result<Option<bool>, EmergencyFailure> {
        // Safety: passed on from the caller.
        let bytes = unsafe { self.call(self.info.declaration.at_rest) }?;
        codec::decode(&bytes).map_err(|e| {
            EmergencyFailure::Failed(CallFailure::Protocol(format!(
                "undecodable at-rest answer: {e}"
            )))
        })
    }
}

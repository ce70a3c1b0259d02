//! A driver instance seen from the host: safe methods over the plugin's C functions. Each call
//! passes codec bytes in, takes the plugin's result buffer, copies it, and hands the buffer
//! straight back to the plugin's `free_buffer` (whoever allocates frees).

use std::{ffi::CString, fmt};

use tendon_plugin_api::{
    ConfigError, DeviceCommand, DeviceDescription, DeviceState, DriverError,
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
    /// The plugin broke the ABI contract (undecodable bytes, unknown status).
    Protocol(String),
}

impl fmt::Display for CallFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CallFailure::Error(message) | CallFailure::Panic(message) => f.write_str(message),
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
    let error = || match codec::decode::<DriverError>(&bytes) {
        Ok(error) => error.message,
        Err(e) => format!("(undecodable error message: {e})"),
    };
    match status {
        CallStatus::OK => Ok(bytes),
        CallStatus::ERROR => Err(CallFailure::Error(error())),
        CallStatus::PANIC => Err(CallFailure::Panic(error())),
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

/// An open driver. Owned by its device's I/O thread; calls are made one at a time.
pub struct DriverInstance {
    info: &'static DriverInfo,
    handle: DriverHandle,
}

// Safety: the `Driver` trait requires `Send`, so the instance behind the handle may move to
// the device thread; the host never calls it from two threads at once.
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
        self.call(self.info.declaration.start).map(drop)
    }

    pub fn read(&mut self) -> Result<DeviceState, CallFailure> {
        let bytes = self.call(self.info.declaration.read)?;
        codec::decode(&bytes).map_err(|e| CallFailure::Protocol(format!("undecodable state: {e}")))
    }

    pub fn write(&mut self, command: &DeviceCommand) -> Result<(), CallFailure> {
        let bytes = codec::encode(command)
            .map_err(|e| CallFailure::Protocol(format!("unencodable command: {e}")))?;
        let mut out = ByteBuffer::EMPTY;
        // Safety: a live handle, a valid slice and output slot.
        let status =
            unsafe { (self.info.declaration.write)(self.handle, ByteSlice::new(&bytes), &mut out) };
        outcome(status, take(self.info, out)).map(drop)
    }

    pub fn stop(&mut self) -> Result<(), CallFailure> {
        self.call(self.info.declaration.stop).map(drop)
    }

    pub fn describe(&mut self) -> Result<DeviceDescription, CallFailure> {
        let bytes = self.call(self.info.declaration.describe)?;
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

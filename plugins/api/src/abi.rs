//! The C ABI between the tendon host and a plugin: plain `#[repr(C)]` data, function pointers,
//! C strings and byte buffers — nothing Rust-typed. See the crate docs for the design.
//!
//! Plugin authors never touch this module: [`export_plugin!`](crate::export_plugin) fills it
//! in. The host reads it in this order, refusing at the first mismatch:
//! [`PluginDeclaration::abi_version`] and [`PluginDeclaration::declaration_size`] (before any
//! other field: a future ABI may have a different layout after them), then
//! [`PluginDeclaration::api_version`], then the driver table. A plugin may also export
//! [`SIMULATION_ENTRY_POINT`], returning a [`SimulationDeclaration`] (lock-step control of a
//! simulated world; see [`crate::simulation`]), checked the same way — version and size first.

use std::ffi::{CStr, c_char, c_void};

/// Version of the layout of [`PluginDeclaration`] and [`DriverDeclaration`] and of the calling
/// conventions of their functions. Bump on any change to them. (The optional
/// [`SimulationDeclaration`] has its own entry point and version.) 2: the declaration carries
/// [`API_FINGERPRINT`] and the plugin's panic strategy. 3: drivers have an emergency stop
/// callable from any thread, and `write` may reject a command ([`CallStatus::REJECTED`]).
pub const ABI_VERSION: u32 = 3;

/// The exported symbol a plugin must provide: `extern "C" fn() -> *const PluginDeclaration`.
/// The ABI version is in the name too, so an old host finds no symbol in a newer plugin.
pub const ENTRY_POINT: &str = "tendon_plugin_declaration_v3";

/// [`ENTRY_POINT`] nul-terminated, as `dlsym` wants it.
pub const ENTRY_POINT_SYMBOL: &[u8] = b"tendon_plugin_declaration_v3\0";

/// The entry points of earlier ABI versions: the loader looks for them only to tell a user
/// which ABI an old plugin speaks.
pub const OLDER_ENTRY_POINT_SYMBOLS: &[(u32, &[u8])] = &[
    (2, b"tendon_plugin_declaration_v2\0"),
    (1, b"tendon_plugin_declaration_v1\0"),
];

/// A fingerprint of this crate's source, computed by its build script: host and plugin must
/// have been built from the same source of the ABI and of every type crossing it.
pub const API_FINGERPRINT: u64 = include!(concat!(env!("OUT_DIR"), "/fingerprint.rs"));

/// The optional second symbol a plugin with a simulated world exports:
/// `extern "C" fn() -> *const SimulationDeclaration`. A plugin without it has no simulation.
pub const SIMULATION_ENTRY_POINT: &str = "tendon_plugin_simulation_v1";

/// [`SIMULATION_ENTRY_POINT`] nul-terminated, as `dlsym` wants it.
pub const SIMULATION_ENTRY_POINT_SYMBOL: &[u8] = b"tendon_plugin_simulation_v1\0";

/// Version of the layout of [`SimulationDeclaration`] and of its functions' conventions.
pub const SIMULATION_ABI_VERSION: u32 = 1;

/// The type of the simulation entry point.
pub type SimulationEntryPoint = unsafe extern "C" fn() -> *const SimulationDeclaration;

/// The version of this crate (tendon-plugin-api) that the plugin was built against.
pub const API_VERSION: &str = env!("CARGO_PKG_VERSION");

/// [`API_VERSION`] as a C string.
pub const API_VERSION_C: &CStr =
    match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
        Ok(version) => version,
        Err(_) => panic!("the crate version contains a nul byte"),
    };

/// The type of the entry point.
pub type EntryPoint = unsafe extern "C" fn() -> *const PluginDeclaration;

/// True when a plugin built against api version `plugin` can talk to a host built against
/// `host`, by Cargo's semver rule: same major version, or for `0.y.z`, same `0.y`
/// (same `0.0.z` for `0.0.z`). The message types cross as codec bytes whose layout is the
/// types' serde shape, so only versions Cargo would call compatible may meet.
pub fn api_versions_compatible(host: &str, plugin: &str) -> bool {
    fn parse(version: &str) -> Option<(u64, u64, u64)> {
        let core = version.split(['-', '+']).next()?;
        let mut parts = core.split('.').map(|part| part.parse::<u64>().ok());
        let version = (parts.next()??, parts.next()??, parts.next()??);
        parts.next().is_none().then_some(version)
    }
    match (parse(host), parse(plugin)) {
        (Some((0, 0, h)), Some((0, 0, p))) => h == p,
        (Some((0, h, _)), Some((0, p, _))) => h == p,
        (Some((h, _, _)), Some((p, _, _))) => h == p,
        _ => false,
    }
}

/// What a plugin's entry point returns: a `'static` table describing the plugin.
#[repr(C)]
pub struct PluginDeclaration {
    /// Must equal the host's [`ABI_VERSION`]; checked first.
    pub abi_version: u32,
    /// `size_of::<PluginDeclaration>()` on the plugin side; checked with `abi_version`.
    pub declaration_size: u32,
    /// The tendon-plugin-api version the plugin was built against (C string).
    pub api_version: *const c_char,
    /// [`API_FINGERPRINT`] of the tendon-plugin-api source the plugin was built from.
    pub api_fingerprint: u64,
    /// Whether the plugin unwinds on panic (`panic = "unwind"`): the glue catches a driver's
    /// panic at the boundary only then; a plugin built with `panic = "abort"` would take
    /// the whole host down with it, and is refused.
    /// 1 or 0 (a byte, not a `bool`: a host must not trust a plugin's bit pattern).
    pub panic_unwind: u8,
    /// The plugin's name (C string), for messages.
    pub plugin_name: *const c_char,
    /// `driver_count` driver declarations.
    pub drivers: *const DriverDeclaration,
    pub driver_count: usize,
    /// Frees a buffer this plugin returned. The host never frees plugin memory itself:
    /// whoever allocates frees, so each side may use its own allocator.
    pub free_buffer: unsafe extern "C" fn(ByteBuffer),
}

// Safety: the declaration is immutable `'static` data: pointers to C string literals, to a
// static driver table and to functions.
unsafe impl Sync for PluginDeclaration {}

/// An opaque driver instance, created by [`DriverDeclaration::open`] and destroyed by
/// [`DriverDeclaration::close`].
pub type DriverHandle = *mut c_void;

/// One driver a plugin provides. Every function returns a [`CallStatus`] and, through `out`,
/// a buffer the host must hand back to [`PluginDeclaration::free_buffer`]:
/// on [`CallStatus::OK`] the call's result in the project codec (or empty), otherwise a
/// codec-encoded [`DriverError`](crate::DriverError) (a [`ConfigError`](crate::ConfigError)
/// for `check_config`).
#[repr(C)]
pub struct DriverDeclaration {
    /// Name used in rig files (C string).
    pub name: *const c_char,
    /// [`DeviceKind`](crate::DeviceKind) name (C string).
    pub kind: *const c_char,
    /// Human-readable config schema (C string).
    pub config_schema: *const c_char,
    /// Checks RON config text (a UTF-8 C string) against the driver's config type without
    /// opening anything.
    pub check_config:
        unsafe extern "C" fn(config: *const c_char, out: *mut ByteBuffer) -> CallStatus,
    /// Opens a driver from RON config text (a UTF-8 C string); on success writes the instance
    /// to `driver`.
    pub open: unsafe extern "C" fn(
        config: *const c_char,
        driver: *mut DriverHandle,
        out: *mut ByteBuffer,
    ) -> CallStatus,
    pub start: unsafe extern "C" fn(driver: DriverHandle, out: *mut ByteBuffer) -> CallStatus,
    /// Result: a [`DeviceState`](crate::DeviceState).
    pub read: unsafe extern "C" fn(driver: DriverHandle, out: *mut ByteBuffer) -> CallStatus,
    /// `command`: a [`DeviceCommand`](crate::DeviceCommand).
    pub write: unsafe extern "C" fn(
        driver: DriverHandle,
        command: ByteSlice,
        out: *mut ByteBuffer,
    ) -> CallStatus,
    pub stop: unsafe extern "C" fn(driver: DriverHandle, out: *mut ByteBuffer) -> CallStatus,
    /// Result: a [`DeviceDescription`](crate::DeviceDescription).
    pub describe: unsafe extern "C" fn(driver: DriverHandle, out: *mut ByteBuffer) -> CallStatus,
    /// Destroys the instance; the handle is invalid afterwards.
    pub close: unsafe extern "C" fn(driver: DriverHandle, out: *mut ByteBuffer) -> CallStatus,
    /// Halts the device without the driver's I/O thread
    /// ([`EmergencyStop::halt`](crate::EmergencyStop::halt)). Unlike every function above, it
    /// may be called from any thread while another call on the same instance is in progress
    /// (never concurrently with `close`). [`CallStatus::UNSUPPORTED`] if the driver has none.
    pub emergency_stop:
        unsafe extern "C" fn(driver: DriverHandle, out: *mut ByteBuffer) -> CallStatus,
    /// Whether the device is at rest, measured without the I/O thread
    /// ([`EmergencyStop::at_rest`](crate::EmergencyStop::at_rest)); result: an
    /// `Option<bool>`. Called as `emergency_stop` is.
    pub at_rest: unsafe extern "C" fn(driver: DriverHandle, out: *mut ByteBuffer) -> CallStatus,
}

// Safety: as for `PluginDeclaration`: immutable pointers to static data and functions.
unsafe impl Sync for DriverDeclaration {}

/// What a plugin's simulation entry point returns: a `'static` table of lock-step controls
/// over the world its devices share (see [`crate::simulation`]). Every function returns a
/// [`CallStatus`]; on anything but [`CallStatus::OK`] it writes a message to `error`: a
/// nul-terminated UTF-8 string allocated by the plugin, which the host hands back to
/// `free_string` (whoever allocates frees). Byte results go back to `free_buffer`.
#[repr(C)]
#[derive(Debug)]
pub struct SimulationDeclaration {
    /// Must equal the host's [`SIMULATION_ABI_VERSION`]; checked first.
    pub abi_version: u32,
    /// `size_of::<SimulationDeclaration>()` on the plugin side; checked with `abi_version`.
    pub declaration_size: u32,
    /// Starts a new trial. `world`: null for the world the devices were opened with, else
    /// `world_len` bytes of world-file text (UTF-8, not nul-terminated). On success writes
    /// the world's step count (0) to `steps`.
    pub reset: unsafe extern "C" fn(
        world: *const u8,
        world_len: usize,
        seed: u64,
        steps: *mut u64,
        error: *mut *mut c_char,
    ) -> CallStatus,
    /// Applies the pending commands and advances the world by `dt_ns` nanoseconds; on success
    /// writes the new step count to `steps`.
    pub step:
        unsafe extern "C" fn(dt_ns: u64, steps: *mut u64, error: *mut *mut c_char) -> CallStatus,
    /// Ground truth: on success writes UTF-8 JSON text to `out`.
    pub truth: unsafe extern "C" fn(out: *mut ByteBuffer, error: *mut *mut c_char) -> CallStatus,
    /// Frees a buffer `truth` returned.
    pub free_buffer: unsafe extern "C" fn(ByteBuffer),
    /// Frees an error string this plugin returned.
    pub free_string: unsafe extern "C" fn(*mut c_char),
}

// Safety: immutable `'static` data: function pointers only.
unsafe impl Sync for SimulationDeclaration {}

/// The outcome of an ABI call. A plain integer, not a Rust enum, so that no value the other
/// side writes can be an invalid discriminant.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CallStatus(pub u32);

impl CallStatus {
    /// The call succeeded; `out` holds its result.
    pub const OK: CallStatus = CallStatus(0);
    /// The driver returned an error; `out` holds it.
    pub const ERROR: CallStatus = CallStatus(1);
    /// The driver panicked; the glue caught it and `out` holds the panic message.
    pub const PANIC: CallStatus = CallStatus(2);
    /// `write` only: the driver refused this command and the device is otherwise healthy;
    /// `out` holds the reason.
    pub const REJECTED: CallStatus = CallStatus(3);
    /// The driver has no such function (an emergency stop it does not provide).
    pub const UNSUPPORTED: CallStatus = CallStatus(4);
}

/// Borrowed bytes passed from the host to the plugin for the duration of one call.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct ByteSlice {
    pub ptr: *const u8,
    pub len: usize,
}

impl ByteSlice {
    pub fn new(bytes: &[u8]) -> ByteSlice {
        ByteSlice {
            ptr: bytes.as_ptr(),
            len: bytes.len(),
        }
    }

    /// # Safety
    /// `ptr` must point at `len` readable bytes that outlive `'a` (or `len` must be 0).
    pub unsafe fn as_bytes<'a>(&self) -> &'a [u8] {
        if self.len == 0 {
            &[]
        } else {
            // Safety: guaranteed by the caller.
            unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
        }
    }
}

/// Bytes allocated by the plugin and owned by the host until it passes them back to
/// [`PluginDeclaration::free_buffer`]. The empty buffer has a null pointer and needs no free.
#[repr(C)]
#[derive(Debug)]
pub struct ByteBuffer {
    pub ptr: *mut u8,
    pub len: usize,
    pub capacity: usize,
}

impl ByteBuffer {
    /// The empty buffer.
    pub const EMPTY: ByteBuffer = ByteBuffer {
        ptr: std::ptr::null_mut(),
        len: 0,
        capacity: 0,
    };

    /// Hands a vector's allocation over (plugin side).
    pub fn from_vec(bytes: Vec<u8>) -> ByteBuffer {
        if bytes.capacity() == 0 {
            return ByteBuffer::EMPTY;
        }
        let mut bytes = std::mem::ManuallyDrop::new(bytes);
        ByteBuffer {
            ptr: bytes.as_mut_ptr(),
            len: bytes.len(),
            capacity: bytes.capacity(),
        }
    }

    /// Reads the bytes (host side) without taking ownership.
    ///
    /// # Safety
    /// The buffer must have been produced by [`ByteBuffer::from_vec`] and not yet freed.
    pub unsafe fn as_bytes(&self) -> &[u8] {
        if self.ptr.is_null() {
            &[]
        } else {
            // Safety: guaranteed by the caller.
            unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
        }
    }

    /// Takes the allocation back (plugin side, inside `free_buffer`).
    ///
    /// # Safety
    /// The buffer must have been produced by [`ByteBuffer::from_vec`] in this same library
    /// and not yet freed.
    pub unsafe fn into_vec(self) -> Vec<u8> {
        if self.ptr.is_null() {
            Vec::new()
        } else {
            // Safety: guaranteed by the caller: this is the vector's original allocation.
            unsafe { Vec::from_raw_parts(self.ptr, self.len, self.capacity) }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn api_versions_follow_cargo_semver_compatibility() {
        assert!(api_versions_compatible("0.1.0", "0.1.7"));
        assert!(api_versions_compatible("1.2.0", "1.0.3"));
        assert!(!api_versions_compatible("0.1.0", "0.2.0"));
        assert!(!api_versions_compatible("1.0.0", "2.0.0"));
        assert!(!api_versions_compatible("0.0.1", "0.0.2"));
        assert!(!api_versions_compatible("0.1.0", "not a version"));
        assert!(api_versions_compatible(API_VERSION, API_VERSION));
    }
}

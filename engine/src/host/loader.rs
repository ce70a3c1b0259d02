//! Loading plugin libraries and reading their declarations, refusing anything that is not a
//! compatible tendon plugin with a message that says what is wrong and what to do.
//!
//! Checks, in order — the file checks come before `dlopen`, because opening a library runs its
//! initialisers, i.e. its code:
//! 1. as ssh checks a key: the file and every directory above it are owned by root or by the
//!    user running tendon, and none is writable by group or others (anyone who could write
//!    one could swap the code tendon runs). A sticky directory owned by root (as `/tmp`) is
//!    the one exception: there only an entry's owner may rename or delete it;
//! 2. the file is opened once, and everything after reads that open file: it starts like a
//!    shared library (ELF, Mach-O or PE), it is the file the checks above saw (same device
//!    and inode), and `dlopen` opens it through `/proc/self/fd/N` on Linux, so no one can
//!    swap the file between the checks and the load;
//! 3. `dlopen` succeeds (all symbols resolved now, not lazily mid-run);
//! 4. it exports [`ENTRY_POINT`];
//! 5. its ABI version and declaration size match this host's (read before any other field);
//! 6. its api-crate version is semver-compatible with this host's, and it was built from the
//!    same api-crate source ([`API_FINGERPRINT`]): a changed signature or field order
//!    without a version bump still fails;
//! 7. it unwinds on panic (a `panic = "abort"` plugin would abort the host on a driver's bug);
//! 8. its declaration is well formed (C strings, known device kinds);
//! 9. if it exports the optional [`SIMULATION_ENTRY_POINT`], its simulation declaration's ABI
//!    version and size match this host's (a plugin without it simply has no simulation).
//!
//! Libraries are never unloaded: a loaded plugin is leaked for the life of the process, because
//! a plugin's thread-local destructors, and driver threads the host had to abandon, may still
//! run its code. Loading the same file again returns the same [`Plugin`]; a file that has
//! changed since (another inode, size or modification time) is refused, since a library
//! cannot be replaced in a running process.

use std::{
    ffi::{CStr, c_char},
    path::{Path, PathBuf},
    sync::Mutex,
};

use tendon_plugin_api::{
    DeviceKind,
    abi::{
        ABI_VERSION, API_FINGERPRINT, API_VERSION, DriverDeclaration, ENTRY_POINT,
        ENTRY_POINT_SYMBOL, EntryPoint, OLDER_ENTRY_POINT_SYMBOLS, PluginDeclaration,
        SIMULATION_ABI_VERSION, SIMULATION_ENTRY_POINT, SIMULATION_ENTRY_POINT_SYMBOL,
        SimulationDeclaration, SimulationEntryPoint, api_versions_compatible,
    },
};

/// A loaded, checked plugin. Lives until the process exits.
#[derive(Debug)]
pub struct Plugin {
    /// The name the plugin declares.
    pub name: String,
    pub path: PathBuf,
    /// The file as it was loaded, to tell a changed file from the loaded one.
    identity: FileIdentity,
    /// The tendon-plugin-api version it was built against.
    pub api_version: String,
    pub drivers: Vec<DriverInfo>,
    /// The plugin's lock-step simulation control, if it exports one.
    simulation: Option<&'static SimulationDeclaration>,
}

/// One driver a plugin declares.
pub struct DriverInfo {
    pub name: String,
    pub kind: DeviceKind,
    /// Human-readable config schema, as the driver declares it.
    pub config_schema: String,
    pub(crate) declaration: &'static DriverDeclaration,
    pub(crate) free_buffer: unsafe extern "C" fn(tendon_plugin_api::abi::ByteBuffer),
}

impl std::fmt::Debug for DriverInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DriverInfo")
            .field("name", &self.name)
            .field("kind", &self.kind)
            .field("config_schema", &self.config_schema)
            .finish_non_exhaustive()
    }
}

impl Plugin {
    /// The driver called `name`.
    pub fn driver(&self, name: &str) -> Option<&DriverInfo> {
        self.drivers.iter().find(|driver| driver.name == name)
    }

    /// The plugin's simulation control — present when the plugin exports
    /// [`SIMULATION_ENTRY_POINT`] (its devices share a simulated world that the host steps in
    /// lock-step); `None` for a plugin of real hardware.
    pub fn simulation(&'static self) -> Option<super::sim_control::PluginSimulation> {
        self.simulation
            .map(|declaration| super::sim_control::PluginSimulation::new(self, declaration))
    }

    /// The names of its drivers, for messages.
    pub fn driver_names(&self) -> Vec<&str> {
        self.drivers.iter().map(|d| d.name.as_str()).collect()
    }
}

/// Why a plugin file was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LoadError {
    #[error("cannot read plugin {path}: {message}")]
    Unreadable { path: PathBuf, message: String },
    #[error(
        "refusing plugin {path}: it is writable by other users (mode {mode:o}), so anyone could \
         replace the code tendon runs; fix with `chmod go-w {path}`"
    )]
    WritableByOthers { path: PathBuf, mode: u32 },
    #[error(
        "refusing plugin {path}: its directory {dir} is writable by other users (mode \
         {mode:o}), so anyone could replace the plugin; fix with `chmod go-w {dir}`"
    )]
    DirectoryWritableByOthers {
        path: PathBuf,
        dir: PathBuf,
        mode: u32,
    },
    #[error(
        "refusing plugin {path}: {owned} is owned by uid {owner}, neither root nor you (uid \
         {uid}), so its owner could replace the code tendon runs"
    )]
    NotOwned {
        path: PathBuf,
        owned: PathBuf,
        owner: u32,
        uid: u32,
    },
    #[error(
        "refusing plugin {path}: the file changed while it was being checked (another file is \
         there now); try again"
    )]
    Swapped { path: PathBuf },
    #[error(
        "plugin {path} has changed on disk since this process loaded it, and a loaded library \
         cannot be replaced: restart tendon to use the new build"
    )]
    Changed { path: PathBuf },
    #[error("{path} is not a shared library ({reason}); a plugin is a cdylib built by cargo")]
    NotSharedLibrary { path: PathBuf, reason: String },
    #[error("cannot load plugin {path}: {message}")]
    Open { path: PathBuf, message: String },
    #[error(
        "{path} is a shared library but not a tendon plugin: it has no entry point \
         `{ENTRY_POINT}` (a plugin exports one with tendon_plugin_api::export_plugin!)"
    )]
    NoEntryPoint { path: PathBuf },
    #[error(
        "plugin {path} uses plugin ABI version {found} (declaration size {size}), but this tendon \
         speaks ABI version {ABI_VERSION}: rebuild the plugin against tendon-plugin-api \
         {API_VERSION}"
    )]
    AbiMismatch {
        path: PathBuf,
        found: u32,
        size: u32,
    },
    #[error(
        "plugin {path} uses plugin ABI version {found}, but this tendon speaks ABI version \
         {ABI_VERSION}: rebuild the plugin against tendon-plugin-api {API_VERSION}"
    )]
    OlderAbi { path: PathBuf, found: u32 },
    #[error(
        "plugin {path} was built against tendon-plugin-api {found}, which is incompatible with \
         this tendon's {API_VERSION}: rebuild the plugin against tendon-plugin-api {API_VERSION}"
    )]
    ApiMismatch { path: PathBuf, found: String },
    #[error(
        "plugin {path} was built from another source of tendon-plugin-api (its {version}, \
         fingerprint {found:016x}; this tendon's {API_VERSION}, {API_FINGERPRINT:016x}): the \
         types crossing the boundary may differ; rebuild the plugin against this tendon's \
         tendon-plugin-api source"
    )]
    FingerprintMismatch {
        path: PathBuf,
        version: String,
        found: u64,
    },
    #[error(
        "refusing plugin {path}: it was built with `panic = \"abort\"`, so a bug in one of its \
         drivers would abort tendon instead of faulting that device; build it with the default \
         `panic = \"unwind\"`"
    )]
    PanicAbort { path: PathBuf },
    #[error("plugin {path} has a malformed declaration: {reason}")]
    BadDeclaration { path: PathBuf, reason: String },
}

/// Every plugin loaded so far, by canonical path.
static LOADED: Mutex<Vec<&'static Plugin>> = Mutex::new(Vec::new());

/// Loads and checks the plugin at `path`, or returns the already loaded one.
pub fn load_plugin(path: &Path) -> Result<&'static Plugin, LoadError> {
    let path = path.canonicalize().map_err(|e| LoadError::Unreadable {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    // The file checks run every time: the file may have changed since it was loaded.
    let checked = check_permissions(&path)?;
    let unreadable = |e: std::io::Error| LoadError::Unreadable {
        path: path.clone(),
        message: e.to_string(),
    };
    let file = std::fs::File::open(&path).map_err(unreadable)?;
    let opened = file.metadata().map_err(unreadable)?;
    // The open file is the one the path checks judged, and passes the file checks itself.
    let identity = FileIdentity::of(&opened);
    if !identity.same_file(&FileIdentity::of(&checked)) {
        return Err(LoadError::Swapped { path });
    }
    check_file(&path, &opened)?;
    check_magic(&path, &file)?;
    let mut loaded = LOADED
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(plugin) = loaded.iter().find(|plugin| plugin.path == path) {
        if plugin.identity != identity {
            return Err(LoadError::Changed { path });
        }
        return Ok(plugin);
    }
    let library = open_library(&path, &file)?;
    // Kept for the life of the process, whatever the checks below find: its initialisers
    // have run, so it is never unloaded (see the module docs), and the descriptor's number
    // names it to the dynamic loader (`/proc/self/fd/N`), so a reused number would make the
    // next `dlopen` of that name return this library instead of the new file.
    let library: &'static libloading::Library = Box::leak(Box::new(library));
    std::mem::forget(file);
    // Safety: the entry point's type is fixed by the ABI; a library that exports the symbol
    // with another type is not a tendon plugin, which the version checks below catch as far
    // as any loader can.
    let entry: EntryPoint = unsafe {
        match library.get::<EntryPoint>(ENTRY_POINT_SYMBOL) {
            Ok(symbol) => *symbol,
            Err(_) => {
                // An older plugin: say which ABI it speaks rather than "not a plugin".
                let older = OLDER_ENTRY_POINT_SYMBOLS
                    .iter()
                    .find(|(_, symbol)| library.get::<*const ()>(symbol).is_ok());
                return Err(match older {
                    Some(&(found, _)) => LoadError::OlderAbi { path, found },
                    None => LoadError::NoEntryPoint { path },
                });
            }
        }
    };
    // Safety: as for the entry point; this one is optional.
    let simulation_entry: Option<SimulationEntryPoint> = unsafe {
        library
            .get::<SimulationEntryPoint>(SIMULATION_ENTRY_POINT_SYMBOL)
            .ok()
            .map(|symbol| *symbol)
    };
    // Safety: calling the plugin's entry point, which returns a pointer to static data.
    let declaration = unsafe { entry() };
    // Safety: checked non-null; the plugin promises a 'static declaration.
    let mut plugin = unsafe { read_declaration(&path, declaration, identity) }?;
    if let Some(simulation_entry) = simulation_entry {
        // Safety: as for the entry point: a pointer to the plugin's static declaration.
        let declaration = unsafe { simulation_entry() };
        plugin.simulation = Some(unsafe { read_simulation_declaration(&path, declaration) }?);
    }
    let plugin: &'static Plugin = Box::leak(Box::new(plugin));
    loaded.push(plugin);
    tracing::info!(plugin = %plugin.name, path = %path.display(), "loaded plugin");
    Ok(plugin)
}

/// The path checks (see the module docs): every directory above the file, and the file as
/// the path names it; returns the file's metadata, which the open file must match.
#[cfg(unix)]
fn check_permissions(path: &Path) -> Result<std::fs::Metadata, LoadError> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let stat = |p: &Path| {
        std::fs::metadata(p).map_err(|e| LoadError::Unreadable {
            path: p.to_path_buf(),
            message: e.to_string(),
        })
    };
    let metadata = stat(path)?;
    check_file(path, &metadata)?;
    for dir in path
        .ancestors()
        .skip(1)
        .filter(|d| !d.as_os_str().is_empty())
    {
        let dir_metadata = stat(dir)?;
        let dir_mode = dir_metadata.permissions().mode() & 0o7777;
        // Sticky and root's (as /tmp): only an entry's owner may rename or delete it.
        if dir_mode & 0o1000 != 0 && dir_metadata.uid() == 0 {
            continue;
        }
        owned_by_root_or_us(path, dir, &dir_metadata)?;
        if writable_by_others(&dir_metadata) {
            return Err(LoadError::DirectoryWritableByOthers {
                path: path.to_path_buf(),
                dir: dir.to_path_buf(),
                mode: dir_mode,
            });
        }
    }
    Ok(metadata)
}

/// The file's own owner and mode.
#[cfg(unix)]
fn check_file(path: &Path, metadata: &std::fs::Metadata) -> Result<(), LoadError> {
    use std::os::unix::fs::PermissionsExt;
    owned_by_root_or_us(path, path, metadata)?;
    if writable_by_others(metadata) {
        return Err(LoadError::WritableByOthers {
            path: path.to_path_buf(),
            mode: metadata.permissions().mode() & 0o7777,
        });
    }
    Ok(())
}

#[cfg(not(unix))]
fn check_file(_path: &Path, _metadata: &std::fs::Metadata) -> Result<(), LoadError> {
    Ok(())
}

#[cfg(unix)]
fn owned_by_root_or_us(path: &Path, owned: &Path, m: &std::fs::Metadata) -> Result<(), LoadError> {
    use std::os::unix::fs::MetadataExt;
    // Safety: geteuid has no preconditions and cannot fail.
    let uid = unsafe { libc::geteuid() };
    if m.uid() == 0 || m.uid() == uid {
        return Ok(());
    }
    Err(LoadError::NotOwned {
        path: path.to_path_buf(),
        owned: owned.to_path_buf(),
        owner: m.uid(),
        uid,
    })
}

/// Writable by others, or by a group other than the user's own private group (the group
/// named as the user, with no other members: what a umask of 002 leaves on every file).
#[cfg(unix)]
fn writable_by_others(m: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let mode = m.permissions().mode();
    mode & 0o002 != 0 || (mode & 0o020 != 0 && !private_group_of_user(m.gid()))
}

/// Whether `gid` is the running user's private group.
#[cfg(unix)]
fn private_group_of_user(gid: u32) -> bool {
    // Safety: getpwuid and getgrgid return null or pointers to static records, read at once
    // (the loader runs under its lock, so no call of ours overwrites them meanwhile).
    unsafe {
        let user = libc::getpwuid(libc::geteuid());
        let group = libc::getgrgid(gid);
        if user.is_null() || group.is_null() {
            return false;
        }
        let user_name = CStr::from_ptr((*user).pw_name);
        if CStr::from_ptr((*group).gr_name) != user_name {
            return false;
        }
        let mut member = (*group).gr_mem;
        while !member.is_null() && !(*member).is_null() {
            if CStr::from_ptr(*member) != user_name {
                return false;
            }
            member = member.add(1);
        }
        true
    }
}

/// What tells one file, and one version of it, from another.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct FileIdentity {
    device: u64,
    inode: u64,
    size: u64,
    modified_ns: i128,
}

impl FileIdentity {
    #[cfg(unix)]
    fn of(m: &std::fs::Metadata) -> FileIdentity {
        use std::os::unix::fs::MetadataExt;
        FileIdentity {
            device: m.dev(),
            inode: m.ino(),
            size: m.size(),
            modified_ns: i128::from(m.mtime()) * 1_000_000_000 + i128::from(m.mtime_nsec()),
        }
    }

    #[cfg(not(unix))]
    fn of(m: &std::fs::Metadata) -> FileIdentity {
        let modified_ns = m
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_nanos() as i128);
        FileIdentity {
            device: 0,
            inode: 0,
            size: m.len(),
            modified_ns,
        }
    }

    /// The same file (not necessarily the same version of it).
    fn same_file(&self, other: &FileIdentity) -> bool {
        (self.device, self.inode) == (other.device, other.inode)
    }
}

#[cfg(not(unix))]
fn check_permissions(path: &Path) -> Result<std::fs::Metadata, LoadError> {
    std::fs::metadata(path).map_err(|e| LoadError::Unreadable {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Shared libraries start with one of these: ELF, Mach-O (32/64-bit, either byte order, fat),
/// PE ("MZ").
fn check_magic(path: &Path, file: &std::fs::File) -> Result<(), LoadError> {
    use std::io::Read;
    let mut head = [0u8; 4];
    let read = (&*file)
        .read(&mut head)
        .map_err(|e| LoadError::Unreadable {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    let head = &head[..read];
    let known: [&[u8]; 7] = [
        b"\x7fELF",
        &[0xfe, 0xed, 0xfa, 0xce],
        &[0xfe, 0xed, 0xfa, 0xcf],
        &[0xce, 0xfa, 0xed, 0xfe],
        &[0xcf, 0xfa, 0xed, 0xfe],
        &[0xca, 0xfe, 0xba, 0xbe],
        b"MZ",
    ];
    if known.iter().any(|magic| head.starts_with(magic)) {
        Ok(())
    } else {
        Err(LoadError::NotSharedLibrary {
            path: path.to_path_buf(),
            reason: "no ELF, Mach-O or PE header".to_string(),
        })
    }
}

fn open_library(path: &Path, file: &std::fs::File) -> Result<libloading::Library, LoadError> {
    let error = |e: libloading::Error| LoadError::Open {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    #[cfg(unix)]
    {
        use libloading::os::unix::{Library, RTLD_LOCAL, RTLD_NOW};
        // The file already open and checked, not whatever the path names by now.
        #[cfg(target_os = "linux")]
        let opened = {
            use std::os::fd::AsRawFd;
            PathBuf::from(format!("/proc/self/fd/{}", file.as_raw_fd()))
        };
        #[cfg(not(target_os = "linux"))]
        let opened = {
            let _ = file;
            path.to_path_buf()
        };
        // Safety: loading a library runs its initialisers; the file checks above are what we
        // can do before that. RTLD_NOW: unresolved symbols fail here, not in the middle of a run.
        unsafe { Library::open(Some(&opened), RTLD_NOW | RTLD_LOCAL) }
            .map(libloading::Library::from)
            .map_err(error)
    }
    #[cfg(not(unix))]
    {
        // Safety: as above.
        unsafe { libloading::Library::new(path) }.map_err(error)
    }
}

/// Reads a C string the plugin declared.
///
/// # Safety
/// `ptr` must be null or point at a nul-terminated string that lives forever.
unsafe fn c_string(path: &Path, ptr: *const c_char, what: &str) -> Result<String, LoadError> {
    let bad = |reason: String| LoadError::BadDeclaration {
        path: path.to_path_buf(),
        reason,
    };
    if ptr.is_null() {
        return Err(bad(format!("{what} is a null pointer")));
    }
    // Safety: guaranteed by the caller.
    let text = unsafe { CStr::from_ptr(ptr) };
    text.to_str()
        .map(str::to_string)
        .map_err(|_| bad(format!("{what} is not UTF-8")))
}

/// Checks the declaration, leading fields first.
///
/// # Safety
/// `declaration` must be null or point at the plugin's static declaration.
unsafe fn read_declaration(
    path: &Path,
    declaration: *const PluginDeclaration,
    identity: FileIdentity,
) -> Result<Plugin, LoadError> {
    let path_buf = path.to_path_buf();
    if declaration.is_null() {
        return Err(LoadError::BadDeclaration {
            path: path_buf,
            reason: "the entry point returned a null pointer".to_string(),
        });
    }
    // Read only the two leading fields, which every ABI version shares, until they match.
    let leading = declaration.cast::<u32>();
    // Safety: every ABI version starts with two u32s.
    let (abi_version, size) = unsafe { (leading.read(), leading.add(1).read()) };
    if abi_version != ABI_VERSION || size as usize != size_of::<PluginDeclaration>() {
        return Err(LoadError::AbiMismatch {
            path: path_buf,
            found: abi_version,
            size,
        });
    }
    // Safety: the ABI version and size match, so this is our layout.
    let declaration: &'static PluginDeclaration = unsafe { &*declaration };
    // Safety (all c_string calls): declared static C strings.
    let api_version = unsafe { c_string(path, declaration.api_version, "api_version") }?;
    if !api_versions_compatible(API_VERSION, &api_version) {
        return Err(LoadError::ApiMismatch {
            path: path_buf,
            found: api_version,
        });
    }
    if declaration.api_fingerprint != API_FINGERPRINT {
        return Err(LoadError::FingerprintMismatch {
            path: path_buf,
            version: api_version,
            found: declaration.api_fingerprint,
        });
    }
    match declaration.panic_unwind {
        1 => {}
        0 => return Err(LoadError::PanicAbort { path: path_buf }),
        other => {
            return Err(LoadError::BadDeclaration {
                path: path_buf,
                reason: format!("panic_unwind is {other}, not 0 or 1"),
            });
        }
    }
    let name = unsafe { c_string(path, declaration.plugin_name, "plugin_name") }?;
    let table: &'static [DriverDeclaration] = if declaration.driver_count == 0 {
        &[]
    } else if declaration.drivers.is_null() {
        return Err(LoadError::BadDeclaration {
            path: path_buf,
            reason: "drivers is a null pointer".to_string(),
        });
    } else {
        // Safety: the plugin declares `driver_count` static entries.
        unsafe { std::slice::from_raw_parts(declaration.drivers, declaration.driver_count) }
    };
    let mut drivers = Vec::with_capacity(table.len());
    for entry in table {
        let driver_name = unsafe { c_string(path, entry.name, "a driver name") }?;
        let kind = unsafe { c_string(path, entry.kind, "a driver kind") }?;
        let kind = kind
            .parse::<DeviceKind>()
            .map_err(|e| LoadError::BadDeclaration {
                path: path.to_path_buf(),
                reason: format!("driver `{driver_name}`: {e}"),
            })?;
        let config_schema = unsafe { c_string(path, entry.config_schema, "a config schema") }?;
        drivers.push(DriverInfo {
            name: driver_name,
            kind,
            config_schema,
            declaration: entry,
            free_buffer: declaration.free_buffer,
        });
    }
    Ok(Plugin {
        name,
        path: path_buf,
        identity,
        api_version,
        drivers,
        simulation: None,
    })
}

/// Checks a simulation declaration, leading fields first.
///
/// # Safety
/// `declaration` must be null or point at the plugin's static simulation declaration.
unsafe fn read_simulation_declaration(
    path: &Path,
    declaration: *const SimulationDeclaration,
) -> Result<&'static SimulationDeclaration, LoadError> {
    if declaration.is_null() {
        return Err(LoadError::BadDeclaration {
            path: path.to_path_buf(),
            reason: format!("`{SIMULATION_ENTRY_POINT}` returned a null pointer"),
        });
    }
    let leading = declaration.cast::<u32>();
    // Safety: every simulation ABI version starts with two u32s.
    let (abi_version, size) = unsafe { (leading.read(), leading.add(1).read()) };
    if abi_version != SIMULATION_ABI_VERSION || size as usize != size_of::<SimulationDeclaration>()
    {
        return Err(LoadError::BadDeclaration {
            path: path.to_path_buf(),
            reason: format!(
                "its simulation interface has ABI version {abi_version} (declaration size \
                 {size}), but this tendon speaks simulation ABI version \
                 {SIMULATION_ABI_VERSION}: rebuild the plugin against tendon-plugin-api \
                 {API_VERSION}"
            ),
        });
    }
    // Safety: the version and size match, so this is our layout, and it is static.
    Ok(unsafe { &*declaration })
}

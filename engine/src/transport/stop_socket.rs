//! The local socket of a one-process run: how `tendon stop` in another shell reaches a
//! `tendon run` that opened no network listener.
//!
//! The run's zenoh session listens on a Unix-domain socket (`unixsock-stream/…`) in a
//! directory only the user may enter: `$XDG_RUNTIME_DIR/tendon` where the session manager
//! provides one, else `<temp dir>/tendon-<uid>`. The directory is created with mode 0700, and a
//! directory there that another user owns, or that others may enter, is refused rather than
//! used, as ssh refuses a key others could read: whoever can reach the socket can command the
//! rig. The socket is named `<rig>.<pid>.<n>.sock`, so the tools can pick a rig's runs without
//! connecting to each; zenoh removes it when the session closes. `tendon stop` and
//! `tendon reset` connect to every such socket, as well as to the default TCP endpoint.

use std::{
    path::{Path, PathBuf},
    sync::atomic::{AtomicU64, Ordering},
};

/// The directory of the stop sockets, created if missing; an error if it is not private to
/// this user.
pub fn dir() -> Result<PathBuf, String> {
    let dir = dir_path();
    if let Err(e) = create_private(&dir)
        && e.kind() != std::io::ErrorKind::AlreadyExists
    {
        return Err(format!("cannot create {}: {e}", dir.display()));
    }
    check_private(&dir)?;
    Ok(dir)
}

/// Where the directory is (not created).
fn dir_path() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from) {
        Some(runtime) if runtime.is_absolute() && runtime.is_dir() => runtime.join("tendon"),
        _ => std::env::temp_dir().join(format!("tendon-{}", uid())),
    }
}

fn uid() -> u32 {
    // Safety: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

fn create_private(dir: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::DirBuilderExt;
    std::fs::DirBuilder::new().mode(0o700).create(dir)
}

/// A directory this user owns and nobody else may enter (not a symlink to one).
fn check_private(dir: &Path) -> Result<(), String> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let m = std::fs::symlink_metadata(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    if !m.is_dir() {
        return Err(format!("{} is not a directory", dir.display()));
    }
    if m.uid() != uid() {
        return Err(format!(
            "{} is owned by uid {}, not you (uid {}): another user could reach the rig through \
             it",
            dir.display(),
            m.uid(),
            uid()
        ));
    }
    let mode = m.permissions().mode() & 0o777;
    if mode & 0o077 != 0 {
        return Err(format!(
            "{} has mode {mode:03o}: others could reach the rig through it (it must be 700)",
            dir.display()
        ));
    }
    Ok(())
}

/// A new socket path for a run of `rig` in this process (the directory is made private
/// first). Not created: zenoh creates the socket when it listens.
pub fn path_for(rig: &str) -> Result<PathBuf, String> {
    static RUNS: AtomicU64 = AtomicU64::new(0);
    let n = RUNS.fetch_add(1, Ordering::Relaxed);
    let path = dir()?.join(format!("{rig}.{}.{n}.sock", std::process::id()));
    // sockaddr_un holds 108 bytes, the terminating nul included.
    if path.as_os_str().len() >= 108 {
        return Err(format!(
            "the socket path {} is longer than a Unix socket address allows",
            path.display()
        ));
    }
    Ok(path)
}

/// The zenoh endpoint of a socket path.
pub fn endpoint(path: &Path) -> String {
    format!("unixsock-stream/{}", path.display())
}

/// The sockets of live runs, of `rig` only if given, oldest name first. A socket left by a
/// process that no longer exists (it crashed) is removed. Nothing is created, and a
/// directory that is not private is not looked into.
pub fn live(rig: Option<&str>) -> Vec<PathBuf> {
    let dir = dir_path();
    if check_private(&dir).is_err() {
        return Vec::new();
    }
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|path| {
            let Some((name_rig, pid)) = parse(path) else {
                return false;
            };
            if !Path::new(&format!("/proc/{pid}")).exists() {
                let _ = std::fs::remove_file(path);
                let _ = std::fs::remove_file(format!("{}.lock", path.display()));
                return false;
            }
            rig.is_none_or(|r| r == name_rig)
        })
        .collect();
    found.sort();
    found
}

/// `<rig>.<pid>.<n>.sock` → (rig, pid).
fn parse(path: &Path) -> Option<(String, u32)> {
    let name = path.file_name()?.to_str()?.strip_suffix(".sock")?;
    let mut parts = name.rsplitn(3, '.');
    let _n: u64 = parts.next()?.parse().ok()?;
    let pid = parts.next()?.parse().ok()?;
    Some((parts.next()?.to_string(), pid))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn socket_names_carry_the_rig_and_the_pid() {
        assert_eq!(
            parse(Path::new("/x/sim_wam.rig.42.3.sock")),
            Some(("sim_wam.rig".to_string(), 42))
        );
        assert_eq!(parse(Path::new("/x/lab.42.3.sock.lock")), None);
        assert_eq!(parse(Path::new("/x/lab.sock")), None);
    }

    #[test]
    fn a_directory_others_may_enter_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("tendon-stop-socket-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        create_private(&dir).unwrap();
        assert_eq!(check_private(&dir), Ok(()));
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        let err = check_private(&dir).unwrap_err();
        assert!(err.contains("has mode 755"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

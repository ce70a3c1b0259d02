//! Where plugins are looked for. A rig names plugins, never paths; the loader looks for each
//! plugin's library file in these directories, first match wins:
//!
//! 1. `--plugin-dir DIR` (repeatable) — the user's explicit choice;
//! 2. the `TENDON_PLUGIN_PATH` environment variable (directories separated like `PATH`);
//! 3. the rig file's `plugin_dirs`, relative to the rig file, and only those under a trusted
//!    root: the workspace tendon was built from, tendon's install prefix (the directory above
//!    its executable's), or a directory of 1 or 2. A rig file is data, often shared: it must
//!    not be able to make tendon `dlopen` an arbitrary path. A refused directory is listed,
//!    with why, when a plugin is not found;
//! 4. the directory of the running `tendon` executable — where cargo puts the workspace's own
//!    plugins, and where an installation puts plugins shipped with tendon.
//!
//! A plugin named `tendon-plugin-example` is the file `libtendon_plugin_example.so` on Linux
//! (`libtendon_plugin_example.dylib` on macOS, `tendon_plugin_example.dll` on Windows): the
//! name cargo gives a `cdylib` of that package.

use std::{
    fmt,
    path::{Path, PathBuf},
};

use super::{rig::Rig, workspace_build::WorkspaceBuild};

/// The environment variable listing extra plugin directories.
pub const PLUGIN_PATH_ENV: &str = "TENDON_PLUGIN_PATH";

/// Where a search directory came from, for messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchOrigin {
    CommandLine,
    Environment,
    RigFile,
    Executable,
}

impl fmt::Display for SearchOrigin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SearchOrigin::CommandLine => "--plugin-dir",
            SearchOrigin::Environment => PLUGIN_PATH_ENV,
            SearchOrigin::RigFile => "rig file plugin_dirs",
            SearchOrigin::Executable => "next to the tendon executable",
        })
    }
}

/// The ordered plugin directories, and optionally a workspace whose plugin packages are built
/// before they are looked for.
#[derive(Debug, Clone, Default)]
pub struct PluginSearch {
    dirs: Vec<(PathBuf, SearchOrigin)>,
    /// Rig-file directories outside every trusted root: never searched.
    refused: Vec<PathBuf>,
    workspace: Option<WorkspaceBuild>,
}

impl PluginSearch {
    /// An empty search: no directories, no workspace builds.
    pub fn new() -> PluginSearch {
        PluginSearch::default()
    }

    /// The standard search for a rig: `cli_dirs`, then [`PLUGIN_PATH_ENV`], then the rig's
    /// `plugin_dirs`, then the executable's directory; plus, when tendon runs from its source
    /// tree under cargo, building the rig's workspace plugins first ([`WorkspaceBuild`]).
    pub fn for_rig(rig: &Rig, cli_dirs: &[PathBuf]) -> PluginSearch {
        let mut search = PluginSearch::new();
        for dir in cli_dirs {
            search = search.with_dir(dir, SearchOrigin::CommandLine);
        }
        if let Some(paths) = std::env::var_os(PLUGIN_PATH_ENV) {
            for dir in std::env::split_paths(&paths).filter(|p| !p.as_os_str().is_empty()) {
                search = search.with_dir(dir, SearchOrigin::Environment);
            }
        }
        let workspace = WorkspaceBuild::detect();
        let exe_dir = match &workspace {
            Some(workspace) => Some(workspace.output_dir()),
            None => std::env::current_exe()
                .ok()
                .and_then(|exe| exe.parent().map(Path::to_path_buf)),
        };
        let mut roots: Vec<PathBuf> = search.dirs.iter().map(|(d, _)| d.clone()).collect();
        roots.extend(
            workspace
                .as_ref()
                .and_then(|w| w.manifest.parent().map(Path::to_path_buf)),
        );
        roots.extend(
            std::env::current_exe()
                .ok()
                .and_then(|exe| exe.parent()?.parent().map(Path::to_path_buf)),
        );
        // Never the whole file system, nor a root anyone may write to.
        roots.retain(|r| r.parent().is_some() && !writable_by_anyone(r));
        for dir in &rig.plugin_dirs {
            if under_any(dir, &roots) {
                search = search.with_dir(dir, SearchOrigin::RigFile);
            } else {
                search.refused.push(dir.clone());
            }
        }
        if let Some(dir) = exe_dir {
            search = search.with_dir(dir, SearchOrigin::Executable);
        }
        search.workspace = workspace;
        search
    }

    /// Appends a directory.
    pub fn with_dir(mut self, dir: impl Into<PathBuf>, origin: SearchOrigin) -> PluginSearch {
        self.dirs.push((dir.into(), origin));
        self
    }

    /// Builds workspace plugins with `workspace` before looking for them.
    pub fn with_workspace_build(mut self, workspace: WorkspaceBuild) -> PluginSearch {
        self.workspace = Some(workspace);
        self
    }

    /// The directories, in search order.
    pub fn dirs(&self) -> &[(PathBuf, SearchOrigin)] {
        &self.dirs
    }

    pub fn workspace_build(&self) -> Option<&WorkspaceBuild> {
        self.workspace.as_ref()
    }

    /// The path of `plugin`'s library in the first directory that has it.
    pub fn find(&self, plugin: &str) -> Option<PathBuf> {
        let file_name = library_file_name(plugin);
        self.dirs
            .iter()
            .map(|(dir, _)| dir.join(&file_name))
            .find(|path| path.is_file())
    }

    /// The directories, for a "not found" message.
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = self
            .dirs
            .iter()
            .map(|(dir, origin)| format!("{} ({origin})", dir.display()))
            .collect();
        parts.extend(self.refused.iter().map(|dir| {
            format!(
                "not {} (rig file plugin_dirs, refused: not under the workspace, tendon's install \
                 prefix, a --plugin-dir or a {PLUGIN_PATH_ENV} directory; pass it with \
                 --plugin-dir to trust it)",
                dir.display()
            )
        }));
        if parts.is_empty() {
            return "no plugin directories are configured".to_string();
        }
        parts.join(", ")
    }
}

/// Whether others may write to `dir` (a missing directory is not).
fn writable_by_anyone(dir: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::metadata(dir).is_ok_and(|m| m.permissions().mode() & 0o002 != 0)
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        false
    }
}

/// Whether `dir` is one of `roots` or inside one, comparing real paths (`..` and symbolic
/// links resolved); a directory that does not exist is trusted only if its path is.
fn under_any(dir: &Path, roots: &[PathBuf]) -> bool {
    let real = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    let dir = real(dir);
    roots.iter().any(|root| dir.starts_with(real(root)))
}

/// The platform's file name for plugin `plugin`'s library.
pub fn library_file_name(plugin: &str) -> std::ffi::OsString {
    libloading::library_filename(plugin.replace('-', "_"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plugin_names_map_to_cargo_cdylib_file_names() {
        let name = library_file_name("tendon-plugin-example");
        let name = name.to_string_lossy();
        assert!(name.contains("tendon_plugin_example"), "{name}");
    }

    #[test]
    fn finds_the_first_directory_that_has_the_plugin() {
        let root = std::env::temp_dir().join(format!("tendon-search-{}", std::process::id()));
        let (first, second) = (root.join("first"), root.join("second"));
        std::fs::create_dir_all(&first).unwrap();
        std::fs::create_dir_all(&second).unwrap();
        std::fs::write(second.join(library_file_name("acme")), b"").unwrap();
        let search = PluginSearch::new()
            .with_dir(&first, SearchOrigin::CommandLine)
            .with_dir(&second, SearchOrigin::RigFile);
        assert_eq!(
            search.find("acme"),
            Some(second.join(library_file_name("acme")))
        );
        assert_eq!(search.find("other"), None);
        assert!(search.describe().contains("(--plugin-dir)"));
        std::fs::remove_dir_all(root).unwrap();
    }

    #[test]
    fn a_rig_names_plugin_dirs_only_under_a_trusted_root() {
        let root = std::env::temp_dir().join(format!("tendon-trust-{}", std::process::id()));
        let (trusted, elsewhere) = (root.join("trusted"), root.join("elsewhere"));
        std::fs::create_dir_all(trusted.join("plugins")).unwrap();
        std::fs::create_dir_all(&elsewhere).unwrap();
        let roots = vec![trusted.clone()];
        assert!(under_any(&trusted.join("plugins"), &roots));
        assert!(!under_any(&elsewhere, &roots));
        // `..` does not climb out of a root.
        assert!(!under_any(&trusted.join("plugins/../../elsewhere"), &roots));
        std::fs::remove_dir_all(root).unwrap();
    }
}

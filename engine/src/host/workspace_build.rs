//! Building the workspace's own plugins before loading them, so that one command — `cargo run
//! -- run TREE`, or `cargo test` — produces every plugin the rig loads.
//!
//! Why: cargo builds only the package whose binary it runs; a `cdylib` of another package
//! (the example plugin, the simulated world) is never built by `cargo run`, and a stale one
//! from an earlier build would be loaded silently. A build script cannot fix this (a nested
//! cargo inside a build would wait for the build lock its parent holds), but at run time the
//! lock is free. So when tendon runs under cargo from its source tree, the host asks cargo to
//! build the rig's plugins that are workspace packages, in the same profile and target
//! directory, and then loads them from there. cargo's no-op build takes a fraction of a second.
//!
//! It is active only when all of these hold: the `CARGO` environment variable is set (cargo
//! sets it for the programs it runs), the workspace tendon was compiled from still exists, and
//! the executable sits in a cargo target directory. An installed `tendon` never builds
//! anything; point it at plugins with `--plugin-dir` or `TENDON_PLUGIN_PATH`.

use std::{
    path::{Path, PathBuf},
    process::Command,
};

/// How to build workspace plugins: with which cargo, workspace, target directory and profile.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorkspaceBuild {
    pub cargo: PathBuf,
    /// The workspace's `Cargo.toml`.
    pub manifest: PathBuf,
    pub target_dir: PathBuf,
    /// Cargo profile name (`dev`, `release`, ...).
    pub profile: String,
    /// Where the profile's artifacts land (`<target_dir>/debug` for `dev`).
    output_dir: PathBuf,
}

/// A workspace build that failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("could not build plugin packages {packages:?} with `{command}`: {message}")]
pub struct BuildError {
    pub packages: Vec<String>,
    pub command: String,
    pub message: String,
}

impl WorkspaceBuild {
    /// The workspace build for the running executable, if it runs under cargo from the source
    /// tree (see the module docs).
    pub fn detect() -> Option<WorkspaceBuild> {
        let cargo = PathBuf::from(std::env::var_os("CARGO")?);
        let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../Cargo.toml");
        let manifest_text = std::fs::read_to_string(&manifest).ok()?;
        if !manifest_text.contains("[workspace]") {
            return None;
        }
        let exe = std::env::current_exe().ok()?;
        WorkspaceBuild::for_output_dir(cargo, manifest, exe.parent()?)
    }

    /// The build writing into `dir`, a profile directory of a target directory such as
    /// `target/debug`, or its `deps` or `examples` subdirectory (where test and example
    /// executables live).
    pub fn for_output_dir(cargo: PathBuf, manifest: PathBuf, dir: &Path) -> Option<WorkspaceBuild> {
        let mut output_dir = dir.to_path_buf();
        if matches!(
            output_dir.file_name().and_then(|n| n.to_str()),
            Some("deps" | "examples")
        ) {
            output_dir.pop();
        }
        let target_dir = output_dir.parent()?.to_path_buf();
        // Cargo marks every target directory it creates with this file.
        if !target_dir.join("CACHEDIR.TAG").is_file() {
            return None;
        }
        let profile = match output_dir.file_name()?.to_str()? {
            "debug" => "dev".to_string(),
            other => other.to_string(),
        };
        Some(WorkspaceBuild {
            cargo,
            manifest,
            target_dir,
            profile,
            output_dir,
        })
    }

    /// Where built plugins land.
    pub fn output_dir(&self) -> PathBuf {
        self.output_dir.clone()
    }

    /// The names of the workspace's packages that build a `cdylib` — the plugins this
    /// workspace can build.
    pub fn plugin_packages(&self) -> Result<Vec<String>, BuildError> {
        let mut command = Command::new(&self.cargo);
        command
            .arg("metadata")
            .args([
                "--no-deps",
                "--format-version",
                "1",
                "--offline",
                "--manifest-path",
            ])
            .arg(&self.manifest);
        let output = run(&mut command, &[])?;
        let metadata: serde_json::Value =
            serde_json::from_slice(&output).map_err(|e| BuildError {
                packages: Vec::new(),
                command: describe(&command),
                message: format!("unreadable cargo metadata: {e}"),
            })?;
        let packages = metadata["packages"].as_array().cloned().unwrap_or_default();
        Ok(packages
            .iter()
            .filter(|package| {
                package["targets"].as_array().is_some_and(|targets| {
                    targets.iter().any(|target| {
                        target["kind"]
                            .as_array()
                            .is_some_and(|kinds| kinds.iter().any(|k| k == "cdylib"))
                    })
                })
            })
            .filter_map(|package| package["name"].as_str().map(str::to_string))
            .collect())
    }

    /// Builds the libraries of `packages` (and, with `examples`, their examples too).
    pub fn build(&self, packages: &[&str], examples: bool) -> Result<(), BuildError> {
        if packages.is_empty() {
            return Ok(());
        }
        let mut command = Command::new(&self.cargo);
        command
            .arg("build")
            .arg("--manifest-path")
            .arg(&self.manifest)
            .arg("--target-dir")
            .arg(&self.target_dir)
            .args(["--profile", &self.profile, "--lib"]);
        if examples {
            command.arg("--examples");
        }
        for package in packages {
            command.args(["-p", package]);
        }
        tracing::info!(command = %describe(&command), "building workspace plugins");
        run(&mut command, packages).map(|_| ())
    }

    /// Builds those of `plugins` that are packages of this workspace; others are left to the
    /// plugin search.
    pub fn build_plugins(&self, plugins: &[&str]) -> Result<(), BuildError> {
        let buildable = self.plugin_packages()?;
        let wanted: Vec<&str> = plugins
            .iter()
            .copied()
            .filter(|plugin| buildable.iter().any(|package| package == plugin))
            .collect();
        self.build(&wanted, false)
    }
}

fn describe(command: &Command) -> String {
    std::iter::once(command.get_program())
        .chain(command.get_args())
        .map(|part| part.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Runs `command`, returning its stdout, or its stderr's last lines as the error.
fn run(command: &mut Command, packages: &[&str]) -> Result<Vec<u8>, BuildError> {
    let described = describe(command);
    let error = |message: String| BuildError {
        packages: packages.iter().map(|p| p.to_string()).collect(),
        command: described.clone(),
        message,
    };
    let output = command.output().map_err(|e| error(e.to_string()))?;
    if output.status.success() {
        return Ok(output.stdout);
    }
    let stderr = String::from_utf8_lossy(&output.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    let tail = lines[lines.len().saturating_sub(20)..].join("\n");
    Err(error(format!("{}\n{tail}", output.status)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_directories_map_to_profiles() {
        let root = std::env::temp_dir().join(format!("tendon-wsb-{}", std::process::id()));
        std::fs::create_dir_all(root.join("target/debug/deps")).unwrap();
        std::fs::write(root.join("target/CACHEDIR.TAG"), b"").unwrap();
        let build = WorkspaceBuild::for_output_dir(
            "cargo".into(),
            "Cargo.toml".into(),
            &root.join("target/debug/deps"),
        )
        .unwrap();
        assert_eq!(build.profile, "dev");
        assert_eq!(build.output_dir(), root.join("target/debug"));
        assert_eq!(build.target_dir, root.join("target"));
        assert!(
            WorkspaceBuild::for_output_dir("cargo".into(), "Cargo.toml".into(), &root).is_none()
        );
        std::fs::remove_dir_all(root).unwrap();
    }
}

//! `tendon check`: validate tree files against their rigs.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tendon::file::{self, DeviceCatalog};
use tendon::host::Rig;
use tendon::tree::Registry;

/// Loads a rig file, reporting its errors with their location.
pub(crate) fn load_rig(path: &Path) -> Result<Rig, String> {
    Rig::load(path).map_err(|e| format!("error: {e}"))
}

pub(crate) fn check(
    registry: &Registry,
    trees: &[PathBuf],
    rig_override: Option<&Path>,
) -> ExitCode {
    let override_rig = match rig_override.map(load_rig).transpose() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    };
    let mut failed = false;
    for path in trees {
        // Without --rig, each file is checked against the rig it names.
        let (doc, _) = file::read(path, registry);
        let own_rig = match (&override_rig, &doc.rig) {
            (None, Some((rig, _))) => match load_rig(rig) {
                Ok(r) => Some(r),
                Err(e) => {
                    eprintln!("{e}");
                    failed = true;
                    continue;
                }
            },
            _ => None,
        };
        let rig = override_rig
            .as_ref()
            .or(own_rig.as_ref())
            .map(|r| r as &dyn DeviceCatalog);
        match file::check(path, registry, rig) {
            Ok(_) => println!("ok: {}", path.display()),
            Err(e) => {
                eprint!("{}", e.render());
                failed = true;
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

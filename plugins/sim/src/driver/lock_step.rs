//! [`LockStep`]: the plugin's [`Simulation`] — `sim/reset`, `sim/step` and `sim/truth` over
//! the one world the open devices share.

use std::{sync::Arc, time::Duration};

use tendon_plugin_api::Simulation;

use super::{SESSIONS, SharedWorld};
use crate::world::World;

/// Lock-step control of the world the plugin's open devices share. A host opens one rig's
/// devices, and a rig's simulated devices name one world file and seed, so there is one such
/// world; with none or several open, every call says so.
pub struct LockStep;

/// The one session with open devices.
fn current() -> Result<SharedWorld, String> {
    let table = SESSIONS
        .lock()
        .map_err(|_| "the sim session table is poisoned".to_string())?;
    let open: Vec<(&str, u64, &SharedWorld)> = table
        .iter()
        .filter(|(_, _, w)| w.lock().map(|s| !s.devices.is_empty()).unwrap_or(true))
        .map(|(f, s, w)| (f.as_str(), *s, w))
        .collect();
    match open.as_slice() {
        [(_, _, world)] => Ok(Arc::clone(world)),
        [] => Err("no simulated device is open: start a rig of sim devices first".to_string()),
        several => Err(format!(
            "{} simulated worlds are open ({}); lock-step control steps one: give every \
             simulated device of the rig the same `world` and `seed`",
            several.len(),
            several
                .iter()
                .map(|(f, s, _)| format!("{f} with seed {s}"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

fn locked<T>(body: impl FnOnce(&mut super::Session) -> Result<T, String>) -> Result<T, String> {
    let world = current()?;
    let mut session = world
        .lock()
        .map_err(|_| "the simulated world is poisoned (a panic while stepping)".to_string())?;
    body(&mut session)
}

impl Simulation for LockStep {
    fn reset(world: Option<&str>, seed: u64) -> Result<u64, String> {
        locked(|session| {
            let fresh = match world {
                Some(text) => World::from_str(text, "the world text given to sim/reset", seed),
                None => World::load(std::path::Path::new(&session.file), seed),
            }
            .map_err(|e| e.to_string())?;
            session.replace(fresh)?;
            Ok(session.steps())
        })
    }

    fn step(dt: Duration) -> Result<u64, String> {
        locked(|session| {
            session.step(dt.as_secs_f64()).map_err(|e| e.to_string())?;
            Ok(session.steps())
        })
    }

    fn truth() -> Result<String, String> {
        // The verdicts (the lift-and-shake) take a while: judged on a copy, so the devices'
        // reads never wait for them (a busy simulator must not look like a hung driver).
        let world = locked(|session| Ok(World::clone(session)))?;
        serde_json::to_string(&world.truth())
            .map_err(|e| format!("the ground truth is not JSON-encodable: {e}"))
    }
}

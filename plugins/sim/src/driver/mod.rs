//! Driver glue: the simulated devices behind `tendon-plugin-api`'s [`Driver`] trait.
//!
//! Every simulated device of a rig opens the same [`World`] — one per (world file, seed),
//! kept in a process-wide session table — and maps its device messages onto the world's
//! methods. Reading never advances the world: time moves only through [`step`], the
//! function the `sim/step` query calls, so a run stays a pure function of (tree, rig,
//! world, seed). [`truth`] answers `sim/truth`.
//!
//! Devices: [`SimArm`] (`sim-arm`), [`SimHand`] (`sim-hand`: actuator positions, tactile and
//! proximity arrays), [`SimWrench`] (`sim-ft`), [`SimMotion`] (`sim-mouse`). The rig's
//! `config: (world: "trees/worlds/x.ron", seed: 1, device: "hand")` names the world file,
//! the seed and the device's name in that world.

mod arm;
mod hand;
mod sensors;

use std::sync::{Arc, Mutex, MutexGuard};

use serde::Deserialize;
use tendon_plugin_api::DriverError;

pub use arm::SimArm;
pub use hand::SimHand;
pub use sensors::{SimMotion, SimWrench};

use crate::truth::Truth;
use crate::world::World;

/// The rig file's `config: (...)` of every simulated device.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimDeviceConfig {
    /// World file path.
    pub world: String,
    /// Seed of the run.
    pub seed: u64,
    /// The device's name in the world file.
    pub device: String,
}

/// The config schema every simulated driver declares.
pub const CONFIG_SCHEMA: &std::ffi::CStr = c"(world: String, seed: u64, device: String)";

/// A shared world.
pub type SharedWorld = Arc<Mutex<World>>;

type SessionTable = Vec<(String, u64, SharedWorld)>;

static SESSIONS: Mutex<SessionTable> = Mutex::new(Vec::new());

fn sessions() -> Result<MutexGuard<'static, SessionTable>, DriverError> {
    SESSIONS
        .lock()
        .map_err(|_| DriverError::new("the sim session table is poisoned"))
}

/// The world of (file, seed), loaded on first use.
pub fn session(world: &str, seed: u64) -> Result<SharedWorld, DriverError> {
    let mut table = sessions()?;
    if let Some((_, _, w)) = table.iter().find(|(f, s, _)| f == world && *s == seed) {
        return Ok(Arc::clone(w));
    }
    let w = World::load(std::path::Path::new(world), seed)
        .map_err(|e| DriverError::new(e.to_string()))?;
    let shared = Arc::new(Mutex::new(w));
    table.push((world.to_string(), seed, Arc::clone(&shared)));
    Ok(shared)
}

/// Forget the world of (file, seed), so the next `session` starts it afresh.
pub fn end_session(world: &str, seed: u64) -> Result<(), DriverError> {
    sessions()?.retain(|(f, s, _)| !(f == world && *s == seed));
    Ok(())
}

pub(crate) fn lock(world: &SharedWorld) -> Result<MutexGuard<'_, World>, DriverError> {
    world
        .lock()
        .map_err(|_| DriverError::new("the simulated world is poisoned (a panic while stepping)"))
}

/// `sim/step`: advance the world of (file, seed) by `dt` seconds; returns the new time.
pub fn step(world: &str, seed: u64, dt: f64) -> Result<f64, DriverError> {
    let w = session(world, seed)?;
    let mut w = lock(&w)?;
    w.step(dt).map_err(|e| DriverError::new(e.to_string()))?;
    Ok(w.time())
}

/// `sim/truth`: the ground truth of (file, seed) now.
pub fn truth(world: &str, seed: u64) -> Result<Truth, DriverError> {
    let w = session(world, seed)?;
    Ok(lock(&w)?.truth())
}

/// Simulated time in microseconds (the state timestamps).
pub(crate) fn micros(t: f64) -> u64 {
    (t * 1e6).round().max(0.0) as u64
}

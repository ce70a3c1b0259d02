//! Driver glue: the simulated devices behind `tendon-plugin-api`'s [`Driver`] trait, and the
//! lock-step [`Simulation`] the `tendon-sim-plugin` cdylib exports.
//!
//! Every simulated device of a rig opens the same [`World`] — one [`Session`] per (world
//! file, seed), kept in a process-wide session table while any device uses it — and maps its
//! device messages onto the world's methods. Devices: [`SimArm`] (`sim-arm`), [`SimHand`]
//! (`sim-hand`: actuator positions, tactile and proximity arrays), [`SimWrench`] (`sim-ft`),
//! [`SimMotion`] (`sim-mouse`). The rig's `config: (world: "../worlds/x.ron", seed: 1,
//! device: "hand")` names the world file (its schema types it `Path`, so the host resolves it
//! against the rig file), the seed and the device's name in that world.
//!
//! ## The lock-step rule
//!
//! The driver host runs each device on its own I/O thread, so between two steps the reads
//! and writes of different devices interleave in an order no one controls. The glue makes
//! that order irrelevant:
//!
//! - **Time moves only in a step** ([`step`], or [`LockStep::step`] behind `sim/step`).
//! - **Reads see the world as of the last step.** A read never advances the world, and
//!   nothing a device writes between steps is visible to any read before the next step.
//!   (The one read with a side effect, the mouse's "counts since the last read", touches only
//!   its own counter: how many reads share a step's counts depends on the reader's rate, but
//!   no count is lost or doubled.)
//! - **Commands take effect at the next step.** A write is checked at once against the world
//!   as of the last step (a bad command is the write's error) and then waits, one pending
//!   command per device, a newer one superseding it, exactly like a setpoint. At the next step
//!   the pending commands are applied in a fixed order (arms, then hands; by name) and then
//!   the world advances.
//!
//! So a run is a pure function of the world, the seed and the sequence of (commands accepted
//! between steps, step durations).

mod arm;
mod hand;
mod lock_step;
mod sensors;

use std::{
    collections::BTreeMap,
    sync::{Arc, Mutex, MutexGuard},
};

use nalgebra::Isometry3;
use serde::Deserialize;
use tendon_plugin_api::{DeviceState, DriverError, Reading, ReadingCounter};

pub use arm::SimArm;
pub use hand::SimHand;
pub use lock_step::LockStep;
pub use sensors::{SimMotion, SimWrench};

use crate::truth::Truth;
use crate::world::{World, WorldError};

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
pub const CONFIG_SCHEMA: &std::ffi::CStr = c"(world: Path, seed: u64, device: String)";

/// What kind of device of the world a driver instance is; also the order in which pending
/// commands are applied at a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Role {
    Arm,
    Hand,
    Wrench,
    Mouse,
}

/// A command accepted between two steps, applied at the next one.
#[derive(Debug, Clone)]
pub(crate) enum Pending {
    ArmJoints {
        goal: Vec<f64>,
        /// Each joint's (speed, acceleration) cap.
        caps: Vec<(f64, f64)>,
    },
    ArmPose {
        goal: Isometry3<f64>,
        speed: f64,
        accel: f64,
    },
    ArmServo {
        goal: Vec<f64>,
        period: f64,
    },
    ArmSpeed {
        velocities: Vec<f64>,
        accelerations: Vec<f64>,
        duration: f64,
    },
    /// Knots: time, positions, velocities.
    ArmTrajectory(Vec<(f64, Vec<f64>, Vec<f64>)>),
    ArmStop,
    HandMove {
        actuators: Vec<f64>,
        spread: Option<f64>,
        /// Per finger, then the spread: fraction of the drive's speed.
        speed_scales: Vec<f64>,
        /// Per finger: the grip force it may exert [N].
        force_limits: Vec<f64>,
    },
    HandStop,
}

/// One simulated world and the devices using it.
pub struct Session {
    world: World,
    /// The world file the devices named (what `reset` without a text reloads).
    file: String,
    /// Pending commands, one per device, in application order.
    pending: BTreeMap<(Role, String), Pending>,
    /// A pending command that the world refused when it was applied (only possible after a
    /// reset changed the world under it): reported by the device's next read or write.
    faults: BTreeMap<(Role, String), String>,
    /// Arms whose fault reset a write accepted since the last step: applied at the step,
    /// before the commands.
    resets: std::collections::BTreeSet<String>,
    /// Open devices: role, name, how many instances.
    devices: Vec<(Role, String, usize)>,
}

impl std::ops::Deref for Session {
    type Target = World;
    fn deref(&self) -> &World {
        &self.world
    }
}

impl Session {
    /// The world, mutable — for reads with side effects (the mouse) only.
    pub(crate) fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// Why arm `name` is in a protective stop, unless a reset of it waits for the next step.
    pub(crate) fn protective_stop(&self, name: &str) -> Option<String> {
        if self.resets.contains(name) {
            return None;
        }
        let robot = self.world.robots().iter().find(|r| r.name == name)?;
        robot.protective_stop().map(str::to_string)
    }

    /// Queues arm `name`'s fault reset for the next step, if what it carries (as of the last
    /// step) is within its rated payload; otherwise says why not.
    pub(crate) fn defer_reset(&mut self, name: &str) -> Result<(), String> {
        self.world.load_within_rating(name)?;
        self.resets.insert(name.to_string());
        Ok(())
    }

    /// Queues a command for the next step, superseding the device's pending one.
    pub(crate) fn defer(&mut self, role: Role, name: &str, command: Pending) {
        self.pending.insert((role, name.to_string()), command);
    }

    /// The fault a deferred command met, if any (taken: reported once).
    pub(crate) fn take_fault(&mut self, role: Role, name: &str) -> Result<(), DriverError> {
        match self.faults.remove(&(role, name.to_string())) {
            Some(message) => Err(DriverError::new(message)),
            None => Ok(()),
        }
    }

    /// Applies the pending commands in their fixed order, then advances the world by `dt`.
    pub fn step(&mut self, dt: f64) -> Result<(), WorldError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(WorldError::BadStep(dt));
        }
        for arm in std::mem::take(&mut self.resets) {
            // Checked at the write against this same world (it changes only in a step), so
            // this takes; were it refused, the stop would stay and the next read report it.
            let _ = self.world.reset_protective_stop(&arm);
        }
        for ((role, name), command) in std::mem::take(&mut self.pending) {
            if let Err(e) = apply(&mut self.world, &name, command) {
                self.faults
                    .insert((role, name.clone()), format!("{name}: {e}"));
            }
        }
        self.world.step(dt)
    }

    /// Replaces the world (a new trial): pending commands and faults are dropped. Refused,
    /// leaving the old world, when the new one lacks a device that is open.
    pub(crate) fn replace(&mut self, world: World) -> Result<(), String> {
        let missing: Vec<&str> = self
            .devices
            .iter()
            .filter(|(role, name, _)| !has_device(&world, *role, name))
            .map(|(_, name, _)| name.as_str())
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "the new world `{}` has no device named {}, which the rig's devices use",
                world.spec.name,
                missing
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        self.world = world;
        self.pending.clear();
        self.faults.clear();
        self.resets.clear();
        Ok(())
    }
}

fn apply(world: &mut World, name: &str, command: Pending) -> Result<(), WorldError> {
    match command {
        Pending::ArmJoints { goal, caps } => world.command_arm_joints(name, &goal, &caps),
        Pending::ArmPose { goal, speed, accel } => world.command_arm_pose(name, goal, speed, accel),
        Pending::ArmServo { goal, period } => world.command_arm_servo(name, &goal, period),
        Pending::ArmSpeed {
            velocities,
            accelerations,
            duration,
        } => world.command_arm_speed(name, &velocities, &accelerations, duration),
        Pending::ArmTrajectory(knots) => world.command_arm_trajectory(name, &knots),
        Pending::ArmStop => {
            world.arm_mut(name)?.stop();
            Ok(())
        }
        Pending::HandMove {
            actuators,
            spread,
            speed_scales,
            force_limits,
        } => {
            let hand = world.hand_mut(name)?;
            hand.command_actuators(&actuators);
            if let Some(spread) = spread {
                hand.command_spread(spread);
            }
            let n = hand.fingers.len();
            if let Some(&s) = speed_scales.get(n) {
                hand.set_spread_speed_scale(s);
            }
            hand.set_finger_speed_scales(&speed_scales[..n.min(speed_scales.len())]);
            hand.set_force_limits(&force_limits);
            Ok(())
        }
        Pending::HandStop => {
            let hand = world.hand_mut(name)?;
            let here: Vec<f64> = hand.fingers.iter().map(|f| f.actuator).collect();
            hand.command_actuators(&here);
            Ok(())
        }
    }
}

/// Whether `world` has a device called `name` of this role.
pub(crate) fn has_device(world: &World, role: Role, name: &str) -> bool {
    match role {
        Role::Arm => world.arm(name).is_ok(),
        Role::Hand => world.hand(name).is_ok(),
        Role::Wrench => world.ft_reading(name).is_ok(),
        Role::Mouse => world
            .robots()
            .iter()
            .any(|r| r.mouse.as_ref().is_some_and(|(m, _)| m.name == name)),
    }
}

/// A shared session.
pub type SharedWorld = Arc<Mutex<Session>>;

type SessionTable = Vec<(String, u64, SharedWorld)>;

static SESSIONS: Mutex<SessionTable> = Mutex::new(Vec::new());

fn sessions() -> Result<MutexGuard<'static, SessionTable>, DriverError> {
    SESSIONS
        .lock()
        .map_err(|_| DriverError::new("the sim session table is poisoned"))
}

/// The session of (file, seed), loaded on first use.
pub fn session(world: &str, seed: u64) -> Result<SharedWorld, DriverError> {
    let mut table = sessions()?;
    if let Some((_, _, w)) = table.iter().find(|(f, s, _)| f == world && *s == seed) {
        return Ok(Arc::clone(w));
    }
    let w = World::load(std::path::Path::new(world), seed)
        .map_err(|e| DriverError::new(e.to_string()))?;
    let shared = Arc::new(Mutex::new(Session {
        world: w,
        file: world.to_string(),
        pending: BTreeMap::new(),
        faults: BTreeMap::new(),
        resets: Default::default(),
        devices: Vec::new(),
    }));
    table.push((world.to_string(), seed, Arc::clone(&shared)));
    Ok(shared)
}

/// Forget the world of (file, seed), so the next `session` starts it afresh.
pub fn end_session(world: &str, seed: u64) -> Result<(), DriverError> {
    sessions()?.retain(|(f, s, _)| !(f == world && *s == seed));
    Ok(())
}

pub(crate) fn lock(world: &SharedWorld) -> Result<MutexGuard<'_, Session>, DriverError> {
    world
        .lock()
        .map_err(|_| DriverError::new("the simulated world is poisoned (a panic while stepping)"))
}

/// A device instance's hold on its session: registered while it lives, so that the session
/// knows its devices and ends with the last of them.
pub(crate) struct Attachment {
    pub world: SharedWorld,
    pub role: Role,
    pub name: String,
    clock: DeviceClock,
}

/// A simulated device's own clock and sample counter: the world's time, carried on across
/// resets (a reset starts the world at 0, but a device clock never goes back).
#[derive(Default)]
struct DeviceClock {
    counter: ReadingCounter,
    /// Device time at the world's last reset (s).
    base_s: f64,
    /// The world time of the last sample (s).
    last_s: f64,
}

impl DeviceClock {
    fn stamp(&mut self, state: DeviceState, world_time_s: f64) -> Reading {
        if world_time_s < self.last_s {
            self.base_s += self.last_s;
        }
        self.last_s = world_time_s;
        self.counter.next(state, nanos(self.base_s + world_time_s))
    }
}

impl Attachment {
    /// Opens the device `config.device` of this role in the session of `config`.
    pub fn open(config: &SimDeviceConfig, role: Role) -> Result<Attachment, DriverError> {
        let world = session(&config.world, config.seed)?;
        {
            let mut s = lock(&world)?;
            if !has_device(&s.world, role, &config.device) {
                let what = match role {
                    Role::Arm => "arm",
                    Role::Hand => "hand",
                    Role::Wrench => "F/T sensor",
                    Role::Mouse => "mouse sensor",
                };
                return Err(DriverError::new(format!(
                    "no {what} named \"{}\" in world {}",
                    config.device, config.world
                )));
            }
            match s
                .devices
                .iter_mut()
                .find(|(r, n, _)| *r == role && *n == config.device)
            {
                Some((_, _, count)) => *count += 1,
                None => s.devices.push((role, config.device.clone(), 1)),
            }
        }
        Ok(Attachment {
            world,
            role,
            name: config.device.clone(),
            clock: DeviceClock::default(),
        })
    }

    /// One sample of this device: `state`, taken at the world's time `world_time_s`.
    pub fn reading(&mut self, state: DeviceState, world_time_s: f64) -> Reading {
        self.clock.stamp(state, world_time_s)
    }
}

impl Drop for Attachment {
    fn drop(&mut self) {
        // Lock order everywhere: the table, then a session. A session poisoned by a panic
        // while stepping is still unregistered, so that it ends with its last device and the
        // next rig starts afresh.
        let mut table = SESSIONS.lock().unwrap_or_else(|p| p.into_inner());
        let mut s = self.world.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(i) = s
            .devices
            .iter()
            .position(|(r, n, _)| *r == self.role && *n == self.name)
        {
            s.devices[i].2 -= 1;
            if s.devices[i].2 == 0 {
                s.devices.remove(i);
            }
        }
        if s.devices.is_empty() {
            table.retain(|(_, _, w)| !Arc::ptr_eq(w, &self.world));
        }
    }
}

/// `sim/step`: apply the pending commands of (file, seed) and advance its world by `dt`
/// seconds; returns the new time.
pub fn step(world: &str, seed: u64, dt: f64) -> Result<f64, DriverError> {
    let w = session(world, seed)?;
    let mut w = lock(&w)?;
    w.step(dt).map_err(|e| DriverError::new(e.to_string()))?;
    Ok(w.time())
}

/// `sim/truth`: the ground truth of (file, seed) now.
pub fn truth(world: &str, seed: u64) -> Result<Truth, DriverError> {
    let w = session(world, seed)?;
    // Judged on a copy, as `LockStep::truth` does: the devices' reads never wait for it.
    let copy = World::clone(&**lock(&w)?);
    Ok(copy.truth())
}

/// Simulated time in nanoseconds (the samples' device time).
fn nanos(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

//! # tendon-plugin-example
//!
//! A complete tendon driver plugin for a vendor to copy: three simulated devices behind the
//! [`Driver`](tendon_plugin_api::Driver) trait, exported with one
//! [`export_plugin!`](tendon_plugin_api::export_plugin) call.
//!
//! - [`SimGripper`] (`"sim-gripper"`, a hand): a parallel-jaw gripper with one aperture joint
//!   and a force sensor per finger pad, optionally closing on a simulated object.
//! - [`SimArm`] (`"sim-arm"`, an arm): joints that move toward their targets and a tool point
//!   that moves in straight lines — a toy without kinematics, enough to exercise the host.
//! - [`StreamingFt`] (`"streaming-ft"`, a wrench sensor): samples at its own rate (7 kHz, like
//!   a Net F/T's RDT stream), faster than the host reads it, so each read delivers a batch;
//!   optionally lossy, to show how lost samples are counted.
//!
//! The arm and the gripper can share one simulated connection (`connection: (name: ...)`
//! in both configs), as a UR controller's socket serves its arm and the gripper on its tool
//! port: see [`SimConnection`] and [`tendon_plugin_api::shared`].
//!
//! A real driver replaces the simulated motion with its device's wire protocol, keeping the
//! same shape: parse the config, connect in `open`, enable in `start`, exchange frames in
//! `read`/`write` (every sample since the last read, each numbered and dated), halt in `stop`.

mod connection;
mod sim_arm;
mod sim_gripper;
mod streaming_ft;

pub use connection::{ConnectionConfig, SimConnection};
pub use sim_arm::{SimArm, SimArmConfig};
pub use sim_gripper::{SimGripper, SimGripperConfig};
pub use streaming_ft::{StreamingFt, StreamingFtConfig, streamed_wrench};

tendon_plugin_api::export_plugin! {
    name: "tendon-plugin-example",
    drivers: [SimGripper, SimArm, StreamingFt],
}

/// Moves `position` toward `target` by at most `speed * dt`; returns the new position.
fn step_toward(position: f64, target: f64, speed: f64, dt: f64) -> f64 {
    let max_step = speed.abs() * dt;
    position + (target - position).clamp(-max_step, max_step)
}

/// Positions within this distance of their target count as arrived (m or rad).
const ARRIVED: f64 = 1e-9;

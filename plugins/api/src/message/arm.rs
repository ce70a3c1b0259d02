//! Arm state and command, in joint space and in Cartesian space.

use serde::{Deserialize, Serialize};

use super::JointStates;

/// A pose of the tool frame in the arm's base frame: position (m) and unit quaternion
/// `[x, y, z, w]` (the storage order of nalgebra's `Quaternion::coords`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CartesianPose {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

/// What an arm reports each cycle.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ArmState {
    pub joints: JointStates,
    /// The tool frame in the base frame, when the driver knows it.
    pub tool: Option<CartesianPose>,
    /// True while a commanded motion is still in progress.
    pub moving: bool,
}

/// What an arm can be told to do. Every motion names its speed and its acceleration: the
/// host's safety envelope can only hold a command to limits it states, so nothing is left to
/// a controller default (a UR's `movej` would otherwise take 1.4 rad/s²).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ArmCommand {
    /// Move the joints to `positions` at most at `velocities` (rad/s) and `accelerations`
    /// (rad/s²), one entry of each per joint: a synchronised move (UR `movej`), every joint
    /// within its own speed and acceleration.
    Joint {
        positions: Vec<f64>,
        velocities: Vec<f64>,
        accelerations: Vec<f64>,
    },
    /// Move the tool to `pose` in a straight line at `speed_m_s`, ramping at
    /// `acceleration_m_s2` (UR `movel`).
    Cartesian {
        pose: CartesianPose,
        speed_m_s: f64,
        acceleration_m_s2: f64,
    },
    /// One setpoint of a stream (UR `servoj`): reach `positions` `period_s` from now, the
    /// controller smoothing the stream over `lookahead_s` with proportional `gain`. The
    /// client sends the next setpoint every `period_s`; a stream that stops leaves the arm at
    /// its last setpoint. The envelope checks the speed and acceleration the stream implies.
    Servo {
        positions: Vec<f64>,
        period_s: f64,
        lookahead_s: f64,
        gain: f64,
    },
    /// Turn the joints at `velocities` (rad/s, signed, one per joint), reaching them at
    /// `accelerations` (rad/s², > 0), for `duration_s`, then ramp down to rest (UR `speedj`).
    /// Each speed command replaces the last; a stream that stops ends at rest `duration_s`
    /// after its last command and the ramp down after it. The envelope checks where the
    /// joints can get to before they stop, and the watchdog waits that long.
    Speed {
        velocities: Vec<f64>,
        accelerations: Vec<f64>,
        duration_s: f64,
    },
    /// Follow `points` from the arm at rest where it is (ROS `FollowJointTrajectory`, a UR's
    /// `movej` blends): through each point's positions at its time, the joints cubic in time
    /// between points (with the point's velocities), at rest at the last point.
    Trajectory { points: Vec<TrajectoryPoint> },
    /// The payload the arm now carries (its tool plus what it holds): mass (kg) and centre of
    /// mass (m) in the tool-flange frame (UR `set_payload`). Moves nothing; the controller's
    /// dynamics and collision detection depend on it, so it is set after a grasp or a release.
    SetPayload {
        mass_kg: f64,
        centre_of_mass_m: [f64; 3],
    },
    /// Stop where you are (always allowed).
    Stop,
}

/// One point of a [`ArmCommand::Trajectory`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryPoint {
    /// The joints at this point (rad).
    pub positions: Vec<f64>,
    /// The joints' velocities through it (rad/s, signed); zeros at the last point.
    pub velocities: Vec<f64>,
    /// When the arm is there, from the start of the trajectory (s), increasing along it.
    pub time_s: f64,
}

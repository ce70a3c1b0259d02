//! The safety envelope: the rig's limits applied to every command before a driver sees it.
//!
//! A command is accepted only if every value in it is finite and within the device's limits:
//! joint positions within their ranges, joint speeds within their maxima (speeds are
//! magnitudes, ≥ 0), an arm's joint accelerations (> 0) within theirs, hand efforts within the
//! grip-force limit (see below), and Cartesian tool targets inside the workspace box at no
//! more than the tool-speed and tool-acceleration limits. Anything the envelope cannot
//! check is refused rather than passed through: a Cartesian command on an arm whose rig gives
//! no workspace box is rejected. `Stop` is always accepted. Two hand commands move the
//! fingers the hand's own way, which no command states: an activation (its stroke through
//! the fingers' range) and a grasp mode (a preshape of the spread or scissor axis, one of the
//! modes the hand describes); the envelope lets them through, and the watchdog watches the
//! motion. A rig whose hand must not make them can leave out `Activate` and `SetMode` from
//! its trees; the host does not yet refuse them per rig (noted in the device-model issue).
//!
//! Once the driver has described its device, the envelope is the rig's limits within the
//! driver's own ([`SafetyEnvelope::within`]): the rig names the driver's joints in the
//! driver's order (a rig naming other joints, or the same in another order, is refused), each
//! range is the overlap of the two, each speed, acceleration and effort the smaller. A rig can narrow what
//! the hardware allows, never widen it.
//!
//! **Grip force.** The rig limits a hand by `max_grip_force_n`: the force (N) any finger may
//! press with at its fingertip. Each joint's effort is in the unit its driver describes
//! ([`EffortUnit`]): a force in N is compared as it is; a torque in N·m of a finger joint is
//! first referred to the fingertip, over the finger's links from that joint outward, so
//! 1.2 N·m on a BH8 finger joint with 0.07 m and 0.05 m links presses 10 N. A torque on a
//! joint of no finger (a spread) grips nothing and is held to its driver's maximum only.
//! Before the driver has described the hand, efforts are taken as newtons at the fingertip.
//!
//! **Arm paths.** With the kinematics the driver describes ([`super::kinematics`]), the
//! envelope checks what a command does between here and its goal, from the arm's latest
//! joints:
//! - a joint command moves the joints along a straight line in joint space (as synchronised
//!   joint moves do); the tool's position along it, sampled every 0.02 rad of the largest
//!   joint change (at most 1000 samples), must stay inside the workspace box from the first
//!   sample inside it on (an arm outside the box may move back in), and end inside;
//! - a Cartesian command moves the tool along a straight line; its joint path is solved
//!   every centimetre and 2° from the current joints (the solution continuous with them),
//!   and must exist, stay within every joint's range, and turn no joint faster than its
//!   limit at the commanded tool speed, nor accelerate any faster than its limit as the tool
//!   ramps at the commanded acceleration and follows the line's curve at speed
//!   ([`arm_path`]); each refusal says the fastest tool speed or acceleration that would
//!   fit. The command carries no rotation speed, so the speed of a pure reorientation (a
//!   line of no length) is the controller's, unchecked;
//! - a speed command and a timed trajectory are checked in time ([`timed_path`]): where
//!   each joint gets before it comes to rest, and a trajectory's cubics at their exact
//!   extremes of position, speed and acceleration, with the tool in the box along both;
//! - a servo setpoint's step from the stream's previous setpoint (or from the arm) must stay
//!   within every joint's speed and acceleration at the stream's period, and its tool path in
//!   the box ([`setpoint_stream`]); this is the one stateful check, made by
//!   [`SafetyEnvelope::admit`].
//!
//! A rig that gives an arm a workspace box needs its driver's kinematics for both; for a
//! driver that describes none, the rig must say `without_kinematics: true`, and the box then
//! holds Cartesian targets only. Only the tool point is checked, not the links.

mod arm_path;
mod grip;
pub mod setpoint_stream;
#[cfg(test)]
mod tests;
mod timed_path;

use std::fmt;

use tendon_plugin_api::{
    ArmCommand, CartesianPose, DeviceCommand, DeviceDescription, EffortUnit, GraspMode,
    HandCommand, JointStates,
};

use super::{
    kinematics::{Chain, pose},
    rig::{Limits, WorkspaceBox},
};
use grip::{JointEffort, lever_of};
pub use setpoint_stream::Admitted;
use setpoint_stream::{ServoStep, Setpoint};

/// Why a command was refused, in the user's terms.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Violation(pub String);

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// One device's limits, ready to check commands.
#[derive(Debug, Clone)]
pub struct SafetyEnvelope {
    limits: Limits,
    /// What each joint's effort is, from the driver's description (empty before it).
    efforts: Vec<JointEffort>,
    /// An arm's kinematics, from the driver's description.
    chain: Option<Chain>,
    /// The servo stream under way: its last setpoint taken for the driver.
    stream: Option<Setpoint>,
    /// The device's I/O period (s): a servo stream faster than it would lose setpoints.
    device_period_s: f64,
    /// Counts the ends of servo streams (see [`Admitted`]).
    stream_epoch: u64,
    /// The grasp modes the driver describes (`None` before it has).
    grasp_modes: Option<Vec<GraspMode>>,
}

/// The driver's tool (flange to TCP) is the rig's `tool_centre_point` within 1 mm and
/// 0.01 rad, or why not.
fn check_tool_centre_point(
    expected: &CartesianPose,
    described: &CartesianPose,
) -> Result<(), String> {
    let (Some(want), Some(got)) = (
        super::kinematics::isometry(expected),
        super::kinematics::isometry(described),
    ) else {
        return Err(format!(
            "the rig's tool_centre_point {expected:?} or the driver's tool {described:?} is not \
             a pose"
        ));
    };
    let offset = (want.translation.vector - got.translation.vector).norm();
    let angle = want.rotation.angle_to(&got.rotation);
    if offset > 1e-3 || angle > 0.01 {
        return Err(format!(
            "the driver's tool centre point {described:?} is {:.1} mm and {angle:.3} rad from the \
             rig's tool_centre_point {expected:?}: set the TCP the lab fitted on the controller \
             (or in the driver's config)",
            offset * 1e3
        ));
    }
    Ok(())
}

/// A payload's centre of mass further than this from the flange (m) is a unit mistake.
const MAX_CENTRE_OF_MASS_M: f64 = 1.0;

fn violation<T>(message: String) -> Result<T, Violation> {
    Err(Violation(message))
}

/// The refusal of a command whose `what` (its path, its step) starts from joints the device
/// has not reported yet.
fn no_reading<T>(what: &str) -> Result<T, Violation> {
    violation(format!(
        "no reading of the arm's joints yet: {what} starts from them"
    ))
}

fn describe_box(b: &WorkspaceBox) -> String {
    format!("(min {:?}, max {:?})", b.min, b.max)
}

impl SafetyEnvelope {
    pub fn new(limits: Limits) -> SafetyEnvelope {
        SafetyEnvelope {
            limits,
            efforts: Vec::new(),
            chain: None,
            stream: None,
            device_period_s: 0.0,
            stream_epoch: 0,
            grasp_modes: None,
        }
    }

    /// The rig's `limits` within what the driver describes (see the module docs), or why the
    /// two cannot be matched.
    pub fn within(
        limits: &Limits,
        description: &DeviceDescription,
    ) -> Result<SafetyEnvelope, String> {
        let rig: Vec<&str> = limits.joints.iter().map(|j| j.name.as_str()).collect();
        let driver: Vec<&str> = description.joints.iter().map(|j| j.name.as_str()).collect();
        if rig != driver {
            return Err(format!(
                "the rig's limits name the joints {rig:?}, the driver describes {driver:?}: \
                 limits are matched by name, in the driver's order"
            ));
        }
        let mut narrowed = limits.clone();
        let mut efforts = Vec::with_capacity(driver.len());
        for (i, (joint, own)) in narrowed
            .joints
            .iter_mut()
            .zip(&description.joints)
            .enumerate()
        {
            let (min, max) = (
                joint.min.max(own.min_position),
                joint.max.min(own.max_position),
            );
            if !(min <= max) {
                return Err(format!(
                    "joint `{}`: the rig's range [{}, {}] and the driver's [{}, {}] do not overlap",
                    joint.name, joint.min, joint.max, own.min_position, own.max_position
                ));
            }
            joint.min = min;
            joint.max = max;
            if own.max_velocity.is_finite() && own.max_velocity > 0.0 {
                joint.max_speed = joint.max_speed.min(own.max_velocity);
            }
            if own.max_acceleration.is_finite() && own.max_acceleration > 0.0 {
                joint.max_acceleration = joint
                    .max_acceleration
                    .map(|rig| rig.min(own.max_acceleration));
            }
            let in_finger = description.fingers.iter().any(|f| f.joints.contains(&i));
            efforts.push(JointEffort {
                unit: own.effort_unit,
                driver_max: (own.max_effort.is_finite() && own.max_effort > 0.0)
                    .then_some(own.max_effort),
                lever_m: lever_of(description, i),
                // A force on a joint of no finger is a jaw's (a parallel gripper described
                // without fingers): it grips.
                grips: in_finger || own.effort_unit == EffortUnit::Newton,
            });
        }
        if let Some(expected) = &limits.tool_centre_point {
            let Some(k) = &description.kinematics else {
                return Err(
                    "the rig names a tool_centre_point, and the driver describes no kinematics \
                     to say which tool it uses"
                        .to_string(),
                );
            };
            check_tool_centre_point(expected, &k.tool)?;
        }
        let chain = match &description.kinematics {
            None => None,
            Some(k) => {
                let chain = Chain::from_description(k)?;
                if chain.dof() != driver.len() {
                    return Err(format!(
                        "its kinematics have {} links for its {} joints",
                        chain.dof(),
                        driver.len()
                    ));
                }
                Some(chain)
            }
        };
        Ok(SafetyEnvelope {
            limits: narrowed,
            efforts,
            chain,
            stream: None,
            device_period_s: 0.0,
            stream_epoch: 0,
            grasp_modes: Some(description.grasp_modes.clone()),
        })
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The tool pose at joints `q` by the driver's kinematics, if it described them.
    pub fn tool_pose(&self, q: &[f64]) -> Option<CartesianPose> {
        let chain = self.chain.as_ref().filter(|c| c.dof() == q.len())?;
        Some(pose(&chain.tool_pose(q)))
    }

    /// Accepts `command` or says which limit it breaks, for a device whose joints are
    /// unknown (see [`SafetyEnvelope::check_from`]).
    pub fn check(&self, command: &DeviceCommand) -> Result<(), Violation> {
        self.check_from(command, None)
    }

    /// Accepts `command` or says which limit it breaks; `joints` are the device's latest
    /// joint positions, where an arm's path starts, the arm taken to be at rest there. A servo
    /// setpoint is checked as a stream's first.
    pub fn check_from(
        &self,
        command: &DeviceCommand,
        joints: Option<&[f64]>,
    ) -> Result<(), Violation> {
        let at_rest = joints.map(|positions| JointStates {
            positions: positions.to_vec(),
            velocities: vec![0.0; positions.len()],
            efforts: Vec::new(),
        });
        self.check_moving(command, at_rest.as_ref()).map(|_| ())
    }

    /// [`SafetyEnvelope::check_from`] from the device's latest `joints`, moving as they say;
    /// how long the command's own motion lasts (s) if it is accepted (0 but for a speed
    /// command or a trajectory).
    fn check_moving(
        &self,
        command: &DeviceCommand,
        joints: Option<&JointStates>,
    ) -> Result<f64, Violation> {
        if let Some(step) = ServoStep::of(command) {
            return self.check_servo(step, None, joints, 0.0).map(|_| 0.0);
        }
        let positions = joints.map(|j| j.positions.as_slice());
        let checked = match command {
            // A sensor command moves nothing; an activation moves the fingers the hand's own
            // way, which the watchdog watches.
            DeviceCommand::Hand(HandCommand::Stop | HandCommand::Activate)
            | DeviceCommand::Arm(ArmCommand::Stop)
            | DeviceCommand::Sensor(_)
            | DeviceCommand::ResetFault => Ok(()),
            DeviceCommand::Hand(HandCommand::Move(targets)) => self.check_hand(targets),
            DeviceCommand::Hand(HandCommand::SetMode(mode)) => match &self.grasp_modes {
                Some(modes) if !modes.contains(mode) => violation(format!(
                    "grasp mode {mode:?} is not one the hand describes ({modes:?})"
                )),
                _ => Ok(()),
            },
            DeviceCommand::Arm(ArmCommand::Joint {
                positions: goal,
                velocities,
                accelerations,
            }) => {
                self.check_joints(goal, velocities)?;
                if let Some((i, speed)) = velocities.iter().enumerate().find(|(_, v)| **v <= 0.0) {
                    return violation(format!(
                        "joint `{}` speed {speed} must be > 0: an arm's joint move states the \
                         speed each joint may reach",
                        self.limits.joints[i].name
                    ));
                }
                self.check_accelerations(accelerations)?;
                self.check_joint_path(goal, positions)
            }
            DeviceCommand::Arm(ArmCommand::Cartesian {
                pose,
                speed_m_s,
                acceleration_m_s2,
            }) => {
                self.check_cartesian(pose, *speed_m_s, *acceleration_m_s2)?;
                self.check_tool_path(pose, *speed_m_s, *acceleration_m_s2, positions)
            }
            DeviceCommand::Arm(ArmCommand::Speed {
                velocities,
                accelerations,
                duration_s,
            }) => return self.check_speed(velocities, accelerations, *duration_s, joints),
            DeviceCommand::Arm(ArmCommand::Trajectory { points }) => {
                return self.check_trajectory(points, joints);
            }
            DeviceCommand::Arm(ArmCommand::SetPayload {
                mass_kg,
                centre_of_mass_m,
            }) => self.check_payload(*mass_kg, centre_of_mass_m),
            DeviceCommand::Arm(ArmCommand::Servo { .. }) => unreachable!("checked above"),
        };
        checked.map(|()| 0.0)
    }

    /// A payload within the rig's `max_payload_kg`, its centre of mass near the flange.
    fn check_payload(&self, mass_kg: f64, centre: &[f64; 3]) -> Result<(), Violation> {
        let Some(max) = self.limits.max_payload_kg else {
            return violation(
                "the rig gives the arm no max_payload_kg, so a payload cannot be checked"
                    .to_string(),
            );
        };
        if !(mass_kg.is_finite() && mass_kg >= 0.0) || mass_kg > max {
            return violation(format!(
                "payload {mass_kg} kg is outside [0, {max}] kg (the rig's max_payload_kg)"
            ));
        }
        let distance = centre.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(distance <= MAX_CENTRE_OF_MASS_M) {
            return violation(format!(
                "the payload's centre of mass {centre:?} is {distance} m from the flange; more \
                 than {MAX_CENTRE_OF_MASS_M} m is taken for a unit mistake"
            ));
        }
        Ok(())
    }

    /// Sets the device's I/O period (s): it takes one command per cycle, so a servo stream
    /// with a shorter period would have setpoints replaced before they reach the driver.
    pub fn set_device_period(&mut self, period_s: f64) {
        self.device_period_s = period_s;
    }

    /// Accepts `command` or says which limit it breaks, as the device's command path does:
    /// `joints` is the device's latest reading and `now_s` the device's clock (s). A servo
    /// setpoint's step starts from the stream's last setpoint taken for the driver
    /// ([`SafetyEnvelope::taken`]); what is returned goes with the command to the device loop.
    pub fn admit(
        &self,
        command: &DeviceCommand,
        joints: Option<&JointStates>,
        now_s: f64,
    ) -> Result<Admitted, Violation> {
        match ServoStep::of(command) {
            Some(step) => {
                let next = self.check_servo(step, self.stream.as_ref(), joints, now_s)?;
                Ok(Admitted::servo(next, self.stream_epoch))
            }
            None => {
                let runs_for_s = self.check_moving(command, joints)?;
                Ok(Admitted::other(self.stream_epoch, runs_for_s))
            }
        }
    }

    /// The device loop takes an admitted command for its driver at `now_s`: a servo setpoint
    /// becomes where the stream's next step starts; any other command ends the stream. Only
    /// what is taken counts, so a setpoint replaced in the mailbox before the driver saw it
    /// is never a step's start. A setpoint checked against a stream that has ended since
    /// (its step starts where the arm is not) must not be written: `Err` says why.
    pub fn taken(&mut self, admitted: Admitted, now_s: f64) -> Result<(), Violation> {
        if admitted.is_stale_setpoint(self.stream_epoch) {
            self.end_stream();
            return violation(
                "the servo stream ended (a halt, a stop or a refused setpoint) after this \
                 setpoint was checked, so its step started where the arm is not; it was not \
                 sent: start the stream again from the arm"
                    .to_string(),
            );
        }
        self.stream = admitted.into_setpoint(now_s);
        Ok(())
    }

    /// Ends the servo stream under way (the device was halted or stopped, or its driver
    /// refused a setpoint): the next setpoint starts from the arm, and one already checked
    /// against the stream is not sent ([`SafetyEnvelope::taken`]).
    pub fn end_stream(&mut self) {
        self.stream = None;
        self.stream_epoch += 1;
    }

    /// Refuses an arm command whose path needs kinematics the driver did not describe
    /// (unless the rig accepts that); `Ok(None)` when the path goes unchecked.
    fn chain_for(&self, what: &str) -> Result<Option<&Chain>, Violation> {
        match &self.chain {
            Some(chain) => Ok(Some(chain)),
            None if self.limits.without_kinematics => Ok(None),
            None => Err(Violation(format!(
                "the driver describes no kinematics, so the {what} of this command cannot be \
                 checked; a rig that accepts that says `without_kinematics: true` in the arm's \
                 limits"
            ))),
        }
    }

    fn check_lengths(&self, what: &str, len: usize) -> Result<(), Violation> {
        let joints = self.limits.joints.len();
        if len != joints {
            return violation(format!(
                "the command has {len} joint {what}, the device has {joints} joints"
            ));
        }
        Ok(())
    }

    fn check_positions(&self, positions: &[f64]) -> Result<(), Violation> {
        self.check_lengths("positions", positions.len())?;
        for (joint, &position) in self.limits.joints.iter().zip(positions) {
            if !position.is_finite() || position < joint.min || position > joint.max {
                return violation(format!(
                    "joint `{}` position {position} is outside its range [{}, {}]",
                    joint.name, joint.min, joint.max
                ));
            }
        }
        Ok(())
    }

    fn check_joints(&self, positions: &[f64], velocities: &[f64]) -> Result<(), Violation> {
        self.check_positions(positions)?;
        self.check_lengths("velocities", velocities.len())?;
        for (joint, &speed) in self.limits.joints.iter().zip(velocities) {
            if !(speed.is_finite() && speed >= 0.0) {
                return violation(format!(
                    "joint `{}` speed {speed} must be a finite speed ≥ 0",
                    joint.name
                ));
            }
            if speed > joint.max_speed {
                return violation(format!(
                    "joint `{}` speed {speed} exceeds its limit {}",
                    joint.name, joint.max_speed
                ));
            }
        }
        Ok(())
    }

    /// Joint `joint`'s acceleration limit (rad/s² or m/s²): arm commands carry accelerations,
    /// so an arm's rig limits have one for every joint.
    fn max_acceleration(&self, joint: usize) -> Result<f64, Violation> {
        let limit = &self.limits.joints[joint];
        limit.max_acceleration.ok_or_else(|| {
            Violation(format!(
                "joint `{}` has no max_acceleration in the rig's limits, so the acceleration of \
                 this command cannot be checked",
                limit.name
            ))
        })
    }

    fn check_accelerations(&self, accelerations: &[f64]) -> Result<(), Violation> {
        self.check_lengths("accelerations", accelerations.len())?;
        for (i, &acceleration) in accelerations.iter().enumerate() {
            let joint = &self.limits.joints[i].name;
            if !(acceleration.is_finite() && acceleration > 0.0) {
                return violation(format!(
                    "joint `{joint}` acceleration {acceleration} must be finite and > 0"
                ));
            }
            let limit = self.max_acceleration(i)?;
            if acceleration > limit {
                return violation(format!(
                    "joint `{joint}` acceleration {acceleration} exceeds its limit {limit}"
                ));
            }
        }
        Ok(())
    }

    fn check_cartesian(
        &self,
        pose: &CartesianPose,
        speed: f64,
        acceleration: f64,
    ) -> Result<(), Violation> {
        let (position, orientation) = (pose.position, pose.orientation);
        let (Some(workspace), Some(max_speed), Some(max_acceleration)) = (
            self.limits.workspace,
            self.limits.max_tool_speed_m_s,
            self.limits.max_tool_acceleration_m_s2,
        ) else {
            return violation(
                "Cartesian commands need a workspace box, max_tool_speed_m_s and \
                 max_tool_acceleration_m_s2 in the rig's limits"
                    .to_string(),
            );
        };
        if !position.iter().all(|x| x.is_finite()) || !workspace.contains(position) {
            return violation(format!(
                "tool target {position:?} is outside the workspace box (min {:?}, max {:?})",
                workspace.min, workspace.max
            ));
        }
        let norm = orientation.iter().map(|q| q * q).sum::<f64>().sqrt();
        if norm.is_nan() || (norm - 1.0).abs() >= 1e-6 {
            return violation(format!(
                "tool orientation {orientation:?} is not a unit quaternion (norm {norm})"
            ));
        }
        if !(speed.is_finite() && speed > 0.0) {
            return violation(format!("tool speed {speed} must be a finite speed > 0"));
        }
        if speed > max_speed {
            return violation(format!(
                "tool speed {speed} m/s exceeds the limit {max_speed} m/s"
            ));
        }
        if !(acceleration.is_finite() && acceleration > 0.0) {
            return violation(format!(
                "tool acceleration {acceleration} must be finite and > 0"
            ));
        }
        if acceleration > max_acceleration {
            return violation(format!(
                "tool acceleration {acceleration} m/s² exceeds the limit {max_acceleration} m/s²"
            ));
        }
        Ok(())
    }
}

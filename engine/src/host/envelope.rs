//! The safety envelope: the rig's limits applied to every command before a driver sees it.
//!
//! A command is accepted only if every value in it is finite and within the device's limits:
//! joint positions within their ranges, joint speeds within their maxima (speeds are
//! magnitudes, ≥ 0), hand efforts within the grip-force limit (see below), and Cartesian tool targets
//! inside the workspace box at no more than the tool-speed limit. Anything the envelope cannot
//! check is refused rather than passed through: a Cartesian command on an arm whose rig gives
//! no workspace box is rejected. `Stop` is always accepted.
//!
//! Once the driver has described its device, the envelope is the rig's limits within the
//! driver's own ([`SafetyEnvelope::within`]): the rig names the driver's joints in the
//! driver's order (a rig naming other joints, or the same in another order, is refused), each
//! range is the overlap of the two, each speed and effort the smaller. A rig can narrow what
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
//!   limit at the commanded tool speed (the cruise, ramps left out); the refusal says the
//!   fastest tool speed that would fit. The command carries no rotation speed, so the
//!   speed of a pure reorientation (a line of no length) is the controller's, unchecked.
//! A rig that gives an arm a workspace box needs its driver's kinematics for both; for a
//! driver that describes none, the rig must say `without_kinematics: true`, and the box then
//! holds Cartesian targets only. Only the tool point is checked, not the links.

use std::fmt;

use tendon_plugin_api::{
    ArmCommand, CartesianPose, DeviceCommand, DeviceDescription, EffortUnit, HandCommand,
    JointTargets,
};

use super::{
    kinematics::{Chain, isometry, pose},
    rig::{Limits, WorkspaceBox},
};

/// Joint-path samples are this far apart in the largest joint's change (rad).
const JOINT_PATH_STEP_RAD: f64 = 0.02;
/// Cartesian-path samples are this far apart (m, rad).
const TOOL_PATH_STEP_M: f64 = 0.01;
const TOOL_PATH_STEP_RAD: f64 = 0.035;
/// No path is cut into more samples than this.
const MAX_PATH_SAMPLES: usize = 1000;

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
}

/// How the envelope reads one joint's effort.
#[derive(Debug, Clone, PartialEq)]
struct JointEffort {
    unit: EffortUnit,
    /// The driver's largest effort, in `unit`, where it gives one.
    driver_max: Option<f64>,
    /// For a torque: the lever (m) from the joint to its finger's tip; `None` for a joint of
    /// no finger. For a force: unused.
    lever_m: Option<f64>,
    /// Whether the joint moves a finger (its effort grips).
    grips: bool,
}

/// The lever from joint `joint` to the tip of each finger it moves: the finger's links from
/// that joint outward (the shortest, over the fingers it drives); `None` if no finger lists it.
fn lever_of(description: &DeviceDescription, joint: usize) -> Option<f64> {
    description
        .fingers
        .iter()
        .filter_map(|finger| {
            let at = finger.joints.iter().position(|&j| j == joint)?;
            Some(finger.link_lengths_m.iter().skip(at).sum::<f64>())
        })
        .min_by(f64::total_cmp)
}

fn violation(message: String) -> Result<(), Violation> {
    Err(Violation(message))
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
    /// joint positions, where an arm's path starts.
    pub fn check_from(
        &self,
        command: &DeviceCommand,
        joints: Option<&[f64]>,
    ) -> Result<(), Violation> {
        match command {
            DeviceCommand::Hand(HandCommand::Stop) | DeviceCommand::Arm(ArmCommand::Stop) => Ok(()),
            DeviceCommand::Hand(HandCommand::Move(targets)) => self.check_hand(targets),
            DeviceCommand::Arm(ArmCommand::Joint {
                positions,
                velocities,
            }) => {
                self.check_joints(positions, velocities)?;
                self.check_joint_path(positions, joints)
            }
            DeviceCommand::Arm(ArmCommand::Cartesian { pose, speed_m_s }) => {
                self.check_cartesian(pose.position, pose.orientation, *speed_m_s)?;
                self.check_tool_path(pose, *speed_m_s, joints)
            }
        }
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

    /// A joint command's tool path within the workspace box (see the module docs).
    fn check_joint_path(&self, goal: &[f64], joints: Option<&[f64]>) -> Result<(), Violation> {
        let Some(workspace) = self.limits.workspace else {
            return Ok(());
        };
        let Some(chain) = self.chain_for("tool path")? else {
            return Ok(());
        };
        let Some(start) = joints.filter(|j| j.len() == goal.len()) else {
            return violation(
                "no reading of the arm's joints yet: a joint command's tool path starts from \
                 them"
                    .to_string(),
            );
        };
        let largest = start
            .iter()
            .zip(goal)
            .map(|(a, b)| (b - a).abs())
            .fold(0.0, f64::max);
        let n = ((largest / JOINT_PATH_STEP_RAD).ceil() as usize).clamp(1, MAX_PATH_SAMPLES);
        let mut entered = false;
        for k in 0..=n {
            let s = k as f64 / n as f64;
            let q: Vec<f64> = start
                .iter()
                .zip(goal)
                .map(|(a, b)| a + s * (b - a))
                .collect();
            let p = chain.tool_pose(&q).translation.vector;
            let inside = workspace.contains([p.x, p.y, p.z]);
            entered |= inside;
            if !inside && (entered || k == n) {
                return violation(format!(
                    "the tool would leave the workspace box {}: {:.0}% of the way to the joint \
                     goal it is at [{:.3}, {:.3}, {:.3}]",
                    describe_box(&workspace),
                    s * 100.0,
                    p.x,
                    p.y,
                    p.z
                ));
            }
        }
        Ok(())
    }

    /// A Cartesian command's joint path: reachable, within range, within speed (see the
    /// module docs).
    fn check_tool_path(
        &self,
        pose: &CartesianPose,
        speed: f64,
        joints: Option<&[f64]>,
    ) -> Result<(), Violation> {
        let Some(chain) = self.chain_for("joint path")? else {
            return Ok(());
        };
        let Some(q0) = joints.filter(|j| j.len() == chain.dof()) else {
            return violation(
                "no reading of the arm's joints yet: a Cartesian command's joint path starts \
                 from them"
                    .to_string(),
            );
        };
        let Some(goal) = isometry(pose) else {
            return violation(format!("tool target {pose:?} is not a pose"));
        };
        let start = chain.tool_pose(q0);
        let length = (goal.translation.vector - start.translation.vector).norm();
        let angle = start.rotation.angle_to(&goal.rotation);
        let n = ((length / TOOL_PATH_STEP_M).ceil() as usize)
            .max((angle / TOOL_PATH_STEP_RAD).ceil() as usize)
            .clamp(1, MAX_PATH_SAMPLES);
        let segment_time = length / n as f64 / speed;
        let mut q = q0.to_vec();
        // The joint turning fastest relative to its limit: (ratio, joint, rate, fraction).
        let mut worst: Option<(f64, usize, f64, f64)> = None;
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let at = nalgebra::Isometry3::from_parts(
                start
                    .translation
                    .vector
                    .lerp(&goal.translation.vector, s)
                    .into(),
                start.rotation.slerp(&goal.rotation, s),
            );
            let Some(next) = chain.solve(&at, &q) else {
                return violation(format!(
                    "the tool target is out of the arm's reach along a straight line from where \
                     it is: no joint solution {:.0}% of the way",
                    s * 100.0
                ));
            };
            for (joint, &value) in self.limits.joints.iter().zip(&next) {
                if value < joint.min || value > joint.max {
                    return violation(format!(
                        "along the straight line joint `{}` would reach {value:.3} ({:.0}% of \
                         the way), outside its range [{}, {}]",
                        joint.name,
                        s * 100.0,
                        joint.min,
                        joint.max
                    ));
                }
            }
            if segment_time.is_finite() && segment_time > 0.0 {
                for (i, joint) in self.limits.joints.iter().enumerate() {
                    let rate = (next[i] - q[i]).abs() / segment_time;
                    let ratio = rate / joint.max_speed;
                    if worst.is_none_or(|(r, ..)| ratio > r) {
                        worst = Some((ratio, i, rate, s));
                    }
                }
            }
            q = next;
        }
        if let Some((ratio, i, rate, s)) = worst
            && ratio > 1.0
        {
            let joint = &self.limits.joints[i];
            return violation(format!(
                "at {speed} m/s the straight line turns joint `{}` at {rate:.2} rad/s ({:.0}% of \
                 the way), over its {} rad/s limit: at most {:.3} m/s here",
                joint.name,
                s * 100.0,
                joint.max_speed,
                speed / ratio
            ));
        }
        Ok(())
    }

    fn check_hand(&self, targets: &JointTargets) -> Result<(), Violation> {
        self.check_joints(&targets.positions, &targets.velocities)?;
        self.check_lengths("efforts", targets.efforts.len())?;
        let Some(max_force) = self.limits.max_grip_force_n else {
            return violation("the rig gives this hand no max_grip_force_n".to_string());
        };
        const UNDESCRIBED: JointEffort = JointEffort {
            unit: EffortUnit::Newton,
            driver_max: None,
            lever_m: None,
            grips: true,
        };
        for (i, (joint, &effort)) in self.limits.joints.iter().zip(&targets.efforts).enumerate() {
            let how = self.efforts.get(i).unwrap_or(&UNDESCRIBED);
            let unit = how.unit.symbol();
            if !(effort.is_finite() && effort >= 0.0) {
                return violation(format!(
                    "joint `{}` effort {effort} must be finite and ≥ 0 ({unit})",
                    joint.name
                ));
            }
            if let Some(own) = how.driver_max
                && effort > own
            {
                return violation(format!(
                    "joint `{}` effort {effort} {unit} exceeds the {own} {unit} its driver allows",
                    joint.name
                ));
            }
            if !how.grips || effort == 0.0 {
                continue;
            }
            let at_tip = match (how.unit, how.lever_m) {
                (EffortUnit::Newton, _) => effort,
                (EffortUnit::NewtonMetre, Some(lever)) if lever > 0.0 => effort / lever,
                (EffortUnit::NewtonMetre, _) => {
                    return violation(format!(
                        "joint `{}` effort {effort} N·m cannot be referred to a fingertip: its \
                         driver gives no finger links beyond the joint",
                        joint.name
                    ));
                }
            };
            if at_tip > max_force {
                return violation(match how.unit {
                    EffortUnit::Newton => format!(
                        "joint `{}` grip force {effort} N exceeds the limit {max_force} N",
                        joint.name
                    ),
                    EffortUnit::NewtonMetre => format!(
                        "joint `{}` effort {effort} N·m presses {at_tip:.1} N at the fingertip \
                         ({:.3} m of finger beyond it), more than the limit {max_force} N",
                        joint.name,
                        how.lever_m.unwrap_or(0.0)
                    ),
                });
            }
        }
        Ok(())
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

    fn check_joints(&self, positions: &[f64], velocities: &[f64]) -> Result<(), Violation> {
        self.check_lengths("positions", positions.len())?;
        self.check_lengths("velocities", velocities.len())?;
        for ((joint, &position), &speed) in self.limits.joints.iter().zip(positions).zip(velocities)
        {
            if !position.is_finite() || position < joint.min || position > joint.max {
                return violation(format!(
                    "joint `{}` position {position} is outside its range [{}, {}]",
                    joint.name, joint.min, joint.max
                ));
            }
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

    fn check_cartesian(
        &self,
        position: [f64; 3],
        orientation: [f64; 4],
        speed: f64,
    ) -> Result<(), Violation> {
        let (Some(workspace), Some(max_speed)) =
            (self.limits.workspace, self.limits.max_tool_speed_m_s)
        else {
            return violation(
                "Cartesian commands need a workspace box and max_tool_speed_m_s in the rig's \
                 limits"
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
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::host::rig::{JointLimit, WorkspaceBox};
    use tendon_plugin_api::CartesianPose;

    fn arm() -> SafetyEnvelope {
        SafetyEnvelope::new(Limits {
            joints: vec![
                JointLimit {
                    name: "shoulder".into(),
                    min: -1.0,
                    max: 1.0,
                    max_speed: 0.5,
                },
                JointLimit {
                    name: "elbow".into(),
                    min: -2.0,
                    max: 2.0,
                    max_speed: 0.5,
                },
            ],
            workspace: Some(WorkspaceBox {
                min: [-0.5, -0.5, 0.0],
                max: [0.5, 0.5, 0.8],
            }),
            max_grip_force_n: None,
            max_tool_speed_m_s: Some(0.25),
            // These tests are about the box and the speeds alone.
            without_kinematics: true,
        })
    }

    fn hand() -> SafetyEnvelope {
        SafetyEnvelope::new(Limits {
            joints: vec![JointLimit {
                name: "aperture".into(),
                min: 0.0,
                max: 0.08,
                max_speed: 0.1,
            }],
            workspace: None,
            max_grip_force_n: Some(40.0),
            max_tool_speed_m_s: None,
            without_kinematics: false,
        })
    }

    fn joint(positions: &[f64], velocities: &[f64]) -> DeviceCommand {
        DeviceCommand::Arm(ArmCommand::Joint {
            positions: positions.to_vec(),
            velocities: velocities.to_vec(),
        })
    }

    fn cartesian(position: [f64; 3], speed_m_s: f64) -> DeviceCommand {
        DeviceCommand::Arm(ArmCommand::Cartesian {
            pose: CartesianPose {
                position,
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
            speed_m_s,
        })
    }

    fn grip(position: f64, speed: f64, force: f64) -> DeviceCommand {
        DeviceCommand::Hand(HandCommand::Move(JointTargets {
            positions: vec![position],
            velocities: vec![speed],
            efforts: vec![force],
        }))
    }

    fn reason(result: Result<(), Violation>) -> String {
        result.unwrap_err().0
    }

    #[test]
    fn accepts_commands_within_every_limit() {
        assert_eq!(arm().check(&joint(&[0.5, -1.5], &[0.5, 0.1])), Ok(()));
        assert_eq!(arm().check(&cartesian([0.1, 0.2, 0.3], 0.2)), Ok(()));
        assert_eq!(hand().check(&grip(0.02, 0.05, 40.0)), Ok(()));
        assert_eq!(
            hand().check(&DeviceCommand::Hand(HandCommand::Stop)),
            Ok(())
        );
    }

    #[test]
    fn rejects_joint_positions_outside_their_range() {
        assert_eq!(
            reason(arm().check(&joint(&[1.2, 0.0], &[0.1, 0.1]))),
            "joint `shoulder` position 1.2 is outside its range [-1, 1]"
        );
        assert!(reason(arm().check(&joint(&[f64::NAN, 0.0], &[0.1, 0.1]))).contains("outside"));
    }

    #[test]
    fn rejects_joint_speeds_above_their_limit_and_negative_speeds() {
        assert_eq!(
            reason(arm().check(&joint(&[0.0, 0.0], &[0.1, 0.7]))),
            "joint `elbow` speed 0.7 exceeds its limit 0.5"
        );
        assert!(reason(arm().check(&joint(&[0.0, 0.0], &[-0.1, 0.1]))).contains("≥ 0"));
    }

    #[test]
    fn rejects_commands_for_the_wrong_number_of_joints() {
        assert_eq!(
            reason(arm().check(&joint(&[0.0], &[0.1]))),
            "the command has 1 joint positions, the device has 2 joints"
        );
    }

    #[test]
    fn rejects_tool_targets_outside_the_workspace_box() {
        assert!(
            reason(arm().check(&cartesian([0.9, 0.0, 0.3], 0.1)))
                .starts_with("tool target [0.9, 0.0, 0.3] is outside the workspace box")
        );
        assert_eq!(
            reason(arm().check(&cartesian([0.0, 0.0, 0.3], 0.3))),
            "tool speed 0.3 m/s exceeds the limit 0.25 m/s"
        );
    }

    #[test]
    fn rejects_cartesian_commands_when_the_rig_gives_no_box() {
        let mut limits = arm().limits().clone();
        limits.workspace = None;
        let err = reason(SafetyEnvelope::new(limits).check(&cartesian([0.0; 3], 0.1)));
        assert!(err.contains("need a workspace box"), "{err}");
    }

    #[test]
    fn rejects_grip_forces_above_the_limit() {
        assert_eq!(
            reason(hand().check(&grip(0.0, 0.05, 55.0))),
            "joint `aperture` grip force 55 N exceeds the limit 40 N"
        );
    }

    fn described(joints: &[(&str, f64, f64, f64, f64)]) -> DeviceDescription {
        DeviceDescription {
            kind: tendon_plugin_api::DeviceKind::Hand,
            model: "test".into(),
            joints: joints
                .iter()
                .map(
                    |&(name, min, max, speed, effort)| tendon_plugin_api::JointDescription {
                        name: name.into(),
                        min_position: min,
                        max_position: max,
                        max_velocity: speed,
                        max_acceleration: 0.0,
                        max_effort: effort,
                        effort_unit: EffortUnit::Newton,
                    },
                )
                .collect(),
            fingers: Vec::new(),
            sensors: Vec::new(),
            rates: tendon_plugin_api::Rates {
                default_hz: 100.0,
                max_hz: 1000.0,
            },
            kinematics: None,
        }
    }

    fn grip_at(position: f64, speed: f64, force: f64) -> DeviceCommand {
        DeviceCommand::Hand(HandCommand::Move(JointTargets {
            positions: vec![position],
            velocities: vec![speed],
            efforts: vec![force],
        }))
    }

    #[test]
    fn within_the_driver_the_rig_narrows_its_limits_and_never_widens_them() {
        let rig = hand().limits().clone();
        // The driver allows less travel at one end, more speed, and 30 N of effort.
        let env = SafetyEnvelope::within(&rig, &described(&[("aperture", 0.01, 0.2, 1.0, 30.0)]))
            .unwrap();
        let j = &env.limits().joints[0];
        assert_eq!((j.min, j.max, j.max_speed), (0.01, 0.08, 0.1));
        assert!(env.check(&grip_at(0.05, 0.1, 30.0)).is_ok());
        assert!(
            reason(env.check(&grip_at(0.005, 0.1, 1.0))).contains("outside its range [0.01, 0.08]")
        );
        assert!(
            reason(env.check(&grip_at(0.05, 0.1, 35.0))).contains("the 30 N its driver allows")
        );
        // Under the rig's 40 N and the driver's limit both, a driver giving no effort (0)
        // leaves the rig's.
        let loose =
            SafetyEnvelope::within(&rig, &described(&[("aperture", 0.0, 0.2, 0.0, 0.0)])).unwrap();
        assert!(loose.check(&grip_at(0.05, 0.1, 40.0)).is_ok());
        assert_eq!(loose.limits().joints[0].max_speed, 0.1);
    }

    #[test]
    fn a_rig_naming_other_joints_or_disjoint_ranges_is_refused() {
        let rig = arm().limits().clone();
        let d = |a: &str, b: &str| described(&[(a, -1.0, 1.0, 1.0, 0.0), (b, -1.0, 1.0, 1.0, 0.0)]);
        assert!(SafetyEnvelope::within(&rig, &d("shoulder", "elbow")).is_ok());
        let swapped = SafetyEnvelope::within(&rig, &d("elbow", "shoulder")).unwrap_err();
        assert!(
            swapped.contains("matched by name, in the driver's order"),
            "{swapped}"
        );
        let renamed = SafetyEnvelope::within(&rig, &d("shoulder", "wrist")).unwrap_err();
        assert!(renamed.contains("\"wrist\""), "{renamed}");
        let apart = described(&[
            ("shoulder", 2.0, 3.0, 1.0, 0.0),
            ("elbow", -1.0, 1.0, 1.0, 0.0),
        ]);
        let disjoint = SafetyEnvelope::within(&rig, &apart).unwrap_err();
        assert!(disjoint.contains("do not overlap"), "{disjoint}");
    }

    /// A BH8-like finger: a revolute drive, torque in N·m, links of 0.07 m and 0.05 m, and a
    /// spread joint that moves no finger.
    fn torque_hand() -> DeviceDescription {
        let mut d = described(&[("f1", 0.0, 2.4, 1.0, 5.0), ("spread", 0.0, 3.1, 1.0, 5.0)]);
        for joint in &mut d.joints {
            joint.effort_unit = EffortUnit::NewtonMetre;
        }
        d.fingers = vec![tendon_plugin_api::FingerGeometry {
            name: "finger_1".into(),
            joints: vec![0],
            link_lengths_m: vec![0.07, 0.05],
        }];
        d
    }

    fn torque_grip(f1: f64, spread: f64) -> DeviceCommand {
        DeviceCommand::Hand(HandCommand::Move(JointTargets {
            positions: vec![1.0, 0.5],
            velocities: vec![0.5, 0.5],
            efforts: vec![f1, spread],
        }))
    }

    #[test]
    fn a_finger_torque_is_limited_by_the_force_it_presses_at_the_fingertip() {
        let mut rig = Limits {
            joints: ["f1", "spread"]
                .map(|name| JointLimit {
                    name: name.into(),
                    min: 0.0,
                    max: 3.0,
                    max_speed: 1.0,
                })
                .to_vec(),
            workspace: None,
            max_grip_force_n: Some(15.0),
            max_tool_speed_m_s: None,
            without_kinematics: false,
        };
        let env = SafetyEnvelope::within(&rig, &torque_hand()).unwrap();
        // 1.2 N·m over 0.12 m of finger is 10 N at the tip: within 15 N, though 1.2 > 15 is
        // not the comparison, and 1.9 N·m (15.8 N) is over it.
        assert_eq!(env.check(&torque_grip(1.2, 0.0)), Ok(()));
        assert_eq!(
            reason(env.check(&torque_grip(1.9, 0.0))),
            "joint `f1` effort 1.9 N·m presses 15.8 N at the fingertip (0.120 m of finger beyond \
             it), more than the limit 15 N"
        );
        // The spread's torque grips nothing: only its driver's 5 N·m holds it.
        assert_eq!(env.check(&torque_grip(1.0, 4.0)), Ok(()));
        assert!(reason(env.check(&torque_grip(1.0, 6.0))).contains("the 5 N·m its driver allows"));
        // A torque on a finger joint with no links beyond it cannot be checked: refused.
        let mut stub = torque_hand();
        stub.fingers[0].link_lengths_m.clear();
        let err = reason(
            SafetyEnvelope::within(&rig, &stub)
                .unwrap()
                .check(&torque_grip(1.0, 0.0)),
        );
        assert!(err.contains("cannot be referred to a fingertip"), "{err}");
        // A zero grip needs no lever.
        rig.max_grip_force_n = Some(1.0);
        let env = SafetyEnvelope::within(&rig, &stub).unwrap();
        assert_eq!(env.check(&torque_grip(0.0, 0.0)), Ok(()));
    }

    /// A UR5 (its nominal DH table) in its own base frame, with a box in front of it.
    fn ur5_envelope() -> SafetyEnvelope {
        let names = [
            "shoulder_pan",
            "shoulder_lift",
            "elbow",
            "wrist_1",
            "wrist_2",
            "wrist_3",
        ];
        let limits = Limits {
            joints: names
                .map(|name| JointLimit {
                    name: name.into(),
                    min: -6.2,
                    max: 6.2,
                    max_speed: 1.0,
                })
                .to_vec(),
            workspace: Some(WorkspaceBox {
                min: [-0.8, -0.8, 0.0],
                max: [0.8, 0.8, 0.6],
            }),
            max_grip_force_n: None,
            max_tool_speed_m_s: Some(1.0),
            without_kinematics: false,
        };
        let mut d = described(&names.map(|n| (n, -6.3, 6.3, 3.0, 0.0)));
        d.kind = tendon_plugin_api::DeviceKind::Arm;
        d.kinematics = Some(crate::host::kinematics::ur5_kinematics());
        let mut env = SafetyEnvelope::within(&limits, &d).unwrap();
        // The box: wide around READY's tool, and 5 cm above it at most.
        let here = env
            .chain
            .as_ref()
            .unwrap()
            .tool_pose(&READY)
            .translation
            .vector;
        env.limits.workspace = Some(WorkspaceBox {
            min: [-0.9, -0.9, here.z - 0.3],
            max: [0.9, 0.9, here.z + 0.05],
        });
        env
    }

    /// A UR5 posture with the tool out in front, palm down.
    const READY: [f64; 6] = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];

    fn joints6(q: [f64; 6]) -> DeviceCommand {
        joint(&q, &[0.5; 6])
    }

    fn tool_pose_at(env: &SafetyEnvelope, q: &[f64]) -> CartesianPose {
        env.tool_pose(q).unwrap()
    }

    #[test]
    fn a_joint_move_whose_tool_path_leaves_the_box_is_refused() {
        let env = ur5_envelope();
        let top = env.limits.workspace.unwrap().max[2];
        // A small move stays inside.
        let mut near = READY;
        near[0] = 0.3;
        assert_eq!(env.check_from(&joints6(near), Some(&READY)), Ok(()));
        // Lifting the shoulder raises the tool through the top of the box.
        let mut up = READY;
        up[1] = -2.2;
        let err = reason(env.check_from(&joints6(up), Some(&READY)));
        assert!(
            err.starts_with("the tool would leave the workspace box"),
            "{err}"
        );
        // The way back in is allowed: from `up`, which is outside, to READY.
        let up_tool = env
            .chain
            .as_ref()
            .unwrap()
            .tool_pose(&up)
            .translation
            .vector;
        assert!(up_tool.z > top, "{up_tool}");
        assert_eq!(env.check_from(&joints6(READY), Some(&up)), Ok(()));
    }

    #[test]
    fn a_cartesian_move_is_refused_when_its_joint_path_breaks_a_limit_and_says_what_would_fit() {
        let env = ur5_envelope();
        let mut q = READY;
        q[0] = 0.6;
        let goal = tool_pose_at(&env, &q);
        let line = |speed_m_s| {
            DeviceCommand::Arm(ArmCommand::Cartesian {
                pose: goal,
                speed_m_s,
            })
        };
        // Slowly, the line from READY to there is fine.
        assert_eq!(env.check_from(&line(0.05), Some(&READY)), Ok(()));
        // Fast, some joint turns faster than its 1 rad/s; the refusal names the fastest tool
        // speed that fits, and that speed is accepted.
        let err = reason(env.check_from(&line(1.0), Some(&READY)));
        assert!(err.contains("over its 1 rad/s limit: at most"), "{err}");
        let fits: f64 = err
            .rsplit("at most ")
            .next()
            .and_then(|t| t.split(' ').next())
            .and_then(|t| t.parse().ok())
            .unwrap_or_else(|| panic!("{err}"));
        assert!(fits < 1.0, "{err}");
        assert_eq!(env.check_from(&line(fits * 0.99), Some(&READY)), Ok(()));
        // Without the arm's joints there is no path to check: refused.
        let err = reason(env.check_from(&line(0.05), None));
        assert!(err.contains("no reading of the arm's joints yet"), "{err}");
        // A target out of reach, though inside the box, has no joint path.
        let low = env.limits.workspace.unwrap().min[2];
        let far = DeviceCommand::Arm(ArmCommand::Cartesian {
            pose: CartesianPose {
                position: [0.89, 0.89, low + 0.01],
                orientation: goal.orientation,
            },
            speed_m_s: 0.05,
        });
        let err = reason(env.check_from(&far, Some(&READY)));
        assert!(err.contains("out of the arm's reach"), "{err}");
    }

    #[test]
    fn a_cartesian_path_that_takes_a_joint_out_of_its_range_is_refused() {
        let mut env = ur5_envelope();
        // Narrow the base joint to ±0.3 rad: the line to a tool pose 0.6 rad round needs more.
        env.limits.joints[0].min = -0.3;
        env.limits.joints[0].max = 0.3;
        let mut q = READY;
        q[0] = 0.6;
        let goal = tool_pose_at(&env, &q);
        let err = reason(env.check_from(
            &DeviceCommand::Arm(ArmCommand::Cartesian {
                pose: goal,
                speed_m_s: 0.05,
            }),
            Some(&READY),
        ));
        assert!(err.contains("joint `shoulder_pan` would reach"), "{err}");
    }

    #[test]
    fn an_arm_with_a_box_but_no_kinematics_takes_no_unchecked_path_unless_the_rig_says_so() {
        let mut limits = arm().limits().clone();
        limits.without_kinematics = false;
        let env = SafetyEnvelope::new(limits.clone());
        let err = reason(env.check(&joint(&[0.1, 0.1], &[0.1, 0.1])));
        assert!(err.contains("describes no kinematics"), "{err}");
        let err = reason(env.check(&cartesian([0.1, 0.2, 0.3], 0.1)));
        assert!(err.contains("without_kinematics: true"), "{err}");
        limits.without_kinematics = true;
        let env = SafetyEnvelope::new(limits);
        assert_eq!(env.check(&joint(&[0.1, 0.1], &[0.1, 0.1])), Ok(()));
        assert_eq!(env.check(&cartesian([0.1, 0.2, 0.3], 0.1)), Ok(()));
    }
}

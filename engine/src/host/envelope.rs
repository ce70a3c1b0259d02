//! The safety envelope: the rig's limits applied to every command before a driver sees it.
//!
//! A command is accepted only if every value in it is finite and within the device's limits:
//! joint positions within their ranges, joint speeds within their maxima (speeds are
//! magnitudes, ≥ 0), hand efforts within the grip-force limit, and Cartesian tool targets
//! inside the workspace box at no more than the tool-speed limit. Anything the envelope cannot
//! check is refused rather than passed through: a Cartesian command on an arm whose rig gives
//! no workspace box is rejected. `Stop` is always accepted.
//!
//! Once the driver has described its device, the envelope is the rig's limits within the
//! driver's own ([`SafetyEnvelope::within`]): the rig names the driver's joints in the
//! driver's order (a rig naming other joints, or the same in another order, is refused), each
//! range is the overlap of the two, each speed and effort the smaller. A rig can narrow what
//! the hardware allows, never widen it.

use std::fmt;

use tendon_plugin_api::{ArmCommand, DeviceCommand, DeviceDescription, HandCommand, JointTargets};

use super::rig::Limits;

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
    /// The driver's largest effort per joint (N, or N·m for a revolute finger), where it
    /// gives one.
    max_efforts: Vec<Option<f64>>,
}

fn violation(message: String) -> Result<(), Violation> {
    Err(Violation(message))
}

impl SafetyEnvelope {
    pub fn new(limits: Limits) -> SafetyEnvelope {
        SafetyEnvelope {
            limits,
            max_efforts: Vec::new(),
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
        let mut max_efforts = Vec::with_capacity(driver.len());
        for (joint, own) in narrowed.joints.iter_mut().zip(&description.joints) {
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
            max_efforts.push(
                (own.max_effort.is_finite() && own.max_effort > 0.0).then_some(own.max_effort),
            );
        }
        Ok(SafetyEnvelope {
            limits: narrowed,
            max_efforts,
        })
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Accepts `command` or says which limit it breaks.
    pub fn check(&self, command: &DeviceCommand) -> Result<(), Violation> {
        match command {
            DeviceCommand::Hand(HandCommand::Stop) | DeviceCommand::Arm(ArmCommand::Stop) => Ok(()),
            DeviceCommand::Hand(HandCommand::Move(targets)) => self.check_hand(targets),
            DeviceCommand::Arm(ArmCommand::Joint {
                positions,
                velocities,
            }) => self.check_joints(positions, velocities),
            DeviceCommand::Arm(ArmCommand::Cartesian { pose, speed_m_s }) => {
                self.check_cartesian(pose.position, pose.orientation, *speed_m_s)
            }
        }
    }

    fn check_hand(&self, targets: &JointTargets) -> Result<(), Violation> {
        self.check_joints(&targets.positions, &targets.velocities)?;
        self.check_lengths("efforts", targets.efforts.len())?;
        let Some(max_force) = self.limits.max_grip_force_n else {
            return violation("the rig gives this hand no max_grip_force_n".to_string());
        };
        for (i, (joint, &effort)) in self.limits.joints.iter().zip(&targets.efforts).enumerate() {
            if !(effort.is_finite() && effort >= 0.0) {
                return violation(format!(
                    "joint `{}` effort {effort} must be a finite force ≥ 0",
                    joint.name
                ));
            }
            if effort > max_force {
                return violation(format!(
                    "joint `{}` grip force {effort} N exceeds the limit {max_force} N",
                    joint.name
                ));
            }
            if let Some(Some(own)) = self.max_efforts.get(i)
                && effort > *own
            {
                return violation(format!(
                    "joint `{}` effort {effort} exceeds the {own} its driver allows",
                    joint.name
                ));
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
        if !(speed.is_finite() && speed >= 0.0) {
            return violation(format!("tool speed {speed} must be a finite speed ≥ 0"));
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
                        max_effort: effort,
                    },
                )
                .collect(),
            fingers: Vec::new(),
            sensors: Vec::new(),
            rates: tendon_plugin_api::Rates {
                default_hz: 100.0,
                max_hz: 1000.0,
            },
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
        assert!(reason(env.check(&grip_at(0.05, 0.1, 35.0))).contains("the 30 its driver allows"));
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
}

//! Grip force: a hand command's efforts held to the rig's `max_grip_force_n` at the
//! fingertip (see the [module docs](super) for the rule).

use tendon_plugin_api::{DeviceDescription, EffortUnit, JointTargets};

use super::{SafetyEnvelope, Violation, violation};

/// How the envelope reads one joint's effort.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct JointEffort {
    pub(super) unit: EffortUnit,
    /// The driver's largest effort, in `unit`, where it gives one.
    pub(super) driver_max: Option<f64>,
    /// For a torque: the lever (m) from the joint to its finger's tip; `None` for a joint of
    /// no finger. For a force: unused.
    pub(super) lever_m: Option<f64>,
    /// Whether the joint moves a finger (its effort grips).
    pub(super) grips: bool,
}

/// The lever from joint `joint` to the tip of each finger it moves: the finger's links from
/// that joint outward (the shortest, over the fingers it drives); `None` if no finger lists it.
pub(super) fn lever_of(description: &DeviceDescription, joint: usize) -> Option<f64> {
    description
        .fingers
        .iter()
        .filter_map(|finger| {
            let at = finger.joints.iter().position(|&j| j == joint)?;
            Some(finger.link_lengths_m.iter().skip(at).sum::<f64>())
        })
        .min_by(f64::total_cmp)
}

impl SafetyEnvelope {
    pub(super) fn check_hand(&self, targets: &JointTargets) -> Result<(), Violation> {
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
}

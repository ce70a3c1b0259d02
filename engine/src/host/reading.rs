//! What a driver's reading must be before anyone uses it: the shape its description promises
//! and finite numbers. A driver that reports otherwise is lying about its device (a wrong
//! joint count, a NaN from a failed conversion), and its device is faulted rather than let a
//! leaf act on the numbers.

use tendon_plugin_api::{DeviceDescription, DeviceState, HandState, JointStates};

/// Why `state` cannot be used for a device `description` describes, if it cannot.
pub fn problem(state: &DeviceState, description: &DeviceDescription) -> Option<String> {
    match state {
        DeviceState::Hand(hand) => {
            joints_problem(&hand.joints, description).or_else(|| hand_problem(hand, description))
        }
        DeviceState::Arm(arm) => joints_problem(&arm.joints, description).or_else(|| {
            let tool = arm.tool?;
            not_finite(
                "tool pose",
                &tool,
                tool.position.iter().chain(&tool.orientation),
            )
        }),
        DeviceState::Wrench(wrench) => {
            not_finite("wrench", wrench, wrench.force.iter().chain(&wrench.torque))
        }
        DeviceState::Motion(_) | DeviceState::Proximity(_) | DeviceState::Tactile(_) => None,
    }
}

fn joints_problem(joints: &JointStates, description: &DeviceDescription) -> Option<String> {
    let n = description.joints.len();
    if joints.positions.len() != n {
        return Some(format!(
            "it reports {} joint positions for the {n} joints it describes",
            joints.positions.len()
        ));
    }
    // Velocities and efforts may be left out (not measured), never half given.
    for (what, values) in [
        ("velocities", &joints.velocities),
        ("efforts", &joints.efforts),
    ] {
        if !values.is_empty() && values.len() != n {
            return Some(format!(
                "it reports {} joint {what} for the {n} joints it describes",
                values.len()
            ));
        }
    }
    let all = [
        ("position", &joints.positions),
        ("velocity", &joints.velocities),
        ("effort", &joints.efforts),
    ];
    for (what, values) in all {
        for (joint, value) in description.joints.iter().zip(values.iter()) {
            if !value.is_finite() {
                return Some(format!(
                    "joint `{}` {what} {value} is not finite",
                    joint.name
                ));
            }
        }
    }
    None
}

/// What a hand's state says that its description rules out: linkage positions for joints it
/// does not measure, a mode it does not have, contact for fingers it does not have.
fn hand_problem(hand: &HandState, description: &DeviceDescription) -> Option<String> {
    let measured = description.measured_linkage();
    if hand.linkage.len() != measured {
        return Some(format!(
            "it reports {} linkage positions for the {measured} linkage joints it measures",
            hand.linkage.len()
        ));
    }
    if let Some(problem) = not_finite("linkage positions", &hand.linkage, hand.linkage.iter()) {
        return Some(problem);
    }
    if let Some(mode) = hand.mode
        && !description.grasp_modes.contains(&mode)
    {
        return Some(format!(
            "it reports grasp mode {mode:?}, not one of its {:?}",
            description.grasp_modes
        ));
    }
    let fingers = description.fingers.len();
    if !hand.contact.is_empty() && hand.contact.len() != fingers {
        return Some(format!(
            "it reports contact for {} fingers of its {fingers}",
            hand.contact.len()
        ));
    }
    if !description.needs_activation && !hand.activated {
        return Some("it reports itself not activated, and it describes no activation".into());
    }
    None
}

/// "its `what` … is not finite" if any of `values` is not.
fn not_finite<'a>(
    what: &str,
    shown: &impl std::fmt::Debug,
    mut values: impl Iterator<Item = &'a f64>,
) -> Option<String> {
    (!values.all(|x| x.is_finite())).then(|| format!("its {what} {shown:?} is not finite"))
}

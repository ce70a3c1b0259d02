//! The BT leaf wrappers that bind ports and devices to the algorithms.

pub mod device_moves;

use tendon::tree::Registry;
use tendon::tree::leaf::Action;
use tendon::tree::ports::PortSpec;
use tendon::tree::registry::{Category, Children, NodeKind};
use tendon::tree::value::Type;

/// Adds the generic device leaves.
pub fn register(r: &mut Registry) {
    r.register(
        NodeKind::new(
            "MoveArmJoints",
            Category::Action,
            Children::None,
            "Moves the arm's joints to `positions` at `speed`, resending the command each tick; succeeds when the arm is at rest after accepting it. Fails with the reason on a rejected command, a lost device or stale data; halting stops the arm.",
            |a| Ok(Box::new(Action::new(device_moves::move_arm_joints(a)?))),
        )
        .port(PortSpec::commanded_device("arm", "arm", "the arm to move"))
        .port(PortSpec::literal("positions", Type::Vector, "joint targets (rad), one per joint"))
        .port(PortSpec::literal("speed", Type::Float, "joint speed (rad/s)").with_range(0.0, f64::INFINITY))
        .port(PortSpec::output("reached", Type::Vector, "joint positions at rest")),
    );
    r.register(
        NodeKind::new(
            "MoveHand",
            Category::Action,
            Children::None,
            "Moves the hand's joints to `positions` at `speed` with at most `force`, resending each tick; succeeds when the hand is at rest (arrived, or stopped on contact) after accepting it. Fails with the reason on a rejected command, a lost device or stale data; halting stops the hand.",
            |a| Ok(Box::new(Action::new(device_moves::move_hand(a)?))),
        )
        .port(PortSpec::commanded_device("hand", "hand", "the hand to move"))
        .port(PortSpec::literal("positions", Type::Vector, "joint targets (m or rad), one per joint"))
        .port(PortSpec::literal("speed", Type::Float, "joint speed").with_range(0.0, f64::INFINITY))
        .port(PortSpec::literal("force", Type::Float, "the largest effort (N)").with_range(0.0, f64::INFINITY))
        .port(PortSpec::output("reached", Type::Vector, "joint positions at rest")),
    );
}

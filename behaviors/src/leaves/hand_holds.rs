//! `HandHolds`: a condition that the hand is holding something now — at least `fingers` of
//! its fingers push against a contact. After a lift it tells a grasp that held from one that
//! slipped or closed on nothing, which `MoveHand` cannot (it succeeds when the hand comes to
//! rest, on contact or not), so a tree fails with that reason instead of "succeeding" with an
//! empty hand.

use std::sync::Arc;

use tendon::transport::{HandClient, TreeTransport};
use tendon::tree::leaf::ConditionCheck;
use tendon::tree::node::Ctx;
use tendon::tree::registry::BuildArgs;

use crate::leaves::device_moves::transport;

/// `HandHolds` (see the module docs).
pub struct HandHolds {
    name: String,
    transport: TreeTransport,
    hand: HandClient,
    fingers: usize,
    finger_joints: usize,
    contact_effort: f64,
}

/// Builds a `HandHolds` leaf.
pub fn hand_holds(a: BuildArgs) -> Result<HandHolds, String> {
    let transport = transport(&a)?;
    let hand: Arc<str> = a.literal("hand")?;
    let fingers: i64 = a.literal("fingers")?;
    let finger_joints: i64 = a.literal("finger_joints")?;
    Ok(HandHolds {
        name: a.name.to_string(),
        hand: transport.hand(&hand).map_err(|e| e.to_string())?,
        transport,
        fingers: fingers.max(1) as usize,
        finger_joints: finger_joints.max(1) as usize,
        contact_effort: a.literal("contact_effort")?,
    })
}

/// How many of `efforts` exceed `contact_effort` (the fingers pushing against something).
pub fn fingers_in_contact(efforts: &[f64], contact_effort: f64) -> usize {
    efforts
        .iter()
        .filter(|e| e.is_finite() && e.abs() > contact_effort)
        .count()
}

impl ConditionCheck for HandHolds {
    fn check(&mut self, _ctx: &mut Ctx) -> bool {
        let reason = match self.hand.state() {
            Ok(s) => {
                let efforts = &s.value.joints.efforts;
                // The finger drives only, not a spread or pre-shape joint after them.
                let fingers = &efforts[..efforts.len().min(self.finger_joints)];
                let n = fingers_in_contact(fingers, self.contact_effort);
                if n >= self.fingers {
                    return true;
                }
                format!(
                    "the hand holds nothing: {n} finger(s) in contact, {} needed (drive \
                     efforts {fingers:.2?} N, contact above {} N): the object slipped, or the \
                     hand closed beside it",
                    self.fingers, self.contact_effort
                )
            }
            Err(e) => e.to_string(),
        };
        self.transport.report_failure(&self.name, &reason);
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingers_in_contact_counts_efforts_above_the_threshold_either_way() {
        assert_eq!(fingers_in_contact(&[0.0, 0.2, 0.4], 0.5), 0);
        assert_eq!(fingers_in_contact(&[9.8, -1.0, 0.4], 0.5), 2);
        assert_eq!(fingers_in_contact(&[f64::NAN, 1.0], 0.5), 1);
    }
}

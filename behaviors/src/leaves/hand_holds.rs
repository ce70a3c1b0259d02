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

/// Whether a hand whose joint efforts are `efforts` (finger drives first, `finger_joints` of
/// them) holds something with at least `fingers` fingers; the reason when not.
pub fn holding(
    efforts: &[f64],
    finger_joints: usize,
    fingers: usize,
    contact_effort: f64,
) -> Result<(), String> {
    if efforts.is_empty() {
        return Err(
            "the hand reports no drive efforts, so whether it holds anything cannot be told"
                .to_string(),
        );
    }
    // The finger drives only, not a spread or pre-shape joint after them.
    let drives = &efforts[..efforts.len().min(finger_joints)];
    let n = fingers_in_contact(drives, contact_effort);
    if n >= fingers {
        return Ok(());
    }
    Err(format!(
        "the hand holds nothing: {n} finger(s) in contact, {fingers} needed (drive efforts \
         {drives:.2?} N, contact above {contact_effort} N): the object slipped, or the hand \
         closed beside it"
    ))
}

impl ConditionCheck for HandHolds {
    fn check(&mut self, _ctx: &mut Ctx) -> bool {
        let verdict = self.hand.state().map_err(|e| e.to_string()).and_then(|s| {
            holding(
                &s.value.joints.efforts,
                self.finger_joints,
                self.fingers,
                self.contact_effort,
            )
        });
        match verdict {
            Ok(()) => true,
            Err(reason) => {
                self.transport.report_failure(&self.name, &reason);
                false
            }
        }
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

    #[test]
    fn holding_counts_the_finger_drives_only_and_names_what_it_cannot_tell() {
        // A BH8: three finger drives, then the spread (whose effort says nothing of a grasp).
        assert!(holding(&[9.8, 9.8, 0.0, 0.0], 3, 2, 0.5).is_ok());
        let reason = holding(&[9.8, 0.0, 0.0, 9.8], 3, 2, 0.5).unwrap_err();
        assert!(
            reason.contains("1 finger(s) in contact, 2 needed"),
            "{reason}"
        );
        let reason = holding(&[], 3, 2, 0.5).unwrap_err();
        assert!(reason.contains("reports no drive efforts"), "{reason}");
    }
}

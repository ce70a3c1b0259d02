//! What a finger whose proximity sensors see nothing does while the close goes on.
//!
//! 000 §V closes a finger that sees nothing at a search speed until it sees the surface.
//! That assumes the object stands roughly centred in the hand. With the object offset, a
//! finger on the far side can sweep its whole range past the object, or curl until the back
//! of its link meets the object's top edge, while its pad never faces the side (a BH8 pad
//! tilts up towards the palm as the finger curls). Both used to end the grasp with the
//! reasons meant for objects that return no light. tendon's rule (an extension of 000):
//! once another finger sees the object,
//! - a blind finger stops curling where its pad looks sideways, parallel to the palm, and
//!   holds there while the hand moves towards its side ([`BlindAction::Hold`]: the leaf
//!   translates the palm along the finger's closing direction, up to a seek distance), so
//!   that the hand centres on the object and the finger comes to see the side it faces;
//! - a blind finger that touches something has met the object the others see: it has
//!   arrived ([`BlindAction::Done`]), not found an invisible object (the leaf holds a touch
//!   for the rest of the close: at contact the flag flickers, and a finger closing on
//!   between flickers pushes the object away);
//! - a blind finger whose seek distance is used up closes on at the search speed, as in
//!   000, until it touches (the object the others see, behind the pad's view) or reaches
//!   the end of its range: both count as [`BlindAction::Done`], and the leaf then checks
//!   that two opposed fingers see or touch the object.
//!
//! Where a holding finger moves the palm ([`seek_pull`]): the way its pad faces (the
//! object lies further that way, its side out of the sensors' range), and along the palm
//! towards each finger beside it, facing the same way, that sees the object. That finger
//! has the object in front of it and this one does not: the object's edge lies between
//! them, and the object off to that side (a box offset along the F1–F2 line, seen by one
//! of the two). Without it, F1 or F2 holding opposite a holding F3 pull the palm both ways
//! and it stays where it is. Not for a finger that saw the surface earlier in the close: that
//! one is not beside the edge, it reads a dim surface around the floor. The seek distance is
//! the hand's: while any blind finger has such a sideways pull, every holding finger holds
//! until the palm has moved that far (a finger opposite, closing on after the plain seek
//! distance, meets the corner of an object still off to the side, and turns it away).
//!
//! With no finger seeing anything, 000's failures stand: a touch means an object that returns
//! no light, or the edge of an object far off its expected pose that no sensor has faced yet,
//! which the optical sensors cannot tell apart (unless a finger saw the surface earlier in the
//! close: then the object is dim, seen only close in or around the detection floor, and the
//! touch is an arrival); a finger closed to the end of its range means nothing within range
//! (unless a finger saw the surface: then it has arrived as far as it can, and the close's
//! check for two opposed fingers on the object decides).

use nalgebra::Vector3;

/// What a blind finger does this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlindAction {
    /// Close at the search speed (000).
    Search,
    /// Stay where it is while the palm moves towards its side.
    Hold,
    /// Nothing more to do: counts as arrived for the close's schedule.
    Done,
    /// Stop the close with this reason.
    Fail(BlindFailure),
}

/// Why a blind finger stops the close.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlindFailure {
    /// It touched something no finger sees: an object that returns no light, or the edge of
    /// one far off its expected pose that no sensor faced yet (the two look the same here).
    TouchedUnseen,
    /// It closed to the end of its range and no finger ever saw a surface.
    RangeExhausted,
}

/// The state of one blind finger and of the close around it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlindFinger {
    /// Its contact sensing says it touches something.
    pub touching: bool,
    /// Another finger sees a surface now.
    pub others_see: bool,
    /// This finger saw a surface earlier in the close.
    pub seen_before: bool,
    /// Another finger saw a surface earlier in the close (it may not see it this cycle: a
    /// dim object read around the detection floor comes and goes).
    pub others_seen_before: bool,
    /// Its actuator position (rad).
    pub actuator: f64,
    /// Where its pad looks sideways, parallel to the palm (rad).
    pub sideways: f64,
    /// The end of its closing range (rad).
    pub range_end: f64,
    /// Whether the palm may still move towards its side.
    pub seek_left: bool,
}

/// Whether a finger has come as far as it will in this close: it touches something, or it is
/// at the end of its closing range. Such a finger no longer moves, nor pulls the palm.
pub fn arrived(touching: bool, actuator: f64, range_end: f64) -> bool {
    touching || actuator >= range_end
}

/// The rule of the module docs.
pub fn blind_action(b: &BlindFinger) -> BlindAction {
    if b.others_see {
        if arrived(b.touching, b.actuator, b.range_end) {
            BlindAction::Done
        } else if b.actuator >= b.sideways && b.seek_left {
            BlindAction::Hold
        } else {
            BlindAction::Search
        }
    } else if b.touching && (b.seen_before || b.others_seen_before) {
        // It or another finger saw the surface earlier and it touches it now: a dim object,
        // not an invisible one.
        BlindAction::Done
    } else if b.touching {
        BlindAction::Fail(BlindFailure::TouchedUnseen)
    } else if b.actuator >= b.range_end {
        if b.seen_before || b.others_seen_before {
            // A surface was seen in this close: the hand is not empty, and the close's check
            // for two opposed fingers on the object decides.
            BlindAction::Done
        } else {
            BlindAction::Fail(BlindFailure::RangeExhausted)
        }
    } else {
        BlindAction::Search
    }
}

/// A finger pad for [`seek_pull`], in a common frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pad {
    /// The pad's centre.
    pub position: Vector3<f64>,
    /// The way the pad faces (unit).
    pub normal: Vector3<f64>,
}

/// Fingers face the same way when their pad normals are within this cosine (60°).
const ALONGSIDE_COS: f64 = 0.5;

/// How a blind finger holding at its sideways posture pulls the palm (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeekPull {
    /// In the palm's plane: its facing direction plus a unit pull towards each seeing
    /// finger that faces the same way. Not normalised: the leaf sums the pulls of all
    /// holding fingers, so opposite fingers' facing pulls cancel and the lateral pulls
    /// remain.
    pub direction: Vector3<f64>,
    /// How far the palm may move sideways for it (m): the farthest such finger's offset
    /// along the palm. The object's edge lies between the two, so the holder is over the
    /// object within that distance; 0 when no finger beside it sees.
    pub lateral_reach: f64,
}

/// The pull of `holder` given the fingers that see the object, all in one frame;
/// `seen_before`: the holder saw the surface earlier in the close (no sideways pull).
pub fn seek_pull(
    palm_normal: &Vector3<f64>,
    holder: &Pad,
    seen_before: bool,
    seeing: impl IntoIterator<Item = Pad>,
) -> SeekPull {
    let in_palm = |v: Vector3<f64>| v - palm_normal * v.dot(palm_normal);
    let facing = in_palm(holder.normal)
        .try_normalize(1e-9)
        .unwrap_or_default();
    let mut pull = SeekPull {
        direction: facing,
        lateral_reach: 0.0,
    };
    for g in seeing {
        if seen_before || g.normal.dot(&holder.normal) <= ALONGSIDE_COS {
            continue;
        }
        let d = in_palm(g.position - holder.position);
        let sideways = d - facing * d.dot(&facing);
        if let Some(unit) = sideways.try_normalize(1e-9) {
            pull.direction += unit;
            pull.lateral_reach = pull.lateral_reach.max(sideways.norm());
        }
    }
    pull
}

/// How far the palm may move for the blind fingers in one close (m): `seek_distance` the way
/// they face, plus the farthest sideways reach of any blind finger's pull. The budget is the
/// hand's, shared by every holding finger (module docs).
pub fn seek_budget<'a>(seek_distance: f64, pulls: impl IntoIterator<Item = &'a SeekPull>) -> f64 {
    seek_distance
        + pulls
            .into_iter()
            .map(|p| p.lateral_reach)
            .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finger() -> BlindFinger {
        BlindFinger {
            touching: false,
            others_see: false,
            seen_before: false,
            others_seen_before: false,
            actuator: 0.2,
            sideways: 0.5,
            range_end: 2.3,
            seek_left: true,
        }
    }

    #[test]
    fn with_nothing_seen_a_blind_finger_searches_and_a_touch_means_no_optical_return() {
        assert_eq!(blind_action(&finger()), BlindAction::Search);
        // Past the sideways posture it goes on searching: nothing tells it where to look.
        let far = BlindFinger {
            actuator: 1.5,
            ..finger()
        };
        assert_eq!(blind_action(&far), BlindAction::Search);
        let touch = BlindFinger {
            touching: true,
            ..finger()
        };
        assert_eq!(
            blind_action(&touch),
            BlindAction::Fail(BlindFailure::TouchedUnseen)
        );
        let end = BlindFinger {
            actuator: 2.3,
            ..finger()
        };
        assert_eq!(
            blind_action(&end),
            BlindAction::Fail(BlindFailure::RangeExhausted)
        );
        // A finger that saw the surface earlier and touches it now met a dim object.
        let dim = BlindFinger {
            touching: true,
            seen_before: true,
            ..touch
        };
        assert_eq!(blind_action(&dim), BlindAction::Done);
        // So did one that touches what another finger saw earlier and has lost this cycle.
        let dim_elsewhere = BlindFinger {
            others_seen_before: true,
            ..touch
        };
        assert_eq!(blind_action(&dim_elsewhere), BlindAction::Done);
        // A finger at the end of its range after it or another finger saw the surface is not
        // proof of an empty hand: it has done what it can.
        let lost = BlindFinger {
            seen_before: true,
            ..end
        };
        assert_eq!(blind_action(&lost), BlindAction::Done);
        let lost_elsewhere = BlindFinger {
            others_seen_before: true,
            ..end
        };
        assert_eq!(blind_action(&lost_elsewhere), BlindAction::Done);
    }

    #[test]
    fn while_another_finger_sees_a_blind_finger_stops_at_the_sideways_posture_and_seeks() {
        let seeing = BlindFinger {
            others_see: true,
            ..finger()
        };
        assert_eq!(blind_action(&seeing), BlindAction::Search);
        let at = BlindFinger {
            actuator: 0.5,
            ..seeing
        };
        assert_eq!(blind_action(&at), BlindAction::Hold);
        // The seek spent: it closes on, blind, until it touches or runs out of range.
        let spent = BlindFinger {
            seek_left: false,
            ..at
        };
        assert_eq!(blind_action(&spent), BlindAction::Search);
        let end = BlindFinger {
            actuator: 2.3,
            ..spent
        };
        assert_eq!(blind_action(&end), BlindAction::Done);
        let touch = BlindFinger {
            touching: true,
            ..seeing
        };
        assert_eq!(blind_action(&touch), BlindAction::Done);
    }

    #[test]
    fn a_holding_finger_pulls_the_way_it_faces_and_towards_a_seeing_finger_beside_it() {
        let z = Vector3::z();
        // BH8 top-down: F1 and F2 on one side facing +x, 5 cm apart, F3 opposite facing −x.
        let f1 = Pad {
            position: Vector3::new(-0.05, 0.025, 0.0),
            normal: Vector3::x(),
        };
        let f2 = Pad {
            position: Vector3::new(-0.05, -0.025, 0.0),
            normal: Vector3::x(),
        };
        let f3 = Pad {
            position: Vector3::new(0.05, 0.0, 0.0),
            normal: -Vector3::x(),
        };
        let close = |a: Vector3<f64>, b: Vector3<f64>| (a - b).norm() < 1e-12;
        // Nothing beside it sees: only its facing pull, flattened into the palm plane.
        let tilted = Pad {
            normal: Vector3::new(1.0, 0.0, 1.0).normalize(),
            ..f2
        };
        let alone = seek_pull(&z, &tilted, false, []);
        assert!(close(alone.direction, Vector3::x()));
        assert_eq!(alone.lateral_reach, 0.0);
        // F1 sees, F2 does not: F2 also pulls towards F1, along the palm, as far as F1 is.
        let pull = seek_pull(&z, &f2, false, [f1]);
        assert!(close(pull.direction, Vector3::new(1.0, 1.0, 0.0)));
        assert!((pull.lateral_reach - 0.05).abs() < 1e-12);
        // Unless F2 saw the surface earlier: it reads a dim surface, it is not off its edge.
        let dim = seek_pull(&z, &f2, true, [f1]);
        assert!(close(dim.direction, Vector3::x()));
        assert_eq!(dim.lateral_reach, 0.0);
        // The opposite finger seeing adds nothing sideways: it is not beside F2.
        let opposite = seek_pull(&z, &f2, false, [f3]);
        assert!(close(opposite.direction, Vector3::x()));
        assert_eq!(opposite.lateral_reach, 0.0);
        // F2 and F3 holding while F1 alone sees: the facing pulls cancel and the palm
        // moves along the F1–F2 line, towards F1.
        let (f2_pull, f3_pull) = (
            seek_pull(&z, &f2, false, [f1]),
            seek_pull(&z, &f3, false, [f1]),
        );
        assert!(close(f2_pull.direction + f3_pull.direction, Vector3::y()));
        // F3 has no sideways reach of its own, but holds for as long as F2's pull reaches: the
        // budget is the hand's.
        assert_eq!(f3_pull.lateral_reach, 0.0);
        assert!((seek_budget(0.01, [&f3_pull]) - 0.01).abs() < 1e-12);
        assert!((seek_budget(0.01, [&f3_pull, &f2_pull]) - 0.06).abs() < 1e-12);
    }
}

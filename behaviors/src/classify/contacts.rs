//! Contacts and what they say of a grasp (002 §5.3.2, §5.3.4): the sensors-in-contact count
//! SC(t), the grasp type and stability score G_S, and the stiffness metric S_M. Cell
//! readings calibrated, in newtons.

use serde::{Deserialize, Serialize};

use super::features::Instants;
use super::kinematics::HandLayout;
use super::record::GraspRecord;

/// SC(t): the number of cells reading more than `contact` (T_C).
pub fn contact_count(cells: &[f64], contact: f64) -> usize {
    cells.iter().filter(|&&f| f > contact).count()
}

/// The first sample of largest SC at or before `until` (002's "Maximum Contacts": the
/// grasp is most stable there, before the object is compressed), and that count.
pub fn most_contacts(record: &GraspRecord, contact: f64, until: usize) -> (usize, usize) {
    let mut best = (0, 0);
    for t in 0..=until.min(record.len().saturating_sub(1)) {
        let sc = contact_count(record.cells(t), contact);
        if sc > best.1 {
            best = (t, sc);
        }
    }
    best
}

/// How the object is held (002 Fig. 14).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GraspType {
    /// No cell in contact.
    None,
    /// Only distal cells in contact.
    Distal,
    /// Only proximal cells in contact.
    Proximal,
    /// Both: the object is caged by the proximal and distal links.
    Caging,
}

impl GraspType {
    /// The type of the contacts in `cells` on `hand`.
    pub fn of(cells: &[f64], hand: &HandLayout, contact: f64) -> Self {
        let (mut proximal, mut distal) = (false, false);
        for (c, &f) in cells.iter().enumerate() {
            if f > contact {
                if hand.is_proximal(c) {
                    proximal = true;
                } else {
                    distal = true;
                }
            }
        }
        match (proximal, distal) {
            (false, false) => Self::None,
            (false, true) => Self::Distal,
            (true, false) => Self::Proximal,
            (true, true) => Self::Caging,
        }
    }

    /// G_T: 1 distal only, 1.2 proximal only (an object slipping from a distal grasp tends
    /// to end in a proximal one), 2 caging; 0 with no contact (002 eq. 4).
    pub fn gain(self) -> f64 {
        match self {
            Self::None => 0.0,
            Self::Distal => 1.0,
            Self::Proximal => 1.2,
            Self::Caging => 2.0,
        }
    }

    /// G_S = G_T · SC.
    pub fn stability(self, contacts: usize) -> f64 {
        self.gain() * contacts as f64
    }
}

/// S_M = |F(t1)|/SC(t1) + |F(t2)|/SC(t2), F(t) the summed force of the cells in contact
/// (002 eq. 5–6): the mean force per contact at the stall and at steady state, which
/// grows with the object's stiffness under the same open-loop squeeze (N). An instant with
/// no contact adds nothing.
pub fn stiffness_metric(record: &GraspRecord, at: Instants, contact: f64) -> f64 {
    [at.t1, at.t2]
        .into_iter()
        .map(|t| {
            let cells = record.cells(t);
            let sc = contact_count(cells, contact);
            let force: f64 = cells.iter().filter(|&&f| f > contact).sum();
            if sc == 0 {
                0.0
            } else {
                force.abs() / sc as f64
            }
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classify::kinematics::small_test_hand as hand;
    use crate::classify::record::RecordLayout;

    #[test]
    fn grasp_types_follow_which_links_touch() {
        let h = hand();
        assert_eq!(GraspType::of(&[0.0; 6], &h, 0.05), GraspType::None);
        assert_eq!(
            GraspType::of(&[0.0, 0.0, 0.3, 0.0, 0.0, 0.2], &h, 0.05),
            GraspType::Distal
        );
        assert_eq!(
            GraspType::of(&[0.3, 0.0, 0.0, 0.0, 0.04, 0.0], &h, 0.05),
            GraspType::Proximal
        );
        assert_eq!(
            GraspType::of(&[0.3, 0.0, 0.0, 0.0, 0.0, 0.2], &h, 0.05),
            GraspType::Caging
        );
        assert_eq!(GraspType::Caging.stability(4), 8.0);
        assert_eq!(GraspType::Proximal.stability(5), 6.0);
    }

    #[test]
    fn most_contacts_is_the_first_maximum_and_stiffness_the_mean_force_per_contact() {
        let mut r = GraspRecord::new(
            0.01,
            RecordLayout {
                actuators: 2,
                cells: 6,
            },
        );
        let rows = [
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.2, 0.0, 0.0, 0.4, 0.0, 0.0],
            [0.2, 0.3, 0.0, 0.4, 0.5, 0.0],
            [0.2, 0.3, 0.0, 0.4, 0.6, 0.0],
            [1.0, 0.03, 0.0, 2.0, 0.0, 0.0],
        ];
        for cells in rows {
            r.push(&[0.0, 0.0], &[0.0, 0.0], &cells).unwrap();
        }
        assert_eq!(most_contacts(&r, 0.05, 4), (2, 4));
        assert_eq!(most_contacts(&r, 0.05, 1), (1, 2));
        let s = stiffness_metric(
            &r,
            Instants {
                t1: 1,
                t2: 4,
                stalled: true,
            },
            0.05,
        );
        // (0.2 + 0.4)/2 + (1.0 + 2.0)/2; the 0.03 N cell is below T_C and counts nowhere.
        assert!((s - (0.3 + 1.5)).abs() < 1e-12, "{s}");
    }
}

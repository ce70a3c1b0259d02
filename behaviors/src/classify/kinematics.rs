//! The kinematics estimator of 002 §5.3.1: joint angles of tendon-driven fingers that have
//! no joint sensors, from the actuator position and the tactile cells alone.
//!
//! Each finger is in one of four modes, switched by the summed force on its proximal link
//! (F_P) and on its distal link (F_D) against thresholds T_P and T_D:
//!
//! ```text
//!            F_P > T_P                   F_D > T_D
//!   1 free ───────────► 2 proximal contact ───────────► 3 both stopped
//!     │  θ_P += G_P·ΔA     θ_D += G_D2·ΔA
//!     │  θ_D += G_D1·ΔA
//!     └── F_D > T_D (no proximal contact first) ──────► 3a distal only (both stopped)
//! ```
//!
//! The modes only advance while a grasp closes (the estimator is meant for the closing
//! motion up to the end of the target motion, t2). The motion from sample t−1 to t is
//! credited to the mode the finger was in at t−1; the forces at t then choose the next.
//! Angles are clamped to the joints' ranges. Gains are joint radians per actuator radian,
//! fitted on the hand by [`fit_gains`] as 002 fitted theirs.

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use super::record::GraspRecord;

/// Transmission gains of one finger: joint motion per unit of actuator motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// G_P: the proximal joint in free motion.
    pub proximal: f64,
    /// G_D1: the distal joint in free motion.
    pub distal_free: f64,
    /// G_D2: the distal joint once the proximal link is stopped.
    pub distal_wrap: f64,
}

/// Force thresholds (N, calibrated): T_C makes a cell a contact, T_P and T_D (on the summed
/// forces of a link, higher than T_C) stop a joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    pub contact: f64,
    pub proximal: f64,
    pub distal: f64,
}

/// One finger as the estimator sees it: a planar two-link chain in the hand's closing
/// plane. x runs between the fingers, y away from the palm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FingerLayout {
    /// The proximal joint (m).
    pub base: Point2<f64>,
    /// +1 if the finger closes towards +x, −1 towards −x.
    pub closes_towards: f64,
    /// The proximal link's angle from +y with the joints at 0, positive towards the
    /// closing side (a finger that rests leaning out has a negative one) (rad).
    pub rest_angle: f64,
    /// Proximal joint to distal joint (m).
    pub proximal_length: f64,
    /// Joint ranges (rad), 0 = straight up from the palm.
    pub proximal_limit: f64,
    pub distal_limit: f64,
    /// From each link's axis to its cells' surface, towards the inside of the grasp (m).
    pub proximal_pad: f64,
    pub distal_pad: f64,
    /// Each proximal cell's distance from the proximal joint along the link (m).
    pub proximal_cells: Vec<f64>,
    /// Each distal cell's distance from the distal joint (m).
    pub distal_cells: Vec<f64>,
    pub gains: Gains,
}

impl FingerLayout {
    /// Cells on this finger.
    pub fn cells(&self) -> usize {
        self.proximal_cells.len() + self.distal_cells.len()
    }

    /// The unit vector along a link at absolute angle `angle` (0 = +y).
    fn along(&self, angle: f64) -> Vector2<f64> {
        Vector2::new(self.closes_towards * angle.sin(), angle.cos())
    }

    /// The unit normal of a link's inner (grasping) side.
    fn inward(&self, angle: f64) -> Vector2<f64> {
        Vector2::new(self.closes_towards * angle.cos(), -angle.sin())
    }

    /// Where each of this finger's cells is at joint angles `joints` (proximal cells
    /// first).
    pub fn cell_positions(&self, joints: Joints) -> impl Iterator<Item = Point2<f64>> + '_ {
        let p = self.rest_angle + joints.proximal;
        let d = p + joints.distal;
        let knuckle = self.base + self.proximal_length * self.along(p);
        let proximal = self
            .proximal_cells
            .iter()
            .map(move |&s| self.base + s * self.along(p) + self.proximal_pad * self.inward(p));
        let distal = self
            .distal_cells
            .iter()
            .map(move |&s| knuckle + s * self.along(d) + self.distal_pad * self.inward(d));
        proximal.chain(distal)
    }
}

/// A hand of tendon-driven two-link fingers; actuator k drives finger k, and a record's
/// cells are the fingers' cells in order (each finger's proximal cells, then its distal).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandLayout {
    pub fingers: Vec<FingerLayout>,
}

impl HandLayout {
    /// Cells on the hand.
    pub fn cells(&self) -> usize {
        self.fingers.iter().map(FingerLayout::cells).sum()
    }

    /// The index of finger `f`'s first cell in a record.
    pub fn first_cell(&self, f: usize) -> usize {
        self.fingers[..f].iter().map(FingerLayout::cells).sum()
    }

    /// Whether cell `c` (hand-wide index) lies on a proximal link.
    pub fn is_proximal(&self, c: usize) -> bool {
        let mut first = 0;
        for finger in &self.fingers {
            if c < first + finger.cells() {
                return c - first < finger.proximal_cells.len();
            }
            first += finger.cells();
        }
        false
    }

    /// Every cell's position at the fingers' joint angles `joints` (one per finger).
    pub fn cell_positions(&self, joints: &[Joints]) -> Vec<Point2<f64>> {
        self.fingers
            .iter()
            .zip(joints)
            .flat_map(|(f, &j)| f.cell_positions(j))
            .collect()
    }
}

/// A finger's mode (002 Fig. 13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// 1: no contact; the proximal joint leads.
    Free,
    /// 2: the proximal link is stopped; the distal joint wraps.
    ProximalContact,
    /// 3: both links stopped, the proximal first.
    Stopped,
    /// 3a: both links stopped by a distal contact with no proximal contact before it.
    DistalOnly,
}

impl Mode {
    /// The mode after a sample with proximal force `fp` and distal force `fd`.
    fn next(self, fp: f64, fd: f64, t: &Thresholds) -> Self {
        let (p, d) = (fp > t.proximal, fd > t.distal);
        match self {
            Mode::Free if d && p => Mode::Stopped,
            Mode::Free if d => Mode::DistalOnly,
            Mode::Free if p => Mode::ProximalContact,
            Mode::ProximalContact if d => Mode::Stopped,
            m => m,
        }
    }
}

/// A finger's estimated joint angles (rad) and mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Joints {
    pub proximal: f64,
    pub distal: f64,
    pub mode: Mode,
}

impl Joints {
    const OPEN: Self = Self {
        proximal: 0.0,
        distal: 0.0,
        mode: Mode::Free,
    };
}

/// The estimate at every sample of a record.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrack {
    fingers: usize,
    joints: Vec<Joints>,
}

impl JointTrack {
    /// Every finger's joints at sample `t`.
    pub fn at(&self, t: usize) -> &[Joints] {
        &self.joints[t * self.fingers..(t + 1) * self.fingers]
    }
}

/// Runs the estimator over `record` (cell readings calibrated, in newtons), the fingers
/// open at its first sample.
pub fn estimate_joints(
    record: &GraspRecord,
    hand: &HandLayout,
    thresholds: &Thresholds,
) -> JointTrack {
    let n = hand.fingers.len();
    assert_eq!(record.layout.actuators, n, "one actuator per finger");
    assert_eq!(
        record.layout.cells,
        hand.cells(),
        "the record's cells are the hand's"
    );
    let mut joints = Vec::with_capacity(record.len() * n);
    let mut now = vec![Joints::OPEN; n];
    for t in 0..record.len() {
        let cells = record.cells(t);
        for (f, finger) in hand.fingers.iter().enumerate() {
            let j = &mut now[f];
            if t > 0 {
                let da = record.actual(t)[f] - record.actual(t - 1)[f];
                let g = &finger.gains;
                match j.mode {
                    Mode::Free => {
                        j.proximal += g.proximal * da;
                        j.distal += g.distal_free * da;
                    }
                    Mode::ProximalContact => j.distal += g.distal_wrap * da,
                    Mode::Stopped | Mode::DistalOnly => {}
                }
                j.proximal = j.proximal.clamp(0.0, finger.proximal_limit);
                j.distal = j.distal.clamp(0.0, finger.distal_limit);
            }
            let first = hand.first_cell(f);
            let split = first + finger.proximal_cells.len();
            let fp: f64 = cells[first..split].iter().sum();
            let fd: f64 = cells[split..first + finger.cells()].iter().sum();
            j.mode = j.mode.next(fp, fd, thresholds);
        }
        joints.extend_from_slice(&now);
    }
    JointTrack { fingers: n, joints }
}

/// One observation for fitting gains: an actuator position and the joint angles seen at
/// it (002 read them off markers in overhead video frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointObservation {
    pub actuator: f64,
    pub proximal: f64,
    pub distal: f64,
}

/// 002's gain calibration: linear transmission models fitted to joint angles observed in an
/// empty grasp (free motion throughout: G_P and G_D1) and, for G_D2, to the observations of
/// a rigid-cylinder grasp taken after the proximal link stopped (`wrapping`). Each gain is
/// the least-squares slope of joint angle over actuator position. `None` if a set has fewer
/// than two distinct actuator positions.
pub fn fit_gains(free: &[JointObservation], wrapping: &[JointObservation]) -> Option<Gains> {
    let slope = |obs: &[JointObservation], y: fn(&JointObservation) -> f64| {
        let n = obs.len() as f64;
        let mx = obs.iter().map(|o| o.actuator).sum::<f64>() / n;
        let my = obs.iter().map(y).sum::<f64>() / n;
        let sxx: f64 = obs.iter().map(|o| (o.actuator - mx).powi(2)).sum();
        let sxy: f64 = obs.iter().map(|o| (o.actuator - mx) * (y(o) - my)).sum();
        (obs.len() >= 2 && sxx > 1e-12).then(|| sxy / sxx)
    };
    Some(Gains {
        proximal: slope(free, |o| o.proximal)?,
        distal_free: slope(free, |o| o.distal)?,
        distal_wrap: slope(wrapping, |o| o.distal)?,
    })
}

/// A test hand: two straight fingers whose proximal joints sit 4 cm either side of the
/// centre line, 6 cm proximal links, cells at `proximal_cells` and `distal_cells`, pads `pad`
/// off the links' axes.
#[cfg(test)]
pub(crate) fn test_hand(
    pad: f64,
    proximal_cells: &[f64],
    distal_cells: &[f64],
    gains: Gains,
) -> HandLayout {
    let finger = |x: f64, closes_towards: f64| FingerLayout {
        base: Point2::new(x, 0.0),
        closes_towards,
        rest_angle: 0.0,
        proximal_length: 0.06,
        proximal_limit: 2.0,
        distal_limit: 1.5,
        proximal_pad: pad,
        distal_pad: pad,
        proximal_cells: proximal_cells.to_vec(),
        distal_cells: distal_cells.to_vec(),
        gains,
    };
    HandLayout {
        fingers: vec![finger(-0.04, 1.0), finger(0.04, -1.0)],
    }
}

/// The test hand most tests use: two cells 1 and 2 cm along each proximal link, one 1 cm
/// along each distal link, pads 1 cm off the axes.
#[cfg(test)]
pub(crate) fn small_test_hand() -> HandLayout {
    test_hand(
        0.01,
        &[0.01, 0.02],
        &[0.01],
        Gains {
            proximal: 0.4,
            distal_free: 0.05,
            distal_wrap: 0.6,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::small_test_hand as hand;
    use crate::classify::record::RecordLayout;

    const T: Thresholds = Thresholds {
        contact: 0.05,
        proximal: 0.3,
        distal: 0.3,
    };

    /// Actuators advance 0.1 rad per sample; the left finger's proximal cells feel 0.5 N from
    /// sample `p` on (0.2 N each, 0.4 N on the link) and its distal cell from sample `d` on; the right finger feels nothing.
    fn record(p: usize, d: usize) -> GraspRecord {
        let mut r = GraspRecord::new(
            0.01,
            RecordLayout {
                actuators: 2,
                cells: 6,
            },
        );
        for t in 0..20 {
            let a = 0.1 * t as f64;
            let fp = if t >= p { 0.2 } else { 0.0 };
            let fd = if t >= d { 0.5 } else { 0.0 };
            r.push(&[a, a], &[a, a], &[fp, fp, fd, 0.0, 0.0, 0.0])
                .unwrap();
        }
        r
    }

    #[test]
    fn modes_advance_on_the_links_forces_and_set_which_joint_moves() {
        let track = estimate_joints(&record(5, 10), &hand(), &T);
        // Free until the proximal contact at sample 5 (0.4 N > T_P), wrapping until the distal
        // one at 10, then stopped.
        let left = |t: usize| track.at(t)[0];
        assert_eq!(left(4).mode, Mode::Free);
        assert_eq!(left(5).mode, Mode::ProximalContact);
        assert_eq!(left(10).mode, Mode::Stopped);
        assert!((left(5).proximal - 0.4 * 0.5).abs() < 1e-12);
        assert!((left(5).distal - 0.05 * 0.5).abs() < 1e-12);
        assert!(
            (left(10).proximal - 0.2).abs() < 1e-12,
            "the proximal joint stopped"
        );
        assert!((left(10).distal - (0.025 + 0.6 * 0.5)).abs() < 1e-12);
        assert_eq!(left(19), left(10));
        // The right finger never touches: free motion to the end.
        let right = track.at(19)[1];
        assert_eq!(right.mode, Mode::Free);
        assert!((right.proximal - 0.4 * 1.9).abs() < 1e-12);
    }

    #[test]
    fn a_distal_contact_first_is_mode_3a() {
        let track = estimate_joints(&record(100, 6), &hand(), &T);
        assert_eq!(track.at(6)[0].mode, Mode::DistalOnly);
        assert_eq!(track.at(7)[0], track.at(19)[0]);
    }

    #[test]
    fn cells_sit_on_the_links_inner_side() {
        let h = hand();
        let straight = Joints::OPEN;
        let p = h.cell_positions(&[straight, straight]);
        // Straight up: left cells 1 cm inside (+x) its axis, right cells mirrored.
        assert!((p[0] - Point2::new(-0.03, 0.01)).norm() < 1e-12);
        assert!((p[2] - Point2::new(-0.03, 0.07)).norm() < 1e-12);
        assert!((p[3] - Point2::new(0.03, 0.01)).norm() < 1e-12);
        // Proximal at 90°: the left proximal link lies along +x and its cells face −y, the
        // side it closed over; the distal cell follows the knuckle.
        let bent = Joints {
            proximal: std::f64::consts::FRAC_PI_2,
            distal: 0.0,
            mode: Mode::Free,
        };
        let p = h.cell_positions(&[bent, bent]);
        assert!((p[1] - Point2::new(-0.04 + 0.02, -0.01)).norm() < 1e-12);
        assert!((p[2] - Point2::new(-0.04 + 0.07, -0.01)).norm() < 1e-12);
        assert!(h.is_proximal(4) && !h.is_proximal(5) && !h.is_proximal(2));
    }

    #[test]
    fn fitted_gains_are_the_slopes_of_the_observed_joint_angles() {
        let free: Vec<JointObservation> = (0..10)
            .map(|k| {
                let a = 0.3 * k as f64;
                JointObservation {
                    actuator: a,
                    proximal: 0.37 * a + 0.01,
                    distal: 0.03 * a,
                }
            })
            .collect();
        let wrap: Vec<JointObservation> = (0..5)
            .map(|k| {
                let a = 2.0 + 0.2 * k as f64;
                JointObservation {
                    actuator: a,
                    proximal: 0.9,
                    distal: 0.1 + 0.55 * (a - 2.0),
                }
            })
            .collect();
        let g = fit_gains(&free, &wrap).unwrap();
        assert!((g.proximal - 0.37).abs() < 1e-12);
        assert!((g.distal_free - 0.03).abs() < 1e-12);
        assert!((g.distal_wrap - 0.55).abs() < 1e-12);
        assert_eq!(fit_gains(&free[..1], &wrap), None);
    }
}

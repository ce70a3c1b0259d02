//! The Barrett BH8's finger kinematics (000), as the pre-touch leaves need them: where each
//! finger's pad frame ([`crate::pretouch::surface_pose`]) is for given actuator positions
//! and spread, while the finger moves freely (before contact, the phase pre-touch sensing is
//! for).
//!
//! Each finger's flexion motor drives the inner link; the outer link follows at a fixed
//! ratio until the TorqueSwitch breaks away on contact. The spread turns fingers 1 and 2
//! symmetrically about their bases; finger 3 does not spread. Dimensions are the BH8's
//! [recall: BH8-series manual, A_w = 25 mm, A1 = 50 mm, A2 = 70 mm, A3 = 50 mm plus
//! fingertip, Φ2 = 2.46°, Φ3 = 42°], rounded as in `tendon-sim`'s model (a test checks the
//! two agree).
//!
//! Frames: the palm frame has +z out of the palm (the approach direction) with the palm's
//! face at z = 0; fingers 1 and 2 sit at +x, finger 3 at −x. Each link's frame has +z along
//! the link and +x the pad's outward normal (the finger's inner face).

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::pretouch::kinematic_configuration::JointRange;

/// Flexion joints' distance from the palm centre along x (m).
pub const KNUCKLE_X: f64 = 0.075;
/// Fingers 1 and 2's offset from the palm's x axis (m).
pub const KNUCKLE_Y: f64 = 0.025;
/// Spread pivots' distance from the palm centre along x (m).
pub const SPREAD_PIVOT_X: f64 = 0.025;
/// Inner link length (m).
pub const INNER_LENGTH: f64 = 0.070;
/// Finger half thickness: the pad surface's distance from the link axis (m).
pub const FINGER_RADIUS: f64 = 0.0095;
/// Inner joint range (rad) (0–140°).
pub const INNER_MAX: f64 = 140.0 * PI / 180.0;
/// Outer joint range relative to its built-in bend (rad) (0–48°).
pub const OUTER_MAX: f64 = 48.0 * PI / 180.0;
/// Outer link built-in bend Φ3 (rad).
pub const OUTER_BEND: f64 = 42.0 * PI / 180.0;
/// Inner link angle above the palm plane at zero flexion Φ2 (rad).
pub const INNER_BEND: f64 = 2.46 * PI / 180.0;
/// Outer/inner coupling while the finger moves freely.
pub const OUTER_COUPLING: f64 = 1.0 / 3.0;
/// Centre of fingertip sensors 1–3 along the outer link (m) (sensors at 22, 22 and 34 mm).
pub const PAD_CENTRE_ALONG: f64 = (0.022 + 0.022 + 0.034) / 3.0;
/// Outer link length, joint to fingertip (m).
pub const OUTER_LENGTH: f64 = 0.058;
/// Number of fingers.
pub const FINGERS: usize = 3;

/// The BH8's finger kinematics (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Bh8;

impl Bh8 {
    /// Finger `finger`'s base frame in the palm frame at a spread angle.
    pub fn finger_base(&self, finger: usize, spread: f64) -> Isometry3<f64> {
        let facing_minus_x = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
        match finger {
            0 | 1 => {
                let sign = if finger == 0 { 1.0 } else { -1.0 };
                let base = Isometry3::from_parts(
                    Translation3::new(KNUCKLE_X, sign * KNUCKLE_Y, 0.0),
                    facing_minus_x,
                );
                let pivot = Vector3::new(SPREAD_PIVOT_X, sign * KNUCKLE_Y, 0.0);
                let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), sign * spread);
                Translation3::from(pivot) * turn * Translation3::from(-pivot) * base
            }
            _ => Isometry3::translation(-KNUCKLE_X, 0.0, 0.0),
        }
    }

    /// Inner and outer joint angles of a freely moving finger at actuator position `a`.
    pub fn free_joints(&self, a: f64) -> [f64; 2] {
        [
            a.clamp(0.0, INNER_MAX),
            (OUTER_COUPLING * a).clamp(0.0, OUTER_MAX),
        ]
    }

    /// The outer link's frame in the palm frame for actuator position `a` and spread.
    pub fn outer_link(&self, finger: usize, a: f64, spread: f64) -> Isometry3<f64> {
        let [inner, outer] = self.free_joints(a);
        let phi0 = -(FRAC_PI_2 - INNER_BEND) + inner;
        let elbow = Vector3::new(phi0.sin(), 0.0, phi0.cos()) * INNER_LENGTH;
        let phi1 = phi0 + outer + OUTER_BEND;
        self.finger_base(finger, spread)
            * Isometry3::from_parts(
                Translation3::from(elbow),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), phi1),
            )
    }

    /// The pad frame (origin at the centre of sensors 1–3 on the pad, +y the pad normal,
    /// +z towards the fingertip) in the outer link's frame.
    pub fn pad_in_link(&self) -> Isometry3<f64> {
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
            -Vector3::y(),
            Vector3::x(),
            Vector3::z(),
        ]));
        Isometry3::from_parts(
            Translation3::new(FINGER_RADIUS, 0.0, PAD_CENTRE_ALONG),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// Finger `finger`'s pad frame in the palm frame, moving freely at actuator position
    /// `a` with the hand's spread at `spread`.
    pub fn pad_in_palm(&self, finger: usize, a: f64, spread: f64) -> Isometry3<f64> {
        self.outer_link(finger, a, spread) * self.pad_in_link()
    }

    /// How fast the pad moves along its own normal per unit actuator rate, at `a` (m/rad)
    /// (positive: closing moves the pad the way it faces).
    pub fn pad_normal_speed(&self, finger: usize, a: f64, spread: f64) -> f64 {
        let h = 1e-4;
        let lo = (a - h).max(0.0);
        let hi = (a + h).min(INNER_MAX);
        if hi <= lo {
            return 0.0;
        }
        let p0 = self.pad_in_palm(finger, lo, spread);
        let p1 = self.pad_in_palm(finger, hi, spread);
        let normal = self.pad_in_palm(finger, a, spread).rotation * Vector3::y();
        (p1.translation.vector - p0.translation.vector).dot(&normal) / (hi - lo)
    }

    /// The actuator position at which finger `finger`'s pad looks sideways: its normal
    /// parallel to the palm, as it is when it faces the side of an object grasped from above.
    /// Opening from there tilts the pad towards the table, curling on tilts it up towards
    /// the palm. Found by bisection over the flexion range (the normal's palm-z component
    /// falls monotonically as the finger curls).
    pub fn sideways_actuator(&self, finger: usize, spread: f64) -> f64 {
        let z = |a: f64| (self.pad_in_palm(finger, a, spread).rotation * Vector3::y()).z;
        let (mut lo, mut hi) = (0.0, INNER_MAX);
        if z(lo) <= 0.0 {
            return lo;
        }
        if z(hi) >= 0.0 {
            return hi;
        }
        for _ in 0..40 {
            let m = 0.5 * (lo + hi);
            if z(m) > 0.0 {
                lo = m;
            } else {
                hi = m;
            }
        }
        0.5 * (lo + hi)
    }

    /// The gap between the outer link's pad face and a plane seen from the pad frame: the
    /// plane at distance `d` along the pad normal with unit normal `m` (pad frame, pointing
    /// away from the finger). The nearest of the pad centre, the fingertip and the joint end
    /// of the pad face counts: a curled finger meeting a surface at an angle touches with its
    /// tip first, long before the pad centre would (000's fingers "curl", §III-A).
    pub fn pad_face_gap(&self, d: f64, m: &Vector3<f64>) -> f64 {
        let tip = OUTER_LENGTH - PAD_CENTRE_ALONG;
        let base = PAD_CENTRE_ALONG;
        let centre = d * m.y;
        centre.min(centre - tip * m.z).min(centre + base * m.z)
    }

    /// The actuator range over which the finger moves freely (the pre-touch range), the
    /// range of the joint whose middle 000 §V-B prefers: the inner joint's.
    pub fn flexion_range(&self) -> JointRange {
        JointRange {
            min: 0.0,
            max: INNER_MAX,
        }
    }

    /// The actuator position, within `[lo, hi]`, at which finger `finger`'s pad centre is
    /// `gap` from the plane through `point` with unit normal `normal` (both in the palm
    /// frame, the normal pointing towards the finger), for a hand at `spread`. `None` when
    /// the pad does not cross that gap within the range.
    pub fn actuator_for_gap(
        &self,
        finger: usize,
        spread: f64,
        point: &Vector3<f64>,
        normal: &Vector3<f64>,
        gap: f64,
        (lo, hi): (f64, f64),
    ) -> Option<f64> {
        let f = |a: f64| {
            let pad = self.pad_in_palm(finger, a, spread).translation.vector;
            (pad - point).dot(normal) - gap
        };
        let (mut a, mut b) = (lo, hi);
        let (fa, fb) = (f(a), f(b));
        if !(fa.is_finite() && fb.is_finite()) || fa.signum() == fb.signum() {
            return None;
        }
        for _ in 0..50 {
            let m = 0.5 * (a + b);
            if f(m).signum() == fa.signum() {
                a = m;
            } else {
                b = m;
            }
        }
        Some(0.5 * (a + b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_open_hand_faces_its_pads_along_the_approach_and_a_closed_one_inwards() {
        let h = Bh8;
        let open = h.pad_in_palm(2, 0.0, 0.0);
        // Open, the outer link's built-in bend tilts the pad 45° inwards from the approach.
        let n = open.rotation * Vector3::y();
        assert!(n.z > 0.6 && n.x > 0.6, "open pad normal {n:?}");
        // Finger 3 (at −x) closed to 90° at the inner joint faces +x, towards the centre.
        let closed = h.pad_in_palm(2, FRAC_PI_2 - INNER_BEND, 0.0);
        let n = closed.rotation * Vector3::y();
        let expected = Vector3::new(
            (OUTER_COUPLING * (FRAC_PI_2 - INNER_BEND) + OUTER_BEND).cos(),
            0.0,
            -(OUTER_COUPLING * (FRAC_PI_2 - INNER_BEND) + OUTER_BEND).sin(),
        );
        assert!((n - expected).norm() < 1e-9, "{n:?} vs {expected:?}");
    }

    #[test]
    fn fingers_one_and_two_mirror_each_other_at_every_spread() {
        let h = Bh8;
        for spread in [0.0, 0.5, FRAC_PI_2, PI] {
            let p1 = h.pad_in_palm(0, 0.7, spread).translation.vector;
            let p2 = h.pad_in_palm(1, 0.7, spread).translation.vector;
            assert!((p1.x - p2.x).abs() < 1e-12 && (p1.y + p2.y).abs() < 1e-12);
            assert!((p1.z - p2.z).abs() < 1e-12);
        }
    }

    #[test]
    fn closing_moves_the_pad_the_way_it_faces() {
        let h = Bh8;
        for a in [0.1, 0.5, 1.0, 1.5] {
            let v = h.pad_normal_speed(2, a, 0.0);
            assert!(v > 0.03 && v < 0.2, "a = {a}: {v} m/rad");
        }
    }

    #[test]
    fn a_tilted_surface_is_nearest_the_fingertip() {
        let h = Bh8;
        // Parallel: the gap is d everywhere on the face.
        assert!((h.pad_face_gap(0.02, &Vector3::y()) - 0.02).abs() < 1e-12);
        // Tilted 30° about the pad x axis towards the tip: the tip, 32 mm beyond the pad
        // centre, is nearer by 32 mm · sin 30°.
        let m = Vector3::new(0.0, 30f64.to_radians().cos(), 30f64.to_radians().sin());
        let expected = 0.02 * m.y - (OUTER_LENGTH - PAD_CENTRE_ALONG) * m.z;
        assert!((h.pad_face_gap(0.02, &m) - expected).abs() < 1e-12);
        // Tilted the other way, the joint end is nearest.
        let m = Vector3::new(0.0, m.y, -m.z);
        let expected = 0.02 * m.y - PAD_CENTRE_ALONG * 0.5;
        assert!((h.pad_face_gap(0.02, &m) - expected).abs() < 1e-12);
    }

    #[test]
    fn the_actuator_for_a_gap_puts_the_pad_at_that_gap() {
        let h = Bh8;
        // A wall at x = −0.06 facing −x (towards finger 3, which sits at −x).
        let point = Vector3::new(-0.06, 0.0, 0.1);
        let normal = -Vector3::x();
        let a = h
            .actuator_for_gap(2, 0.0, &point, &normal, 0.01, (0.0, INNER_MAX))
            .expect("the finger reaches the wall");
        let pad = h.pad_in_palm(2, a, 0.0).translation.vector;
        assert!(((pad - point).dot(&normal) - 0.01).abs() < 1e-9);
        // A wall out of reach gives None.
        let far = Vector3::new(0.5, 0.0, 0.1);
        assert_eq!(
            h.actuator_for_gap(2, 0.0, &far, &normal, 0.01, (0.0, INNER_MAX)),
            None
        );
    }
}

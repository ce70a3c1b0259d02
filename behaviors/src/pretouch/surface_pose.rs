//! The surface pose s = (d, x_rot, z_rot) seen by one finger's sensor constellation, and how
//! it changes when the finger moves (000 §III: "d is the straight-line distance from the
//! center of the three sensors to the surface of the object (along the vector pointing
//! outwards from the finger surface); x_rot and z_rot are the relative orientations of the
//! surface around the finger's x-axis (pitch) and z-axis (roll) … equal to 0 when the object
//! surface is parallel to the finger surface").
//!
//! # The pad frame
//!
//! Every algorithm in `pretouch` works in one frame per finger, the *pad frame*:
//!
//! - origin: the centroid of sensors 1–3, on the finger's pad surface (so d = 0 is touching;
//!   the sensor elements sit behind the pad, 000 §II: "the sensors are inset");
//! - +y: the pad's outward normal, the sensors' viewing direction;
//! - +z: along the finger, towards the fingertip;
//! - +x = y × z, across the finger.
//!
//! A hand's leaf supplies the pad frame's pose in the world for each reading (its finger
//! kinematics); nothing here knows which hand it is.
//!
//! The surface is the plane through (0, d, 0) with unit normal (pointing away from the finger)
//! m = R_x(x_rot) · R_z(z_rot) · ŷ = (−sin z_rot, cos x_rot cos z_rot, sin x_rot cos z_rot).
//! So d is measured along the pad normal, not perpendicular to the plane, as in 000.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// The local surface's pose relative to a finger's pad frame (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfacePose {
    /// Distance from the pad centre to the surface along the pad normal (m).
    pub d: f64,
    /// Rotation of the surface about the pad's x axis (pitch) (rad).
    pub x_rot: f64,
    /// Rotation of the surface about the pad's z axis (roll) (rad).
    pub z_rot: f64,
}

/// Smallest cosine between the pad normal and the surface normal at which a surface still
/// counts as visible (cos 88°): beyond it the sensors look along or behind the plane.
pub const MIN_VISIBLE_COS: f64 = 0.035;

impl SurfacePose {
    /// A pose from its three components.
    pub fn new(d: f64, x_rot: f64, z_rot: f64) -> Self {
        Self { d, x_rot, z_rot }
    }

    /// The surface's unit normal in the pad frame, pointing away from the finger.
    pub fn normal(&self) -> Vector3<f64> {
        surface_normal(self.x_rot, self.z_rot)
    }

    /// The point where the pad normal meets the surface, in the pad frame.
    pub fn point(&self) -> Point3<f64> {
        Point3::new(0.0, self.d, 0.0)
    }

    /// The same (static) plane seen from another pad frame, `relative` being that frame's
    /// pose in this one's inverse, i.e. `relative = T_now⁻¹ · T_then` maps points of the pad
    /// frame this pose was expressed in (then) into the new one (now). `None` when the plane is
    /// not in front of the new pad (seen edge-on or from behind), where s is undefined.
    ///
    /// 000 §IV-E: "We can compute s_t from s_0 using the hand kinematics and the known hand
    /// positions a_0 and a_t."
    pub fn seen_from(&self, relative: &Isometry3<f64>) -> Option<SurfacePose> {
        let m = relative.rotation * self.normal();
        let p = relative * self.point();
        from_plane(&m, &p)
    }

    /// Pose of the plane with unit normal `normal` (away from the finger) through `point`,
    /// both in the pad frame; `None` when the plane is not in front of the pad.
    pub fn from_plane(normal: &Vector3<f64>, point: &Point3<f64>) -> Option<SurfacePose> {
        let n = normal.try_normalize(1e-12)?;
        from_plane(&n, point)
    }
}

fn from_plane(m: &Vector3<f64>, p: &Point3<f64>) -> Option<SurfacePose> {
    if m.y.is_nan() || m.y <= MIN_VISIBLE_COS {
        return None;
    }
    let d = m.dot(&p.coords) / m.y;
    let (x_rot, z_rot) = normal_angles(m);
    Some(SurfacePose { d, x_rot, z_rot })
}

/// m = R_x(x_rot) · R_z(z_rot) · ŷ (module docs).
pub fn surface_normal(x_rot: f64, z_rot: f64) -> Vector3<f64> {
    let (sx, cx) = x_rot.sin_cos();
    let (sz, cz) = z_rot.sin_cos();
    Vector3::new(-sz, cx * cz, sx * cz)
}

/// Inverse of [`surface_normal`] for a unit normal: x_rot = atan2(m_z, m_y),
/// z_rot = atan2(−m_x, √(m_y² + m_z²)) ∈ [−90°, 90°].
pub fn normal_angles(m: &Vector3<f64>) -> (f64, f64) {
    (m.z.atan2(m.y), (-m.x).atan2(m.y.hypot(m.z)))
}

/// atan2 to within [`FAST_ATAN2_MAX_ERROR`], several times faster than the libm call: the
/// belief update needs two per orientation per update (`belief`).
///
/// Octant reduction to [0, 1] and a degree-11 odd minimax polynomial (coefficients from the
/// well-known Hastings-style fit used in many DSP libraries).
#[inline]
pub fn fast_atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let ax = x.abs();
    let ay = y.abs();
    let (num, den) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if den == 0.0 {
        return if x.is_sign_negative() {
            if y.is_sign_negative() { -PI } else { PI }
        } else {
            y // ±0
        };
    }
    let a = num / den;
    let s = a * a;
    let mut r = ((((-0.011_721_200_9 * s + 0.052_653_332_9) * s - 0.116_432_957_6) * s
        + 0.193_543_546_6)
        * s
        - 0.332_623_397_8)
        * s
        + 0.999_977_255_3;
    r *= a;
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 { -r } else { r }
}

/// Largest error of [`fast_atan2`] (rad) (about 0.0006°), checked by a test.
pub const FAST_ATAN2_MAX_ERROR: f64 = 1.2e-5;

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn zero_rotations_mean_parallel_to_the_pad() {
        let s = SurfacePose::new(0.01, 0.0, 0.0);
        assert!((s.normal() - Vector3::y()).norm() < 1e-15);
    }

    #[test]
    fn pitch_turns_the_surface_about_x_and_roll_about_z() {
        // Pitch by 30° about x: ŷ → (0, cos 30°, sin 30°).
        let m = surface_normal(30f64.to_radians(), 0.0);
        assert!((m - Vector3::new(0.0, 0.866_025_403_8, 0.5)).norm() < 1e-9);
        // Roll by 30° about z: ŷ → (−sin 30°, cos 30°, 0).
        let m = surface_normal(0.0, 30f64.to_radians());
        assert!((m - Vector3::new(-0.5, 0.866_025_403_8, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn normal_angles_invert_surface_normal() {
        for x in [-70.0, -20.0, 0.0, 35.0, 75.0f64] {
            for z in [-70.0, -5.0, 0.0, 40.0, 75.0f64] {
                let (xr, zr) = normal_angles(&surface_normal(x.to_radians(), z.to_radians()));
                assert!((xr.to_degrees() - x).abs() < 1e-9 && (zr.to_degrees() - z).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn a_plane_seen_after_moving_towards_it_is_nearer_by_the_motion() {
        // The pad moves 4 mm along its normal: the new frame's origin is (0, 0.004, 0) in the
        // old one, so relative = T_now⁻¹ T_then = translation (0, −0.004, 0).
        let s = SurfacePose::new(0.02, 0.2, -0.1);
        let rel = Isometry3::translation(0.0, -0.004, 0.0);
        let t = s.seen_from(&rel).unwrap();
        // Moving along ŷ by δ changes the ray distance by δ (the ray is the same line).
        assert!((t.d - 0.016).abs() < 1e-12);
        assert!((t.x_rot - 0.2).abs() < 1e-12 && (t.z_rot + 0.1).abs() < 1e-12);
    }

    #[test]
    fn a_sideways_move_over_a_tilted_plane_changes_the_distance_by_the_slope() {
        // Plane pitched by 45° about x: normal (0, cos, sin). Moving the pad +5 mm along z
        // the ray (0, λ, 0.005) meets the plane where λ cos45 + 0.005 sin45 = d cos45, so
        // λ = d − 0.005 (tan 45° = 1).
        let s = SurfacePose::new(0.02, 45f64.to_radians(), 0.0);
        let rel = Isometry3::translation(0.0, 0.0, -0.005);
        let t = s.seen_from(&rel).unwrap();
        assert!((t.d - 0.015).abs() < 1e-12, "{}", t.d);
    }

    #[test]
    fn turning_the_pad_turns_the_seen_surface_the_other_way() {
        let s = SurfacePose::new(0.02, 0.0, 0.0);
        // The new pad frame is the old one turned by +10° about x; relative = R⁻¹.
        let turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 10f64.to_radians());
        let rel = Isometry3::from_parts(Translation3::identity(), turn.inverse());
        let t = s.seen_from(&rel).unwrap();
        assert!((t.x_rot.to_degrees() + 10.0).abs() < 1e-9);
        // The ray along the turned normal meets the plane y = 0.02 at 0.02 / cos 10°.
        assert!((t.d - 0.02 / 10f64.to_radians().cos()).abs() < 1e-12);
    }

    #[test]
    fn a_plane_behind_or_edge_on_is_not_seen() {
        let s = SurfacePose::new(0.02, 0.0, 0.0);
        let away = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 100f64.to_radians());
        assert!(
            s.seen_from(&Isometry3::from_parts(Translation3::identity(), away))
                .is_none()
        );
        assert!(SurfacePose::from_plane(&Vector3::zeros(), &Point3::origin()).is_none());
    }

    #[test]
    fn fast_atan2_matches_libm_everywhere() {
        let mut worst: f64 = 0.0;
        let n = 2000;
        for i in 0..n {
            let a = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            for r in [1e-3, 1.0, 7.5] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((fast_atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < FAST_ATAN2_MAX_ERROR, "worst error {worst}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
        assert_eq!(fast_atan2(0.0, 2.0), 0.0);
        assert!((fast_atan2(1.0, 0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}

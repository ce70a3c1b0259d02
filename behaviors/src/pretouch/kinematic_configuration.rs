//! The kinematic configuration controller, the top level of the reactive grasp closure
//! controller (000 §V-B).
//!
//! "Given the current grasp pose and finger configuration, the kinematic configuration
//! controller moves the arm and hand to optimize the available kinematic workspace and
//! contact capabilities of the grasping system. To achieve this, it takes actions that
//! locally minimize a kinematic configuration error function, κ = Σ_i k_i², by descending
//! the gradient ∂κ/∂x_j of this metric with respect to the hand frame pose parameters x_j …
//! k_i is the kinematic error for finger i, which is a measure of the distance from the
//! preferred kinematic configuration (which in our case is the middle of the finger joint
//! range)."
//!
//! How the fingers' joints depend on the hand pose is the hand's business (its finger
//! kinematics and the surfaces the fingers follow at their gap, from the belief filter), so
//! the controller takes it as a function, and descends κ by central finite differences over
//! a twist of the hand frame, x = (v, ω) in the hand's own frame: pose' = pose · exp(x).
//! k_i is normalised by half the joint range, so every finger counts equally whatever its
//! range.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};

/// One finger joint's preferred configuration: the middle of its range (000 §V-B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointRange {
    /// Lower limit (rad).
    pub min: f64,
    /// Upper limit (rad).
    pub max: f64,
}

impl JointRange {
    /// The preferred configuration, the middle of the range.
    pub fn preferred(&self) -> f64 {
        0.5 * (self.min + self.max)
    }

    /// k_i: the distance of `q` from the preferred configuration in half-ranges (±1 at the
    /// limits).
    pub fn kinematic_error(&self, q: f64) -> f64 {
        let half = 0.5 * (self.max - self.min);
        if half > 0.0 {
            (q - self.preferred()) / half
        } else {
            0.0
        }
    }
}

/// κ = Σ k_i² over fingers (000 §V-B); `None` if the lengths differ or a joint is not finite.
pub fn kinematic_configuration_error(joints: &[f64], ranges: &[JointRange]) -> Option<f64> {
    if joints.len() != ranges.len() || joints.iter().any(|q| !q.is_finite()) {
        return None;
    }
    Some(
        joints
            .iter()
            .zip(ranges)
            .map(|(q, r)| r.kinematic_error(*q).powi(2))
            .sum(),
    )
}

/// The hand pose after a twist `x = (v, ω)` in the hand frame: pose · exp(x), with the
/// translation and rotation applied separately (first-order exact, which is all a gradient
/// step needs).
pub fn apply_twist(pose: &Isometry3<f64>, x: &Vector6<f64>) -> Isometry3<f64> {
    let v = Vector3::new(x[0], x[1], x[2]);
    let w = Vector3::new(x[3], x[4], x[5]);
    pose * Isometry3::from_parts(Translation3::from(v), UnitQuaternion::from_scaled_axis(w))
}

/// Step sizes and limits of the descent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicConfigurationController {
    /// Gradient step for the translation: v = −step · ∂κ/∂v (m² per unit κ).
    pub translation_step_size: f64,
    /// Gradient step for the rotation: ω = −step · ∂κ/∂ω (rad² per unit κ).
    pub rotation_step_size: f64,
    /// Finite-difference perturbation of translations (m).
    pub epsilon_translation: f64,
    /// Finite-difference perturbation of rotations (rad).
    pub epsilon_rotation: f64,
    /// Largest translation per step (m).
    pub max_translation_step: f64,
    /// Largest rotation per step (rad).
    pub max_rotation_step: f64,
    /// Which twist components may move (v_x, v_y, v_z, ω_x, ω_y, ω_z in the hand frame):
    /// e.g. keep the approach axis to the finger distance controller.
    pub free: [bool; 6],
}

impl Default for KinematicConfigurationController {
    fn default() -> Self {
        Self {
            translation_step_size: 2e-4,
            rotation_step_size: 2e-3,
            epsilon_translation: 1e-4,
            epsilon_rotation: 1e-3,
            max_translation_step: 0.002,
            max_rotation_step: 0.02,
            free: [true; 6],
        }
    }
}

/// One step of the descent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfigurationStep {
    /// The hand pose to command.
    pub pose: Isometry3<f64>,
    /// κ at the current pose.
    pub error: f64,
    /// ∂κ/∂x at the current pose (zero for fixed components).
    pub gradient: Vector6<f64>,
    /// The twist taken.
    pub twist: Vector6<f64>,
}

impl KinematicConfigurationController {
    /// One gradient step from `pose`. `kappa(pose)` is κ at a hand pose (`None` where the
    /// fingers cannot follow their surfaces there). A component whose two perturbed poses
    /// are both infeasible gets no gradient; one infeasible side falls back to a one-sided
    /// difference. `None` when κ is infeasible at `pose` itself.
    pub fn step(
        &self,
        pose: &Isometry3<f64>,
        mut kappa: impl FnMut(&Isometry3<f64>) -> Option<f64>,
    ) -> Option<ConfigurationStep> {
        let k0 = kappa(pose).filter(|k| k.is_finite())?;
        let mut gradient = Vector6::zeros();
        for c in 0..6 {
            if !self.free[c] {
                continue;
            }
            let eps = if c < 3 {
                self.epsilon_translation
            } else {
                self.epsilon_rotation
            };
            let mut dx = Vector6::zeros();
            dx[c] = eps;
            let plus = kappa(&apply_twist(pose, &dx)).filter(|k| k.is_finite());
            let minus = kappa(&apply_twist(pose, &-dx)).filter(|k| k.is_finite());
            gradient[c] = match (plus, minus) {
                (Some(p), Some(m)) => (p - m) / (2.0 * eps),
                (Some(p), None) => (p - k0) / eps,
                (None, Some(m)) => (k0 - m) / eps,
                (None, None) => 0.0,
            };
        }
        let mut twist = Vector6::zeros();
        for c in 0..6 {
            let step = if c < 3 {
                self.translation_step_size
            } else {
                self.rotation_step_size
            };
            twist[c] = -step * gradient[c];
        }
        let v = twist.fixed_rows::<3>(0).norm();
        if v > self.max_translation_step {
            let s = self.max_translation_step / v;
            twist.fixed_rows_mut::<3>(0).scale_mut(s);
        }
        let w = twist.fixed_rows::<3>(3).norm();
        if w > self.max_rotation_step {
            let s = self.max_rotation_step / w;
            twist.fixed_rows_mut::<3>(3).scale_mut(s);
        }
        Some(ConfigurationStep {
            pose: apply_twist(pose, &twist),
            error: k0,
            gradient,
            twist,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kinematic_error_is_zero_mid_range_and_one_at_the_limits() {
        let r = JointRange { min: 0.0, max: 2.0 };
        assert_eq!(r.preferred(), 1.0);
        assert_eq!(r.kinematic_error(1.0), 0.0);
        assert_eq!(r.kinematic_error(2.0), 1.0);
        assert_eq!(r.kinematic_error(0.5), -0.5);
        // κ = 0.5² + 1² = 1.25.
        let k = kinematic_configuration_error(&[0.5, 2.0], &[r, r]).unwrap();
        assert!((k - 1.25).abs() < 1e-12);
        assert_eq!(kinematic_configuration_error(&[0.5], &[r, r]), None);
        assert_eq!(
            kinematic_configuration_error(&[f64::NAN, 1.0], &[r, r]),
            None
        );
    }

    /// Two opposed planar fingers at x = ±w on the palm, each of length L, close inwards
    /// onto a box of half-width c centred at x = 0, stopping at gap g: the right finger
    /// (base at x = w + e for a hand offset e) needs L sin q_R = w + e − c − g.
    fn two_finger_kappa(pose: &Isometry3<f64>) -> Option<f64> {
        let (w, c, g, l) = (0.05, 0.03, 0.005, 0.07);
        let e = pose.translation.vector.x;
        let range = JointRange { min: 0.0, max: 1.2 };
        let q_r = ((w + e - c - g) / l).asin();
        let q_l = ((w - e - c - g) / l).asin();
        kinematic_configuration_error(&[q_r, q_l], &[range, range])
    }

    #[test]
    fn descending_kappa_centres_the_hand_between_two_faces() {
        // Near e = 0, κ'' ≈ 2.2·10³ per m², so a step of 2·10⁻⁴ m² contracts the offset by
        // 1 − 0.44 each step.
        let ctl = KinematicConfigurationController {
            translation_step_size: 2e-4,
            ..Default::default()
        };
        let mut pose = Isometry3::translation(0.008, 0.0, 0.0);
        let start = two_finger_kappa(&pose).unwrap();
        for _ in 0..500 {
            pose = ctl.step(&pose, two_finger_kappa).unwrap().pose;
        }
        // By symmetry κ is smallest at e = 0 (both fingers bent equally).
        assert!(
            pose.translation.vector.x.abs() < 2e-4,
            "{}",
            pose.translation.vector.x
        );
        assert!(two_finger_kappa(&pose).unwrap() < start);
    }

    #[test]
    fn descent_turns_the_hand_to_the_pose_that_minimises_kappa() {
        // κ = |p − p*|²/(1 cm)² + θ²/(0.1 rad)² about a target rotated 0.3 rad about the hand's z:
        // the descent must reach p* and the rotation together.
        let target = Isometry3::from_parts(
            Translation3::new(0.01, -0.005, 0.002),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
        );
        let kappa = |p: &Isometry3<f64>| {
            let d = target.inverse() * p;
            Some(d.translation.vector.norm_squared() / 1e-4 + d.rotation.angle().powi(2) / 1e-2)
        };
        // Hessians 2·10⁴ (translation) and 200 (rotation): steps of 10⁻⁵ and 2.5·10⁻³
        // contract by 0.8 and 0.5 per step once inside the step limits.
        let ctl = KinematicConfigurationController {
            translation_step_size: 1e-5,
            rotation_step_size: 2.5e-3,
            max_translation_step: 0.001,
            max_rotation_step: 0.01,
            ..Default::default()
        };
        let mut pose = Isometry3::identity();
        for _ in 0..300 {
            pose = ctl.step(&pose, kappa).unwrap().pose;
        }
        let d = target.inverse() * pose;
        assert!(d.translation.vector.norm() < 1e-4, "{d}");
        assert!(d.rotation.angle() < 2e-3, "{}", d.rotation.angle());
    }

    #[test]
    fn steps_respect_the_limits_and_fixed_components() {
        let kappa = |p: &Isometry3<f64>| {
            let t = p.translation.vector;
            Some(1e4 * (t.x - 1.0).powi(2) + 1e4 * (t.z - 1.0).powi(2))
        };
        let ctl = KinematicConfigurationController {
            translation_step_size: 1.0,
            max_translation_step: 0.002,
            free: [true, true, false, true, true, true],
            ..Default::default()
        };
        let s = ctl.step(&Isometry3::identity(), kappa).unwrap();
        // The gradient pulls along +x and +z, but z is fixed: a 2 mm step along x only.
        assert_eq!(s.gradient[2], 0.0);
        assert!((s.twist[0] - 0.002).abs() < 1e-12, "{}", s.twist);
        assert_eq!(s.pose.translation.vector.z, 0.0);
        assert!((s.error - 2e4).abs() < 1e-6);
    }

    #[test]
    fn infeasible_poses_give_one_sided_or_no_gradient() {
        // Feasible only for x ≤ 0; κ = (x + 1)², so at x = 0 the + side is infeasible and the
        // backward difference (κ(0) − κ(−ε))/ε ≈ 2 is used.
        let kappa = |p: &Isometry3<f64>| {
            let x = p.translation.vector.x;
            (x <= 0.0).then(|| (x + 1.0).powi(2))
        };
        let ctl = KinematicConfigurationController::default();
        let s = ctl.step(&Isometry3::identity(), kappa).unwrap();
        assert!((s.gradient[0] - 2.0).abs() < 1e-3, "{}", s.gradient[0]);
        assert!(s.twist[0] < 0.0);
        // Infeasible where the hand is: no step.
        assert!(
            ctl.step(&Isometry3::translation(0.1, 0.0, 0.0), kappa)
                .is_none()
        );
    }
}

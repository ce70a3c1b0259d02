//! An arm's kinematics from its description, for the safety envelope: the tool pose of a
//! joint vector (forward kinematics) and a joint vector for a tool pose near a seed (inverse
//! kinematics, damped least squares).
//!
//! Written here, on nalgebra, rather than taken from a crate: the one maintained
//! robotics-kinematics crate (`k`) brings a second nalgebra into the build (crates.md §6), and
//! the host must not use the simulator's own code: the envelope is the independent check of
//! what a driver is about to do.

use nalgebra::{Isometry3, Matrix6, Quaternion, Translation3, UnitQuaternion, Vector3, Vector6};
use tendon_plugin_api::{ArmKinematics, CartesianPose, DhLink};

/// A pose as nalgebra's isometry; `None` for a non-finite pose or a zero quaternion.
pub fn isometry(pose: &CartesianPose) -> Option<Isometry3<f64>> {
    let [x, y, z, w] = pose.orientation;
    let q = Quaternion::new(w, x, y, z);
    let finite = pose
        .position
        .iter()
        .chain(&pose.orientation)
        .all(|v| v.is_finite());
    if !finite || q.norm() < 1e-9 {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::new(pose.position[0], pose.position[1], pose.position[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// An isometry as the API's pose (the inverse of [`isometry`]).
pub fn pose(iso: &Isometry3<f64>) -> CartesianPose {
    let c = iso.rotation.coords;
    CartesianPose {
        position: [iso.translation.x, iso.translation.y, iso.translation.z],
        orientation: [c.x, c.y, c.z, c.w],
    }
}

/// A serial chain of revolute standard-DH joints between a base and a tool frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    links: Vec<DhLink>,
    base: Isometry3<f64>,
    tool: Isometry3<f64>,
}

/// How closely an inverse solution must reach its goal.
const POSITION_TOLERANCE_M: f64 = 1e-4;
const ANGLE_TOLERANCE_RAD: f64 = 1e-3;
/// Damping of the least-squares step (m): keeps steps finite near singularities.
const DAMPING: f64 = 0.05;
/// The largest joint change of one iteration (rad).
const MAX_STEP_RAD: f64 = 0.3;
const MAX_ITERATIONS: usize = 200;

impl Chain {
    /// The chain a driver describes, or why it cannot be used.
    pub fn from_description(k: &ArmKinematics) -> Result<Chain, String> {
        let finite = k.links.iter().all(|l| {
            [l.a_m, l.alpha_rad, l.d_m, l.theta_offset_rad]
                .iter()
                .all(|v| v.is_finite())
        });
        if !finite || k.links.is_empty() {
            return Err("its kinematics have no links, or a link that is not finite".into());
        }
        let base = isometry(&k.base).ok_or("its kinematics' base pose is not a pose")?;
        let tool = isometry(&k.tool).ok_or("its kinematics' tool pose is not a pose")?;
        Ok(Chain {
            links: k.links.clone(),
            base,
            tool,
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    fn link(link: &DhLink, q: f64) -> Isometry3<f64> {
        let theta = q + link.theta_offset_rad;
        let (s, c) = theta.sin_cos();
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), link.alpha_rad);
        Isometry3::from_parts(
            Translation3::new(link.a_m * c, link.a_m * s, link.d_m),
            rotation,
        )
    }

    /// The tool pose at joints `q` (one per link).
    pub fn tool_pose(&self, q: &[f64]) -> Isometry3<f64> {
        let flange = self
            .links
            .iter()
            .zip(q)
            .fold(self.base, |t, (link, &q)| t * Self::link(link, q));
        flange * self.tool
    }

    /// The tool pose and the geometric Jacobian (linear rows first) at `q`.
    fn jacobian(&self, q: &[f64]) -> (Isometry3<f64>, nalgebra::Matrix6xX<f64>) {
        let mut frames = Vec::with_capacity(self.dof());
        let mut t = self.base;
        for (link, &q) in self.links.iter().zip(q) {
            // Joint i turns about the z axis of the frame before its link.
            frames.push(t);
            t *= Self::link(link, q);
        }
        let tip = t * self.tool;
        let p = tip.translation.vector;
        let mut j = nalgebra::Matrix6xX::zeros(self.dof());
        for (i, frame) in frames.iter().enumerate() {
            let z = frame.rotation * Vector3::z();
            let linear = z.cross(&(p - frame.translation.vector));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        (tip, j)
    }

    /// Joints that put the tool at `goal`, found from `seed` by damped least squares (so the
    /// solution is the one continuous with the seed); `None` if none is found within
    /// 0.1 mm and 1 mrad.
    pub fn solve(&self, goal: &Isometry3<f64>, seed: &[f64]) -> Option<Vec<f64>> {
        let mut q = seed.to_vec();
        for _ in 0..MAX_ITERATIONS {
            let (tip, j) = self.jacobian(&q);
            let dp = goal.translation.vector - tip.translation.vector;
            let dr = (goal.rotation * tip.rotation.inverse()).scaled_axis();
            if dp.norm() < POSITION_TOLERANCE_M && dr.norm() < ANGLE_TOLERANCE_RAD {
                return Some(q);
            }
            let error = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
            let jjt: Matrix6<f64> = &j * j.transpose() + Matrix6::identity() * DAMPING * DAMPING;
            let step = j.transpose() * jjt.lu().solve(&error)?;
            let largest = step.amax();
            let scale = if largest > MAX_STEP_RAD {
                MAX_STEP_RAD / largest
            } else {
                1.0
            };
            for (qi, di) in q.iter_mut().zip(step.iter()) {
                *qi += di * scale;
            }
        }
        None
    }
}

/// UR5's nominal DH table (hardware-protocols.md §10.1) in its own base frame, for tests.
#[cfg(test)]
pub(crate) fn ur5_kinematics() -> ArmKinematics {
    use std::f64::consts::FRAC_PI_2;
    let link = |a_m, alpha_rad, d_m| DhLink {
        a_m,
        alpha_rad,
        d_m,
        theta_offset_rad: 0.0,
    };
    let identity = CartesianPose {
        position: [0.0; 3],
        orientation: [0.0, 0.0, 0.0, 1.0],
    };
    ArmKinematics {
        links: vec![
            link(0.0, FRAC_PI_2, 0.089159),
            link(-0.425, 0.0, 0.0),
            link(-0.39225, 0.0, 0.0),
            link(0.0, FRAC_PI_2, 0.10915),
            link(0.0, -FRAC_PI_2, 0.09465),
            link(0.0, 0.0, 0.0823),
        ],
        base: identity,
        tool: identity,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ur5() -> Chain {
        Chain::from_description(&ur5_kinematics()).unwrap()
    }

    #[test]
    fn forward_kinematics_match_the_ur5_at_zero() {
        // At q = 0 the UR5's flange is at (-(0.425 + 0.39225), -(0.10915 + 0.0823), 0.089159
        // - 0.09465) in its base frame.
        let p = ur5().tool_pose(&[0.0; 6]).translation.vector;
        let expected = Vector3::new(-0.81725, -0.19145, -0.005491);
        assert!((p - expected).norm() < 1e-9, "{p}");
    }

    #[test]
    fn inverse_kinematics_return_to_the_pose_forward_kinematics_gave() {
        let chain = ur5();
        let q = [0.3, -1.2, 1.4, -1.8, -1.5, 0.2];
        let goal = chain.tool_pose(&q);
        let seed = [0.25, -1.1, 1.3, -1.7, -1.6, 0.1];
        let solved = chain.solve(&goal, &seed).expect("a solution near the seed");
        let reached = chain.tool_pose(&solved);
        assert!((reached.translation.vector - goal.translation.vector).norm() < 1e-4);
        assert!(reached.rotation.angle_to(&goal.rotation) < 1e-3);
    }

    #[test]
    fn a_goal_out_of_reach_has_no_solution() {
        let far = Isometry3::translation(3.0, 0.0, 0.5);
        assert_eq!(ur5().solve(&far, &[0.0, -1.0, 1.0, -1.0, -1.5, 0.0]), None);
    }
}

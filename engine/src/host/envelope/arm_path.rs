//! An arm command's path between where the arm is and its goal, followed with the driver's
//! kinematics (see the [module docs](super) for the rules).

use nalgebra::Isometry3;
use tendon_plugin_api::CartesianPose;

use super::{SafetyEnvelope, Violation, describe_box, no_reading, violation};
use crate::host::kinematics::{Chain, isometry};
use crate::host::rig::WorkspaceBox;

/// Joint-path samples are this far apart in the largest joint's change (rad).
pub(super) const JOINT_PATH_STEP_RAD: f64 = 0.02;
/// Cartesian-path samples are this far apart (m, rad).
const TOOL_PATH_STEP_M: f64 = 0.01;
const TOOL_PATH_STEP_RAD: f64 = 0.035;
/// No path is cut into more samples than this.
const MAX_PATH_SAMPLES: usize = 1000;

/// The joint that comes closest to (or furthest past) its limit along a path.
#[derive(Debug, Clone, Copy)]
struct Worst {
    /// What the path asks of the joint over what its limit allows.
    ratio: f64,
    joint: usize,
    /// Where along the path (0–1).
    at: f64,
}

impl Worst {
    fn keep(worst: &mut Option<Worst>, candidate: Worst) {
        if worst.is_none_or(|w| candidate.ratio > w.ratio) {
            *worst = Some(candidate);
        }
    }
}

impl SafetyEnvelope {
    /// A joint command's tool path within the workspace box: `goal` reached in a straight
    /// line in joint space from `joints`.
    pub(super) fn check_joint_path(
        &self,
        goal: &[f64],
        joints: Option<&[f64]>,
    ) -> Result<(), Violation> {
        let Some(workspace) = self.limits.workspace else {
            return Ok(());
        };
        let Some(chain) = self.chain_for("tool path")? else {
            return Ok(());
        };
        let Some(start) = joints.filter(|j| j.len() == goal.len()) else {
            return no_reading("a joint command's tool path");
        };
        let largest = start
            .iter()
            .zip(goal)
            .map(|(a, b)| (b - a).abs())
            .fold(0.0, f64::max);
        let n = ((largest / JOINT_PATH_STEP_RAD).ceil() as usize).clamp(1, MAX_PATH_SAMPLES);
        let samples = (0..=n).map(|k| {
            let s = k as f64 / n as f64;
            let q: Vec<f64> = start
                .iter()
                .zip(goal)
                .map(|(a, b)| a + s * (b - a))
                .collect();
            (s, q)
        });
        self.check_tool_in_box(chain, &workspace, samples, |s| {
            format!("{:.0}% of the way to the joint goal", s * 100.0)
        })
    }

    /// The tool at each of a path's `samples` (where along it, the joints) inside the
    /// workspace box from the first sample inside it on (an arm outside may move back in),
    /// and at the last; `at` says where a sample is, for the refusal.
    pub(super) fn check_tool_in_box(
        &self,
        chain: &Chain,
        workspace: &WorkspaceBox,
        samples: impl Iterator<Item = (f64, Vec<f64>)>,
        at: impl Fn(f64) -> String,
    ) -> Result<(), Violation> {
        let mut entered = false;
        let mut samples = samples.peekable();
        while let Some((along, q)) = samples.next() {
            let p = chain.tool_pose(&q).translation.vector;
            let inside = workspace.contains([p.x, p.y, p.z]);
            entered |= inside;
            if !inside && (entered || samples.peek().is_none()) {
                return violation(format!(
                    "the tool would leave the workspace box {}: {} it is at [{:.3}, {:.3}, \
                     {:.3}]",
                    describe_box(workspace),
                    at(along),
                    p.x,
                    p.y,
                    p.z
                ));
            }
        }
        Ok(())
    }

    /// A Cartesian command's joint path: reachable, within range, within speed at the cruise
    /// `speed` (m/s), and within acceleration ramping at `acceleration` (m/s²).
    pub(super) fn check_tool_path(
        &self,
        pose: &CartesianPose,
        speed: f64,
        acceleration: f64,
        joints: Option<&[f64]>,
    ) -> Result<(), Violation> {
        let Some(chain) = self.chain_for("joint path")? else {
            return Ok(());
        };
        let Some(q0) = joints.filter(|j| j.len() == chain.dof()) else {
            return no_reading("a Cartesian command's joint path");
        };
        let Some(goal) = isometry(pose) else {
            return violation(format!("tool target {pose:?} is not a pose"));
        };
        let start = chain.tool_pose(q0);
        let length = (goal.translation.vector - start.translation.vector).norm();
        let angle = start.rotation.angle_to(&goal.rotation);
        let n = ((length / TOOL_PATH_STEP_M).ceil() as usize)
            .max((angle / TOOL_PATH_STEP_RAD).ceil() as usize)
            .clamp(1, MAX_PATH_SAMPLES);
        // The joint path, sample by sample from q0.
        let mut path = Vec::with_capacity(n + 1);
        path.push(q0.to_vec());
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let at = Isometry3::from_parts(
                start
                    .translation
                    .vector
                    .lerp(&goal.translation.vector, s)
                    .into(),
                start.rotation.slerp(&goal.rotation, s),
            );
            let Some(next) = chain.solve(&at, &path[k - 1]) else {
                return violation(format!(
                    "the tool target is out of the arm's reach along a straight line from where \
                     it is: no joint solution {:.0}% of the way",
                    s * 100.0
                ));
            };
            for (joint, &value) in self.limits.joints.iter().zip(&next) {
                if value < joint.min || value > joint.max {
                    return violation(format!(
                        "along the straight line joint `{}` would reach {value:.3} ({:.0}% of \
                         the way), outside its range [{}, {}]",
                        joint.name,
                        s * 100.0,
                        joint.min,
                        joint.max
                    ));
                }
            }
            path.push(next);
        }
        // A line of no length (a pure reorientation) has no tool speed to turn the joints at.
        if length > 0.0 {
            let step = length / n as f64;
            self.check_path_speed(&path, step, speed)?;
            self.check_path_acceleration(&path, step, speed, acceleration)?;
        }
        Ok(())
    }

    /// Each joint's rate between samples `step` metres apart at tool `speed`.
    fn check_path_speed(&self, path: &[Vec<f64>], step: f64, speed: f64) -> Result<(), Violation> {
        let n = path.len() - 1;
        let mut worst = None;
        for k in 1..=n {
            for (i, joint) in self.limits.joints.iter().enumerate() {
                let rate = (path[k][i] - path[k - 1][i]).abs() / step * speed;
                let candidate = Worst {
                    ratio: rate / joint.max_speed,
                    joint: i,
                    at: k as f64 / n as f64,
                };
                Worst::keep(&mut worst, candidate);
            }
        }
        let Some(w) = worst.filter(|w| w.ratio > 1.0) else {
            return Ok(());
        };
        let joint = &self.limits.joints[w.joint];
        violation(format!(
            "at {speed} m/s the straight line turns joint `{}` at {:.2} rad/s ({:.0}% of the \
             way), over its {} rad/s limit: at most {:.3} m/s here",
            joint.name,
            w.ratio * joint.max_speed,
            w.at * 100.0,
            joint.max_speed,
            speed / w.ratio
        ))
    }

    /// Each joint's acceleration along the line: q̈ = q′·a + q″·v², where q′ and q″ are the
    /// joint's first and second derivatives along the path (per metre, from the samples
    /// `step` apart), `a` the tool's ramp and `v` its speed. The curve's term holds all along
    /// the line; the ramp's only where the tool speeds up or slows down, within v²/2a (and a
    /// sample) of either end. Both are taken at their largest (the ramp at cruise speed),
    /// which bounds what the line asks of the joint.
    fn check_path_acceleration(
        &self,
        path: &[Vec<f64>],
        step: f64,
        speed: f64,
        acceleration: f64,
    ) -> Result<(), Violation> {
        let n = path.len() - 1;
        let ramp_zone = speed * speed / (2.0 * acceleration) + step;
        let length = n as f64 * step;
        // (ratio, joint, at, the ramp term's share q′, the curve term's q″).
        let mut worst: Option<(Worst, f64, f64)> = None;
        for k in 0..=n {
            let along = k as f64 * step;
            let ramping = along <= ramp_zone || length - along <= ramp_zone;
            let (before, after) = (k.saturating_sub(1), (k + 1).min(n));
            let span = (after - before) as f64 * step;
            #[allow(clippy::needless_range_loop)] // `i` indexes three samples of the path
            for i in 0..self.limits.joints.len() {
                let limit = self.max_acceleration(i)?;
                let first = match ramping {
                    true => ((path[after][i] - path[before][i]) / span).abs(),
                    false => 0.0,
                };
                let second = if k > 0 && k < n {
                    ((path[k + 1][i] - 2.0 * path[k][i] + path[k - 1][i]) / (step * step)).abs()
                } else {
                    0.0
                };
                let demand = first * acceleration + second * speed * speed;
                let candidate = Worst {
                    ratio: demand / limit,
                    joint: i,
                    at: k as f64 / n as f64,
                };
                if worst.is_none_or(|(w, ..)| candidate.ratio > w.ratio) {
                    worst = Some((candidate, first, second));
                }
            }
        }
        let Some((w, first, second)) = worst.filter(|(w, ..)| w.ratio > 1.0) else {
            return Ok(());
        };
        let joint = &self.limits.joints[w.joint];
        let limit = self.max_acceleration(w.joint)?;
        let curve = second * speed * speed;
        let fits = if curve < limit && first > 0.0 {
            format!("at most {:.3} m/s² at this speed", (limit - curve) / first)
        } else {
            format!(
                "the line's curve alone needs {curve:.2} rad/s² at {speed} m/s; at most {:.3} m/s",
                (limit / second).sqrt()
            )
        };
        violation(format!(
            "ramping at {acceleration} m/s² to {speed} m/s the straight line accelerates joint \
             `{}` at {:.2} rad/s² ({:.0}% of the way), over its {limit} rad/s² limit: {fits}",
            joint.name,
            w.ratio * limit,
            w.at * 100.0,
        ))
    }
}

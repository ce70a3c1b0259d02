//! Speed-limited motion: a trapezoidal velocity profile on a path parameter s ∈ [0, 1],
//! used for straight lines in joint space (all joints arrive together, none exceeds its
//! speed or acceleration) and for straight Cartesian lines (position lerp + orientation
//! slerp, each step solved by IK from the previous joint values).

use nalgebra::{Isometry3, Translation3};

use super::JointLimit;

/// A trapezoidal (or triangular, for short moves) profile from 0 to 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrapezoidProfile {
    /// Peak speed of s [1/s].
    pub v: f64,
    /// Acceleration of s [1/s²].
    pub a: f64,
    /// Time spent accelerating [s].
    pub t_accel: f64,
    /// Total duration [s].
    pub duration: f64,
}

impl TrapezoidProfile {
    /// A profile with peak speed `v` and acceleration `a` (both > 0) over a unit path.
    pub fn new(v: f64, a: f64) -> Self {
        let v = if v.is_finite() && v > 0.0 { v } else { 1e9 };
        let a = if a.is_finite() && a > 0.0 { a } else { 1e9 };
        let t_accel = v / a;
        if a * t_accel * t_accel >= 1.0 {
            // Triangular: never reaches v.
            let t = (1.0 / a).sqrt();
            Self {
                v: a * t,
                a,
                t_accel: t,
                duration: 2.0 * t,
            }
        } else {
            let cruise = (1.0 - a * t_accel * t_accel) / v;
            Self {
                v,
                a,
                t_accel,
                duration: 2.0 * t_accel + cruise,
            }
        }
    }

    /// s at time t (clamped to [0, 1]).
    pub fn s(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return 0.0;
        }
        if t >= self.duration {
            return 1.0;
        }
        let ta = self.t_accel;
        let s = if t < ta {
            0.5 * self.a * t * t
        } else if t <= self.duration - ta {
            0.5 * self.a * ta * ta + self.v * (t - ta)
        } else {
            let tr = self.duration - t;
            1.0 - 0.5 * self.a * tr * tr
        };
        s.clamp(0.0, 1.0)
    }
}

/// A synchronised straight line in joint space.
#[derive(Debug, Clone, PartialEq)]
pub struct JointMotion {
    /// Start joint values.
    pub start: Vec<f64>,
    /// Goal joint values.
    pub goal: Vec<f64>,
    /// Profile of the path parameter.
    pub profile: TrapezoidProfile,
    /// The fraction of the joints' limits it was planned at.
    pub speed_scale: f64,
}

impl JointMotion {
    /// Plan from `start` to `goal` at `speed_scale` (0, 1] of each joint's limits.
    pub fn plan(start: &[f64], goal: &[f64], limits: &[JointLimit], speed_scale: f64) -> Self {
        let scale = speed_scale.clamp(1e-3, 1.0);
        let mut v: f64 = f64::INFINITY;
        let mut a: f64 = f64::INFINITY;
        for ((s, g), l) in start.iter().zip(goal).zip(limits) {
            let dq = (g - s).abs();
            if dq > 1e-12 {
                v = v.min(l.max_speed * scale / dq);
                a = a.min(l.max_accel * scale / dq);
            }
        }
        Self {
            start: start.to_vec(),
            goal: goal.to_vec(),
            profile: TrapezoidProfile::new(v, a),
            speed_scale: scale,
        }
    }

    /// Joint values at time t since the start.
    pub fn sample(&self, t: f64, out: &mut [f64]) {
        let s = self.profile.s(t);
        for ((o, a), b) in out.iter_mut().zip(&self.start).zip(&self.goal) {
            *o = a + (b - a) * s;
        }
    }

    /// Duration [s].
    pub fn duration(&self) -> f64 {
        self.profile.duration
    }
}

/// A straight Cartesian line of the tool frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianMotion {
    /// Start tool pose.
    pub start: Isometry3<f64>,
    /// Goal tool pose.
    pub goal: Isometry3<f64>,
    /// Profile of the path parameter.
    pub profile: TrapezoidProfile,
}

impl CartesianMotion {
    /// Plan a line at `linear_speed` [m/s] and `angular_speed` [rad/s], with accelerations.
    pub fn plan(
        start: Isometry3<f64>,
        goal: Isometry3<f64>,
        linear_speed: f64,
        angular_speed: f64,
        linear_accel: f64,
        angular_accel: f64,
    ) -> Self {
        let dist = (goal.translation.vector - start.translation.vector).norm();
        let angle = start.rotation.angle_to(&goal.rotation);
        let mut v: f64 = f64::INFINITY;
        let mut a: f64 = f64::INFINITY;
        if dist > 1e-12 {
            v = v.min(linear_speed / dist);
            a = a.min(linear_accel / dist);
        }
        if angle > 1e-12 {
            v = v.min(angular_speed / angle);
            a = a.min(angular_accel / angle);
        }
        Self {
            start,
            goal,
            profile: TrapezoidProfile::new(v, a),
        }
    }

    /// Tool pose at time t since the start.
    pub fn sample(&self, t: f64) -> Isometry3<f64> {
        let s = self.profile.s(t);
        let p = self
            .start
            .translation
            .vector
            .lerp(&self.goal.translation.vector, s);
        let r = self.start.rotation.slerp(&self.goal.rotation, s);
        Isometry3::from_parts(Translation3::from(p), r)
    }

    /// Duration [s].
    pub fn duration(&self) -> f64 {
        self.profile.duration
    }
}
